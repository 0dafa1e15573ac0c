"""VTU grain snapshots of the RVEs at named points (the ``snapshot_*`` parameters).

Every point of ``snapshot_points`` picks the Gauss point nearest to it over all ranks (ties go to
the smaller global id, so the choice does not depend on the partition); the RVE there is written
(:func:`rve.vtk.write_grains_vtu`) after every ``snapshot_every``-th commit.
"""

from __future__ import annotations

import os

import numpy as np

__all__ = ["SnapshotWriter"]


def _min_op():
    from mpi4py import MPI

    return MPI.MIN


def snapshot_owners(points, context, n_points: int) -> list:
    """(local point, tag) for every named point whose nearest Gauss point is on this rank."""
    if not points:
        return []
    comm = context.comm
    out = []
    coords = np.asarray(context.coords, dtype=float).reshape(-1, 3)
    gids = np.asarray(context.global_ids, dtype=np.int64)
    for t, p in enumerate(points):
        p3 = np.zeros(3)
        p3[: len(p)] = p
        if coords.shape[0] and coords.shape[0] == n_points:
            d = np.linalg.norm(coords - p3, axis=1)
            k = int(np.lexsort((gids, d))[0])
            key = (float(d[k]), int(gids[k]))
        else:
            k, key = -1, (np.inf, -1)
        best = comm.allreduce(key, op=_min_op()) if comm is not None else key
        if k >= 0 and key == best:
            out.append((k, f"p{t}_gp{gids[k]}"))
    return out


class SnapshotWriter:
    """Writes the snapshots of this rank's owners of ``points`` (collective at construction)."""

    def __init__(self, points, every: int, folder: str, context, n_points: int):
        self.owners = snapshot_owners(points, context, n_points)
        self.every = int(every)
        self.folder = folder

    def write(self, cells, commits: int) -> None:
        """After the ``commits``-th commit: the owned snapshots, when it is an ``every``-th one."""
        if not self.owners or commits % self.every:
            return
        from rve.vtk import write_grains_vtu

        os.makedirs(self.folder, exist_ok=True)
        for k, tag in self.owners:
            write_grains_vtu(os.path.join(self.folder, f"rve_{tag}_{commits:05d}.vtu"), cells[k].sim)
