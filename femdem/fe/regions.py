"""The regions of an FE² problem: which owned cells each region holds, and its material-point model.

A cell belongs to the first region whose predicate holds at its midpoint (or to a physical group
of a gmsh mesh, :func:`femdem.meshing.cell_mask`); every cell must belong to one and every region
must hold one cell on some rank. Each region's model is created through the material registry
(:func:`femdem.materials.create`) for its points, cell-major, with their coordinates, weights and
global ids (:class:`femdem.materials.base.PointContext`).
"""

from __future__ import annotations

import numpy as np

from .. import materials as _materials
from ..materials.base import PointContext, Region
from ..meshing import cell_mask
from ..validate import SceneError

__all__ = ["build_regions"]


def build_regions(pb) -> list[Region]:
    """The regions of ``pb`` (an :class:`femdem.fe.problem.FE2Problem` whose spaces and Gauss
    point geometry are built; collective). Sets ``pb.cell_centroids`` (owned cells' midpoints)."""
    msh, nqp = pb.msh, pb.nqp
    tdim = msh.topology.dim
    from .._fenics import mesh as _mesh

    mids = _mesh.compute_midpoints(msh, tdim, pb.owned_cells)  # (cells, 3)
    pb.cell_centroids = mids[:, : msh.geometry.dim].copy()  # owned cells' midpoints (post-processing)
    owner = -np.ones(pb.n_cells, dtype=np.int64)
    regions: list[Region] = []
    for k, rs in enumerate(pb.scene.regions):
        mask = cell_mask(msh, rs.where, pb.geo, pb.owned_cells, mids) & (owner < 0)
        owner[mask] = k
    missing = int(np.count_nonzero(owner < 0))
    missing_total = pb.comm.allreduce(missing)
    if missing_total:
        ex = mids[owner < 0][0].tolist() if missing else None
        exs = [e for e in pb.comm.allgather(ex) if e is not None]
        raise SceneError(
            f"regions: {missing_total} cells belong to no region (e.g. the cell "
            f'at {exs[0]}); add a last region with where = {{type = "all"}}'
        )
    orig = np.asarray(msh.topology.original_cell_index[: pb.n_cells], dtype=np.int64)
    for k, rs in enumerate(pb.scene.regions):
        cells = np.flatnonzero(owner == k).astype(np.int32)
        mat = pb.scene.materials[rs.material]
        reg = Region(rs.name, rs.where, rs.material, dict(mat.params), mat.model)
        reg.cells = cells
        reg.point_blocks = pb.q_blocks[cells].ravel()
        reg.local_points = (cells[:, None].astype(np.int64) * nqp + np.arange(nqp)[None, :]).ravel()
        gids = (orig[cells][:, None] * nqp + np.arange(nqp)[None, :]).ravel()
        ctx = PointContext(
            rs.name,
            pb.qp_coords[cells].reshape(-1, 3),
            pb.qp_weights[cells].ravel(),
            gids,
            pb.comm,
            nqp,
        )
        reg.model = _materials.create(mat.model, pb.dim, reg.n_points, mat.params, ctx)
        if int(getattr(reg.model, "n_points", reg.n_points)) != reg.n_points:
            raise ValueError(
                f"region {rs.name!r}: model {mat.model!r} reports n_points = "
                f"{reg.model.n_points}, expected {reg.n_points}"
            )
        regions.append(reg)
    counts = pb.comm.allreduce(np.array([r.n_points for r in regions], dtype=np.int64))
    for r, n in zip(regions, counts):
        if n == 0:
            raise SceneError(
                f"regions: region {r.name!r} contains no cell midpoint; check "
                f"its `where` predicate ({r.predicate.describe()})"
            )
    return regions
