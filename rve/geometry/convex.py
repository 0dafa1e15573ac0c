"""Exact signed distance to the convex hull of points (2D or 3D) and its Minkowski rounding.

:func:`convex_sdf`: the largest facet-plane distance inside, the distance to the nearest hull
facet (segment / triangle) outside (numba). Its Minkowski rounding by r is exactly
``convex_sdf - r`` (:func:`convex_levelset`). The synthetic parents and the chart shapes of
:mod:`rve.grains` are built from it.
"""

from __future__ import annotations

import numba as nb
import numpy as np
from scipy.spatial import ConvexHull

from .levelset import LevelSet

__all__ = ["convex_sdf", "convex_levelset"]


@nb.njit(cache=True)
def _seg_dist2(px, py, ax, ay, bx, by):
    ex = bx - ax
    ey = by - ay
    ll = ex * ex + ey * ey
    t = 0.0
    if ll > 0.0:
        t = ((px - ax) * ex + (py - ay) * ey) / ll
        t = min(1.0, max(0.0, t))
    dx = px - ax - t * ex
    dy = py - ay - t * ey
    return dx * dx + dy * dy


@nb.njit(cache=True, inline="always")
def _dot3(ax, ay, az, bx, by, bz):
    return ax * bx + ay * by + az * bz


@nb.njit(cache=True)
def _tri_dist2(px, py, pz, ax, ay, az, bx, by, bz, cx, cy, cz):
    """Squared distance from p to triangle abc (closest point by Voronoi regions, Ericson 5.1.5),
    scalars only (no allocation)."""
    abx, aby, abz = bx - ax, by - ay, bz - az
    acx, acy, acz = cx - ax, cy - ay, cz - az
    d1 = _dot3(abx, aby, abz, px - ax, py - ay, pz - az)
    d2 = _dot3(acx, acy, acz, px - ax, py - ay, pz - az)
    if d1 <= 0.0 and d2 <= 0.0:
        qx, qy, qz = ax, ay, az
    else:
        d3 = _dot3(abx, aby, abz, px - bx, py - by, pz - bz)
        d4 = _dot3(acx, acy, acz, px - bx, py - by, pz - bz)
        vc = d1 * d4 - d3 * d2
        d5 = _dot3(abx, aby, abz, px - cx, py - cy, pz - cz)
        d6 = _dot3(acx, acy, acz, px - cx, py - cy, pz - cz)
        vb = d5 * d2 - d1 * d6
        va = d3 * d6 - d5 * d4
        if d3 >= 0.0 and d4 <= d3:
            qx, qy, qz = bx, by, bz
        elif vc <= 0.0 and d1 >= 0.0 and d3 <= 0.0:
            t = d1 / (d1 - d3)
            qx, qy, qz = ax + t * abx, ay + t * aby, az + t * abz
        elif d6 >= 0.0 and d5 <= d6:
            qx, qy, qz = cx, cy, cz
        elif vb <= 0.0 and d2 >= 0.0 and d6 <= 0.0:
            t = d2 / (d2 - d6)
            qx, qy, qz = ax + t * acx, ay + t * acy, az + t * acz
        elif va <= 0.0 and (d4 - d3) >= 0.0 and (d5 - d6) >= 0.0:
            t = (d4 - d3) / ((d4 - d3) + (d5 - d6))
            qx, qy, qz = bx + t * (cx - bx), by + t * (cy - by), bz + t * (cz - bz)
        else:
            den = 1.0 / (va + vb + vc)
            v = vb * den
            w = vc * den
            qx, qy, qz = ax + abx * v + acx * w, ay + aby * v + acy * w, az + abz * v + acz * w
    return (px - qx) ** 2 + (py - qy) ** 2 + (pz - qz) ** 2


@nb.njit(cache=True)
def _convex_sdf_kernel(pts, normals, offsets, verts, simplices, out):
    """Exact signed distance to the convex polytope {x : normals.x + offsets <= 0}: the largest
    plane distance inside, the distance to the nearest facet (segment / triangle) outside."""
    n, dim = pts.shape
    for i in range(n):
        best = -1.0e300
        for f in range(normals.shape[0]):
            v = offsets[f]
            for k in range(dim):
                v += normals[f, k] * pts[i, k]
            if v > best:
                best = v
        if best <= 0.0:
            out[i] = best
            continue
        d2 = 1.0e300
        for f in range(simplices.shape[0]):
            if dim == 2:
                a = simplices[f, 0]
                b = simplices[f, 1]
                q = _seg_dist2(pts[i, 0], pts[i, 1], verts[a, 0], verts[a, 1], verts[b, 0], verts[b, 1])
            else:
                a = simplices[f, 0]
                b = simplices[f, 1]
                c = simplices[f, 2]
                q = _tri_dist2(
                    pts[i, 0],
                    pts[i, 1],
                    pts[i, 2],
                    verts[a, 0],
                    verts[a, 1],
                    verts[a, 2],
                    verts[b, 0],
                    verts[b, 1],
                    verts[b, 2],
                    verts[c, 0],
                    verts[c, 1],
                    verts[c, 2],
                )
            if q < d2:
                d2 = q
        out[i] = np.sqrt(d2)


def convex_sdf(vertices, points) -> np.ndarray:
    """Exact signed distance from points (n, dim) to the convex hull of vertices (m, dim),
    dim 2 or 3: the largest facet-plane distance inside, the distance to the nearest facet
    (segment / triangle of the hull) outside."""
    v = np.asarray(vertices, dtype=np.float64)
    if v.ndim != 2 or v.shape[1] not in (2, 3) or len(v) < v.shape[1] + 1:
        raise ValueError(f"vertices: shape {v.shape}; allowed: (m >= dim + 1, 2 or 3)")
    p = np.ascontiguousarray(np.asarray(points, dtype=np.float64).reshape(-1, v.shape[1]))
    hull = ConvexHull(v)
    out = np.empty(len(p))
    _convex_sdf_kernel(
        p,
        np.ascontiguousarray(hull.equations[:, :-1]),
        np.ascontiguousarray(hull.equations[:, -1]),
        np.ascontiguousarray(v),
        np.ascontiguousarray(hull.simplices.astype(np.int64)),
        out,
    )
    return out


def _grid_for(points_extent_lo, points_extent_hi, spacing, margin):
    lo = np.asarray(points_extent_lo) - margin * spacing
    hi = np.asarray(points_extent_hi) + margin * spacing
    n = np.ceil((hi - lo) / spacing).astype(int) + 1
    axes = [lo[a] + spacing * np.arange(n[a]) for a in range(len(lo))]
    return lo, n, axes


def convex_levelset(vertices, rounding: float = 0.0, *, spacing: float, margin: int = 3) -> LevelSet:
    """LevelSet of the convex hull of vertices rounded by a Minkowski offset ``rounding`` (>= 0)."""
    v = np.asarray(vertices, dtype=np.float64)
    r = float(rounding)
    if not (np.isfinite(r) and r >= 0):
        raise ValueError(f"rounding: {rounding!r}; allowed: a finite value >= 0")
    g = float(spacing)
    if not (np.isfinite(g) and g > 0):
        raise ValueError(f"spacing: {spacing!r}; allowed: a finite value > 0")
    if int(margin) != margin or margin < 1:
        raise ValueError(f"margin: {margin!r}; allowed: an integer >= 1")
    lo, n, axes = _grid_for(v.min(axis=0) - r, v.max(axis=0) + r, g, margin)
    pts = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, v.shape[1])
    phi = convex_sdf(v, pts).reshape(tuple(n)) - r
    return LevelSet(phi, lo, g)
