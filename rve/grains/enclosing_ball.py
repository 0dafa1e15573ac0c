"""The exact minimal enclosing circle (2D) / sphere (3D) of a point set (Welzl 1991, randomised incremental).

Kernels first (numba, arrays only), :func:`min_enclosing_ball` after them.
"""

from __future__ import annotations

import numba as nb
import numpy as np
from scipy.spatial import ConvexHull

__all__ = ["min_enclosing_ball"]


@nb.njit(cache=True)
def _ball2(a, b):
    c = 0.5 * (a + b)
    return c, 0.5 * np.sqrt(np.sum((a - b) ** 2))


@nb.njit(cache=True)
def _ball3(a, b, c):
    """Smallest ball with a, b, c on its boundary: their circumcircle (in their plane)."""
    d = a.shape[0]
    u = b - a
    v = c - a
    if d == 2:
        den = 2.0 * (u[0] * v[1] - u[1] * v[0])
        uu = u[0] * u[0] + u[1] * u[1]
        vv = v[0] * v[0] + v[1] * v[1]
        scale = max(uu, vv)
        if abs(den) <= 1e-14 * scale:
            # collinear: the diameter ball of the farthest pair
            c1, r1 = _ball2(a, b)
            c2, r2 = _ball2(a, c)
            c3, r3 = _ball2(b, c)
            if r1 >= r2 and r1 >= r3:
                return c1, r1
            if r2 >= r3:
                return c2, r2
            return c3, r3
        cen = np.empty(2)
        cen[0] = a[0] + (v[1] * uu - u[1] * vv) / den
        cen[1] = a[1] + (u[0] * vv - v[0] * uu) / den
        return cen, np.sqrt(np.sum((cen - a) ** 2))
    w = np.empty(3)
    w[0] = u[1] * v[2] - u[2] * v[1]
    w[1] = u[2] * v[0] - u[0] * v[2]
    w[2] = u[0] * v[1] - u[1] * v[0]
    ww = np.sum(w * w)
    uu = np.sum(u * u)
    vv = np.sum(v * v)
    if ww <= 1e-28 * max(uu, vv) ** 2:
        c1, r1 = _ball2(a, b)
        c2, r2 = _ball2(a, c)
        c3, r3 = _ball2(b, c)
        if r1 >= r2 and r1 >= r3:
            return c1, r1
        if r2 >= r3:
            return c2, r2
        return c3, r3
    vxw = np.empty(3)
    vxw[0] = v[1] * w[2] - v[2] * w[1]
    vxw[1] = v[2] * w[0] - v[0] * w[2]
    vxw[2] = v[0] * w[1] - v[1] * w[0]
    wxu = np.empty(3)
    wxu[0] = w[1] * u[2] - w[2] * u[1]
    wxu[1] = w[2] * u[0] - w[0] * u[2]
    wxu[2] = w[0] * u[1] - w[1] * u[0]
    cen = a + (uu * vxw + vv * wxu) / (2.0 * ww)
    return cen, np.sqrt(np.sum((cen - a) ** 2))


@nb.njit(cache=True)
def _ball4(a, b, c, e):
    """Circumsphere of a tetrahedron (3D); falls back to the largest face circle if flat."""
    m = np.empty((3, 3))
    rhs = np.empty(3)
    pts = (b, c, e)
    aa = np.sum(a * a)
    for r in range(3):
        p = pts[r]
        for k in range(3):
            m[r, k] = 2.0 * (p[k] - a[k])
        rhs[r] = np.sum(p * p) - aa
    det = np.linalg.det(m)
    scale = max(np.sum((b - a) ** 2), np.sum((c - a) ** 2), np.sum((e - a) ** 2))
    if abs(det) <= 1e-12 * scale**1.5:
        best_c, best_r = _ball3(a, b, c)
        for trip in range(3):
            if trip == 0:
                cc, rr = _ball3(a, b, e)
            elif trip == 1:
                cc, rr = _ball3(a, c, e)
            else:
                cc, rr = _ball3(b, c, e)
            if rr > best_r:
                best_c, best_r = cc, rr
        return best_c, best_r
    cen = np.linalg.solve(m, rhs)
    return cen, np.sqrt(np.sum((cen - a) ** 2))


@nb.njit(cache=True)
def _outside(p, c, r, tol):
    return np.sqrt(np.sum((p - c) ** 2)) > r + tol


@nb.njit(cache=True)
def _min_ball(pts, tol):
    """Minimal enclosing ball of pts (n, d), d = 2 or 3; pts must be randomly shuffled.

    Welzl (1991) in its randomised incremental (loop) form; expected O(n).
    """
    n, d = pts.shape
    c = pts[0].copy()
    r = 0.0
    for i in range(1, n):
        if _outside(pts[i], c, r, tol):
            c = pts[i].copy()
            r = 0.0
            for j in range(i):
                if _outside(pts[j], c, r, tol):
                    c, r = _ball2(pts[i], pts[j])
                    for k in range(j):
                        if _outside(pts[k], c, r, tol):
                            c, r = _ball3(pts[i], pts[j], pts[k])
                            if d == 3:
                                for m in range(k):
                                    if _outside(pts[m], c, r, tol):
                                        c, r = _ball4(pts[i], pts[j], pts[k], pts[m])
    return c, r


def min_enclosing_ball(points) -> tuple[np.ndarray, float]:
    """Exact minimal enclosing circle (2D) / sphere (3D) of points (n, dim): (center, radius)."""
    p = np.asarray(points, dtype=np.float64)
    if p.ndim != 2 or p.shape[1] not in (2, 3) or len(p) < 1:
        raise ValueError(f"points: shape {p.shape}; allowed: (n >= 1, 2 or 3)")
    if not np.all(np.isfinite(p)):
        raise ValueError("points: contains NaN or inf; allowed: finite values")
    if len(p) > p.shape[1] + 1:
        try:
            p = p[ConvexHull(p).vertices]
        except Exception:  # degenerate (flat) point sets: use them all
            pass
    rng = np.random.default_rng(12345)  # fixed: the result is exact, the order only sets the cost
    p = np.ascontiguousarray(p[rng.permutation(len(p))])
    scale = float(np.max(np.abs(p - p.mean(axis=0)))) + 1e-300
    c, r = _min_ball(p, 1e-12 * scale)
    return np.asarray(c), float(r)
