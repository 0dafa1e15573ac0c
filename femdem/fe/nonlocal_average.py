"""Nonlocal integral average of a Gauss-point field (``solver.nonlocal_length``).

A localization limiter for the strain increment handed to the material points (issue 13, item 4;
docs/theory.md, docs/localization.md). The normalized integral average of Pijaudier-Cabot &
Bažant (1987), with the Gaussian weight of Bažant & Jirásek (2002):

    f_bar(x) = int_Omega alpha(x, xi) f(xi) dxi / int_Omega alpha(x, xi) dxi,
    alpha(x, xi) = exp(-|x - xi|^2 / (2 l^2)),

discretized with the Gauss rule that carries the material points (points x_j, weights w_j =
|det J| times the reference weight):

    f_bar_i = sum_j W_ij f_j,      W_ij = alpha(x_i, x_j) w_j / sum_k alpha(x_i, x_k) w_k.

Each row of W sums to 1 (a constant field is reproduced everywhere, near the boundary too),
alpha is symmetric in x - xi (a linear field is reproduced away from the boundary, up to the
quadrature error of the Gauss rule), and W -> identity as l -> 0. The weight is cut off at
``CUTOFF`` x l, where alpha = exp(-CUTOFF^2 / 2) = 3.7e-6 of its centre value (a documented
constant of this module: docs/tradeoffs.md).

Across ranks: every rank gathers the coordinates, weights and global ids of all points once
(``allgather``; memory O(total points) per rank, fine for the FE² meshes of this project, whose
point count is bounded by the RVE cost), orders them by global id (original cell index x points
per cell + the point's index in the cell, independent of the partition) and keeps its owned
rows of W with their columns in that order. Each application gathers the field and multiplies:
every row sums its neighbours in global-id order, so the result does not depend on the rank
count.
"""

from __future__ import annotations

import math

import numpy as np
import scipy.sparse as sp

__all__ = ["CUTOFF", "NonlocalAverage", "gaussian_weight"]

CUTOFF = 5.0  # the weight is dropped beyond CUTOFF x l (exp(-12.5) = 3.7e-6 of its centre value)
_CHUNK = 256  # owned rows whose distances are computed at once (memory: _CHUNK x all points)


def gaussian_weight(r: np.ndarray, length: float) -> np.ndarray:
    """alpha(r) = exp(-r^2 / (2 l^2)), zero beyond CUTOFF x l."""
    r = np.asarray(r, dtype=float)
    w = np.exp(-0.5 * (r / length) ** 2)
    return np.where(r <= CUTOFF * length, w, 0.0)


class NonlocalAverage:
    """The operator f -> W f on the owned points of one rank.

    Args:
        coords: (n_owned, dim) point coordinates.
        weights: (n_owned,) quadrature weights (the volume each point carries).
        gids: (n_owned,) global point ids, unique over the communicator.
        length: internal length l > 0.
        comm: mpi4py communicator (None: serial).
    """

    def __init__(self, coords, weights, gids, length: float, comm=None):
        if not (length > 0 and math.isfinite(length)):
            raise ValueError(f"nonlocal length = {length!r}; allowed: a finite number > 0")
        coords = np.ascontiguousarray(coords, dtype=float)
        weights = np.ascontiguousarray(weights, dtype=float).ravel()
        gids = np.ascontiguousarray(gids, dtype=np.int64).ravel()
        n = gids.size
        if coords.shape[0] != n or weights.size != n:
            raise ValueError(
                f"nonlocal average: {coords.shape[0]} coordinates, {weights.size} weights and "
                f"{n} ids; allowed: one of each per point"
            )
        self.comm = comm
        self.length = float(length)
        self.n_owned = n
        all_x, all_w, all_g = self._gather(coords), self._gather(weights), self._gather(gids)
        order = np.argsort(all_g, kind="stable")
        if np.any(np.diff(all_g[order]) == 0):
            raise ValueError("nonlocal average: global point ids are not unique")
        self._order = order  # gathered position -> global-id order
        xg, wg = all_x[order], all_w[order]
        rows, cols, vals = [], [], []
        cut2 = (CUTOFF * length) ** 2
        for a in range(0, n, _CHUNK):
            xc = coords[a : a + _CHUNK]
            d2 = ((xc[:, None, :] - xg[None, :, :]) ** 2).sum(axis=2)
            for i in range(xc.shape[0]):
                j = np.flatnonzero(d2[i] <= cut2)
                aw = np.exp(-0.5 * d2[i, j] / length**2) * wg[j]
                s = aw.sum()
                if not s > 0:
                    raise ValueError("nonlocal average: a point has no positive weight in its neighbourhood")
                rows.append(np.full(j.size, a + i))
                cols.append(j)
                vals.append(aw / s)
        self.W = sp.csr_matrix(
            (np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))), shape=(n, xg.shape[0])
        )
        self.W.sort_indices()
        self.n_total = xg.shape[0]

    def _gather(self, a: np.ndarray) -> np.ndarray:
        if self.comm is None or self.comm.size == 1:
            return np.array(a, copy=True)
        return np.concatenate(self.comm.allgather(np.asarray(a)), axis=0)

    @property
    def neighbours(self) -> float:
        """Mean number of points each owned point averages over."""
        return self.W.nnz / max(self.n_owned, 1)

    def apply(self, f: np.ndarray) -> np.ndarray:
        """W f for the owned points' field ``f`` (n_owned, ...); collective."""
        f = np.asarray(f, dtype=float)
        if f.shape[0] != self.n_owned:
            raise ValueError(f"nonlocal average: field of {f.shape[0]} points, expected {self.n_owned}")
        shape = f.shape
        g = self._gather(f.reshape(self.n_owned, -1))[self._order]
        return np.asarray(self.W @ g).reshape(shape)
