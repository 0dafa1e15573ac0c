"""Re-initialization of a level set to a signed distance (|grad phi| ~ 1) on the same grid.

The surface is the zero set of the cubic B-spline interpolant of the input grid (padded by
quadratic extrapolation); each grid point gets the distance to its foot point on it, found by
Newton iterations on the closest-point (KKT) system started from the nearest contour /
marching-cubes vertex. Its accuracy (implicit circles, spheres and ellipses against their exact
distance) is measured in ``tests/rve/geometry/test_reinitialize.py`` and listed in
docs/theory.md ("Level sets").

Kernels first (numba, arrays and scalars only), :func:`reinitialize` after them.
"""

from __future__ import annotations

import math
import numbers

import numba as nb
import numpy as np
from scipy import ndimage
from scipy.spatial import cKDTree
from skimage import measure

from .grid import _check_dtype, _int_at_least
from .levelset import LevelSet

__all__ = ["reinitialize"]


@nb.njit(cache=True, inline="always")
def _bweights(t, cubic):
    """Uniform B-spline weights of the 4 nodes i-1..i+2 at offset t from node i, and their
    first and second derivatives; ``cubic=False`` gives the linear hat functions (Eq. B.1)."""
    if cubic:
        s = 1.0 - t
        t2 = t * t
        t3 = t2 * t
        w = (
            s * s * s / 6.0,
            (3.0 * t3 - 6.0 * t2 + 4.0) / 6.0,
            (-3.0 * t3 + 3.0 * t2 + 3.0 * t + 1.0) / 6.0,
            t3 / 6.0,
        )
        d = (-0.5 * s * s, 1.5 * t2 - 2.0 * t, -1.5 * t2 + t + 0.5, 0.5 * t2)
        e = (s, 3.0 * t - 2.0, 1.0 - 3.0 * t, t)
    else:
        w = (0.0, 1.0 - t, t, 0.0)
        d = (0.0, -1.0, 1.0, 0.0)
        e = (0.0, 0.0, 0.0, 0.0)
    return w, d, e


@nb.njit(cache=True, inline="always")
def _node(x, n):
    """Base node and offset of coordinate x (index units) on an axis of n nodes, clamped so the
    4 nodes i-1..i+2 exist (beyond, the end polynomial piece is extrapolated)."""
    i = int(math.floor(x))
    i = min(max(i, 1), n - 3)
    return i, x - i


@nb.njit(cache=True)
def _spline2(c, cubic, x, y):
    """Value, gradient and Hessian (fxx, fxy, fyy) of the 2D spline with coefficients c
    (separable sums: contract y first, then x)."""
    i, tx = _node(x, c.shape[0])
    j, ty = _node(y, c.shape[1])
    wx, dx, ex = _bweights(tx, cubic)
    wy, dy, ey = _bweights(ty, cubic)
    f = fx = fy = fxx = fxy = fyy = 0.0
    for a in range(4):
        s0 = s1 = s2 = 0.0
        for b in range(4):
            v = c[i - 1 + a, j - 1 + b]
            s0 += wy[b] * v
            s1 += dy[b] * v
            s2 += ey[b] * v
        f += wx[a] * s0
        fx += dx[a] * s0
        fxx += ex[a] * s0
        fy += wx[a] * s1
        fxy += dx[a] * s1
        fyy += wx[a] * s2
    return f, fx, fy, fxx, fxy, fyy


@nb.njit(cache=True)
def _spline3(c, cubic, x, y, z):
    """Value, gradient and Hessian (xx, yy, zz, xy, xz, yz) of the 3D spline c (separable
    sums: contract z, then y, then x)."""
    i, tx = _node(x, c.shape[0])
    j, ty = _node(y, c.shape[1])
    k, tz = _node(z, c.shape[2])
    wx, dx, ex = _bweights(tx, cubic)
    wy, dy, ey = _bweights(ty, cubic)
    wz, dz, ez = _bweights(tz, cubic)
    f = fx = fy = fz = fxx = fyy = fzz = fxy = fxz = fyz = 0.0
    for a in range(4):
        s00 = s10 = s20 = s01 = s11 = s02 = 0.0
        for b in range(4):
            z0 = z1 = z2 = 0.0
            for q in range(4):
                v = c[i - 1 + a, j - 1 + b, k - 1 + q]
                z0 += wz[q] * v
                z1 += dz[q] * v
                z2 += ez[q] * v
            s00 += wy[b] * z0
            s10 += dy[b] * z0
            s20 += ey[b] * z0
            s01 += wy[b] * z1
            s11 += dy[b] * z1
            s02 += wy[b] * z2
        f += wx[a] * s00
        fx += dx[a] * s00
        fxx += ex[a] * s00
        fy += wx[a] * s10
        fxy += dx[a] * s10
        fyy += wx[a] * s20
        fz += wx[a] * s01
        fxz += dx[a] * s01
        fyz += wx[a] * s11
        fzz += wx[a] * s02
    return f, fx, fy, fz, fxx, fyy, fzz, fxy, fxz, fyz


@nb.njit(cache=True)
def _project2(c, cubic, pts, iterations):
    """Newton steps p <- p - f grad f / |grad f|^2 (at most 1 cell each) onto the zero set."""
    for n in range(pts.shape[0]):
        for _ in range(iterations):
            f, fx, fy, _a, _b, _c = _spline2(c, cubic, pts[n, 0], pts[n, 1])
            gg = fx * fx + fy * fy
            if gg < 1e-300:
                break
            s = f / gg
            ln = abs(s) * math.sqrt(gg)
            if ln > 1.0:
                s /= ln
            pts[n, 0] -= s * fx
            pts[n, 1] -= s * fy


@nb.njit(cache=True)
def _project3(c, cubic, pts, iterations):
    """3D version of :func:`_project2`."""
    for n in range(pts.shape[0]):
        for _ in range(iterations):
            f, fx, fy, fz, _a, _b, _c, _d, _e, _f = _spline3(c, cubic, pts[n, 0], pts[n, 1], pts[n, 2])
            gg = fx * fx + fy * fy + fz * fz
            if gg < 1e-300:
                break
            s = f / gg
            ln = abs(s) * math.sqrt(gg)
            if ln > 1.0:
                s /= ln
            pts[n, 0] -= s * fx
            pts[n, 1] -= s * fy
            pts[n, 2] -= s * fz


@nb.njit(cache=True)
def _closest2(c, cubic, xs, ys, dstart, maxit, out):
    """Distance from each xs[n] to the spline's zero set by Newton on the KKT system of
    min |y - x|^2 s.t. f(y) = 0, from the start ys[n] (a zero-set point at distance dstart[n]).

    Step: [[I + lam H, g], [g^T, 0]] [dy, dlam] = -[y - x + lam g, f], lam = (x - y).g/|g|^2;
    where I + lam H is not positive definite (near the medial axis) the step is the
    first-order one of Chopp (2001); steps are clipped to half a cell. out[n] = min(dstart,
    |x - y|) for a final y on the zero set, which never exceeds the true distance's upper bound.
    """
    for n in range(xs.shape[0]):
        px = xs[n, 0]
        py = xs[n, 1]
        yx = ys[n, 0]
        yy = ys[n, 1]
        best = dstart[n]
        for _ in range(maxit):
            f, gx, gy, hxx, hxy, hyy = _spline2(c, cubic, yx, yy)
            gg = gx * gx + gy * gy
            if gg < 1e-300:
                break
            rx = px - yx
            ry = py - yy
            lam = (rx * gx + ry * gy) / gg
            # tangential residual and distance to the zero set of the current point
            tx = rx - lam * gx
            ty = ry - lam * gy
            tn = math.sqrt(tx * tx + ty * ty)
            fo = abs(f) / math.sqrt(gg)
            if fo < 1e-12 and tn < 1e-10:
                break
            a11 = 1.0 + lam * hxx
            a12 = lam * hxy
            a22 = 1.0 + lam * hyy
            det = a11 * a22 - a12 * a12
            ok = a11 > 1e-3 and det > 1e-6
            if ok:
                # r1 = y - x + lam g = -(tangential residual)
                r1x = -tx
                r1y = -ty
                ux = (a22 * r1x - a12 * r1y) / det
                uy = (a11 * r1y - a12 * r1x) / det
                vx = (a22 * gx - a12 * gy) / det
                vy = (a11 * gy - a12 * gx) / det
                gv = gx * vx + gy * vy
                ok = gv > 1e-12 * gg
            if ok:
                dlam = (f - (gx * ux + gy * uy)) / gv
                sx = -(ux + vx * dlam)
                sy = -(uy + vy * dlam)
            else:
                sx = tx - f * gx / gg
                sy = ty - f * gy / gg
            sl = math.sqrt(sx * sx + sy * sy)
            if sl > 0.5:
                sx *= 0.5 / sl
                sy *= 0.5 / sl
            yx += sx
            yy += sy
        # land exactly on the zero set, then compare with the start
        for _ in range(3):
            f, gx, gy, _a, _b, _c = _spline2(c, cubic, yx, yy)
            gg = gx * gx + gy * gy
            if gg < 1e-300:
                break
            yx -= f * gx / gg
            yy -= f * gy / gg
        f, gx, gy, _a, _b, _c = _spline2(c, cubic, yx, yy)
        gg = gx * gx + gy * gy
        if gg > 1e-300 and abs(f) <= 1e-9 * math.sqrt(gg):
            d = math.sqrt((px - yx) ** 2 + (py - yy) ** 2)
            if d < best:
                best = d
        out[n] = best


@nb.njit(cache=True)
def _closest3(c, cubic, xs, ys, dstart, maxit, out):
    """3D version of :func:`_closest2`."""
    for n in range(xs.shape[0]):
        px = xs[n, 0]
        py = xs[n, 1]
        pz = xs[n, 2]
        yx = ys[n, 0]
        yy = ys[n, 1]
        yz = ys[n, 2]
        best = dstart[n]
        for _ in range(maxit):
            f, gx, gy, gz, hxx, hyy, hzz, hxy, hxz, hyz = _spline3(c, cubic, yx, yy, yz)
            gg = gx * gx + gy * gy + gz * gz
            if gg < 1e-300:
                break
            rx = px - yx
            ry = py - yy
            rz = pz - yz
            lam = (rx * gx + ry * gy + rz * gz) / gg
            tx = rx - lam * gx
            ty = ry - lam * gy
            tz = rz - lam * gz
            tn = math.sqrt(tx * tx + ty * ty + tz * tz)
            fo = abs(f) / math.sqrt(gg)
            if fo < 1e-12 and tn < 1e-10:
                break
            a11 = 1.0 + lam * hxx
            a22 = 1.0 + lam * hyy
            a33 = 1.0 + lam * hzz
            a12 = lam * hxy
            a13 = lam * hxz
            a23 = lam * hyz
            c11 = a22 * a33 - a23 * a23
            c12 = a13 * a23 - a12 * a33
            c13 = a12 * a23 - a13 * a22
            c22 = a11 * a33 - a13 * a13
            c23 = a12 * a13 - a11 * a23
            c33 = a11 * a22 - a12 * a12
            det = a11 * c11 + a12 * c12 + a13 * c13
            ok = a11 > 1e-3 and c33 > 1e-6 and det > 1e-9
            if ok:
                ux = (c11 * -tx + c12 * -ty + c13 * -tz) / det
                uy = (c12 * -tx + c22 * -ty + c23 * -tz) / det
                uz = (c13 * -tx + c23 * -ty + c33 * -tz) / det
                vx = (c11 * gx + c12 * gy + c13 * gz) / det
                vy = (c12 * gx + c22 * gy + c23 * gz) / det
                vz = (c13 * gx + c23 * gy + c33 * gz) / det
                gv = gx * vx + gy * vy + gz * vz
                ok = gv > 1e-12 * gg
            if ok:
                dlam = (f - (gx * ux + gy * uy + gz * uz)) / gv
                sx = -(ux + vx * dlam)
                sy = -(uy + vy * dlam)
                sz = -(uz + vz * dlam)
            else:
                sx = tx - f * gx / gg
                sy = ty - f * gy / gg
                sz = tz - f * gz / gg
            sl = math.sqrt(sx * sx + sy * sy + sz * sz)
            if sl > 0.5:
                sx *= 0.5 / sl
                sy *= 0.5 / sl
                sz *= 0.5 / sl
            yx += sx
            yy += sy
            yz += sz
        for _ in range(3):
            f, gx, gy, gz, _a, _b, _c, _d, _e, _f = _spline3(c, cubic, yx, yy, yz)
            gg = gx * gx + gy * gy + gz * gz
            if gg < 1e-300:
                break
            yx -= f * gx / gg
            yy -= f * gy / gg
            yz -= f * gz / gg
        f, gx, gy, gz, _a, _b, _c, _d, _e, _f = _spline3(c, cubic, yx, yy, yz)
        gg = gx * gx + gy * gy + gz * gz
        if gg > 1e-300 and abs(f) <= 1e-9 * math.sqrt(gg):
            d = math.sqrt((px - yx) ** 2 + (py - yy) ** 2 + (pz - yz) ** 2)
            if d < best:
                best = d
        out[n] = best


_SPLINE_PAD = 16


def _pad_quadratic(a, p):
    """Pad every axis by p points extrapolated with f(-k) = 3 f(0) - 3 f(k) + f(2k) (exact for
    quadratics, so the spline of a smooth field stays smooth across the grid border)."""
    for ax in range(a.ndim):
        n = a.shape[ax]
        k = np.arange(1, p + 1)
        take = lambda i, a=a, ax=ax: np.take(a, i, axis=ax)  # noqa: E731
        lo = 3.0 * take([0]) - 3.0 * take(k) + take(2 * k)
        hi = 3.0 * take([n - 1]) - 3.0 * take(n - 1 - k) + take(n - 1 - 2 * k)
        a = np.concatenate([np.flip(lo, axis=ax), a, hi], axis=ax)
    return a


def _spline_coefficients(phi, order):
    """Coefficients of the interpolating spline of a grid, and the index shift of the grid in
    them (grid index x is x + shift in the coefficient array).

    order 3: cubic B-spline (``scipy.ndimage.spline_filter``) of the grid padded by quadratic
    extrapolation, so the spline's zero set is not disturbed by the grid border (a quadratic
    field is reproduced exactly); order 1: the grid itself ((bi/tri)linear interpolation,
    Eq. B.1), padded likewise.
    """
    p = max(2, min(_SPLINE_PAD, (min(phi.shape) - 1) // 2))
    padded = _pad_quadratic(phi, p)
    if order == 3:
        padded = ndimage.spline_filter(padded, order=3, mode="mirror")
    return np.ascontiguousarray(padded), float(p)


def _surface_vertices(phi):
    """Points (index units) on the linear-interpolation zero set of the grid: the vertices of
    ``find_contours`` (2D) or ``marching_cubes`` (3D), about one per cell crossed."""
    if phi.ndim == 2:
        return np.concatenate(measure.find_contours(phi, 0.0))
    return measure.marching_cubes(phi, 0.0)[0].astype(np.float64)


def reinitialize(levelset, *, order=3, band_cells=np.inf, iterations=20, dtype=np.float64):
    """A signed-distance version (|grad phi| ~ 1) of ``levelset`` on the same grid.

    The surface is the zero set of the ``order`` interpolant of ``levelset.phi`` (3: cubic
    B-spline of the grid, padded by linear extrapolation; 1: the (bi/tri)linear interpolant of
    Eq. B.1). Its points are located by ``skimage.measure.find_contours`` (2D) /
    ``marching_cubes`` (3D) and projected onto the zero set by Newton steps; every grid point
    takes the distance to the nearest of them (``cKDTree``), then, if within ``band_cells``
    of it (default: every point), the distance to its foot point, found by Newton iterations on
    the closest-point (KKT) system with the spline's exact Hessian (a second-order variant of
    Chopp, SIAM J. Sci. Comput. 2001). The sign is that of the original phi. The distance is
    never larger than the nearest-vertex one, which is accurate to ~ h^2 / (8 d) (h <= 1.4
    cells: vertex spacing, d: distance) where the iteration cannot converge (medial axis).

    For a general smooth implicit function the error is that of the spline's zero set,
    O(g^4 f'''' / |grad f|); order 1 is far less accurate (docs/theory.md, "Level sets"). Corners
    and features smaller than ~2 cells are rounded at the cell scale.
    """
    if not isinstance(levelset, LevelSet):
        raise ValueError(f"levelset: {type(levelset).__name__}; allowed: an rve.levelset.LevelSet")
    if order not in (1, 3):
        raise ValueError(f"order: {order!r}; allowed: 1 (linear) or 3 (cubic spline)")
    if isinstance(band_cells, bool) or not isinstance(band_cells, numbers.Real) or not band_cells >= 0:
        raise ValueError(f"band_cells: {band_cells!r}; allowed: a number >= 0 (inf: all points)")
    iterations = _int_at_least("iterations", iterations, 0)
    dt = _check_dtype(dtype)
    phi = np.asarray(levelset.phi, dtype=np.float64)
    if not (phi.min() < 0.0 < phi.max()):
        raise ValueError(
            f"levelset: phi range [{phi.min():g}, {phi.max():g}] has no zero level; "
            "allowed: a level set with both negative (inside) and positive (outside) values"
        )
    coeffs, shift = _spline_coefficients(phi, order)
    cubic = order == 3
    project = _project2 if phi.ndim == 2 else _project3
    closest = _closest2 if phi.ndim == 2 else _closest3
    verts = np.ascontiguousarray(_surface_vertices(phi) + shift)
    project(coeffs, cubic, verts, 4)
    idx = (
        np.stack(
            [
                m.ravel()
                for m in np.meshgrid(*[np.arange(n, dtype=np.float64) for n in phi.shape], indexing="ij")
            ],
            1,
        )
        + shift
    )
    d, near = cKDTree(verts).query(idx)
    sel = np.nonzero(d <= band_cells)[0]
    if sel.size and iterations:
        out = np.empty(sel.size)
        closest(
            coeffs,
            cubic,
            np.ascontiguousarray(idx[sel]),
            np.ascontiguousarray(verts[near[sel]]),
            np.ascontiguousarray(d[sel]),
            iterations,
            out,
        )
        d[sel] = out
    d = d.reshape(phi.shape) * levelset.spacing
    out = np.where(phi < 0.0, -d, d)
    return LevelSet(out.astype(dt), levelset.origin, levelset.spacing)
