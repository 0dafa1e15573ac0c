"""Level-set construction: analytic shapes, binary images and re-initialization (thesis App. B.1).

Every function returns a :class:`rve.levelset.LevelSet` (phi < 0 inside, signed distance,
float64 unless ``dtype=np.float32`` is asked for) on a uniform grid that is centred on the shape.

Grid
    The spacing ``g`` is either given or ``(largest bounding-box side) / cells_across``; the grid
    then reaches at least ``margin`` cells beyond the surface on every side (surface nodes and the
    smoothed Heaviside of Eq. B.3 need valid values around the surface). A grid point sits on the
    centre of the bounding box.

Which phi is exact
    * ``disc``, ``sphere``: exact signed distance ``|x| - r``.
    * ``rounded_polygon``, ``rounded_polyhedron``: exact signed distance to the polygon /
      convex polytope (distance to edges / triangles, plane distance inside a convex polytope),
      minus the corner radius (Minkowski sum with a disc / sphere: the given vertices are the
      centres of the corner arcs). Exact for convex polygons and polytopes.
    * ``ellipse``, ``ellipsoid``, ``superellipse``, ``superquadric``: no closed-form distance; an
      implicit function (``s * (gauge(x) - 1)``, the gauge being homogeneous of degree 1) is
      sampled and turned into a signed distance by :func:`reinitialize`.
    * ``from_image`` / ``from_voxels``: exact Euclidean distance transform of the voxel set,
      half-voxel corrected so that the zero level lies on the voxel faces, optionally smoothed and
      re-initialized.

Re-initialization (:func:`reinitialize`, default ``order=3``): the surface is the zero set of
the cubic B-spline interpolant of the input grid (padded by quadratic extrapolation); each
grid point gets the distance to its foot point on it, found by Newton iterations on the
closest-point (KKT) system started from the nearest contour / marching-cubes vertex. Measured
(tests/rve/test_shapes.py): implicit circle / sphere ``|x|^2 - r^2`` -> ``|x| - r`` to 5e-12
cells at every grid point; ellipse 2:1 at 40 cells across vs the exact ellipse distance:
1.3e-5 cells (2e-6 at 80, 1.3e-4 at 20 cells across). Near the surface (2 cells)
| |grad phi| - 1 | by central differences is what an exact distance gives at the same
curvature: < 1e-3 for r = 20 cells, 0.009 for the 2:1 ellipse (tip radius 5 cells).

Images: the raw half-voxel-corrected EDT has the pixel staircase (| |grad phi| - 1 | up to 0.3
at the surface, zero level within half a voxel of the true boundary). The default
``smooth=1.5`` (Gaussian of 1.5 voxels, its curvature shrinkage compensated, then
re-initialized) gives | |grad phi| - 1 | ~ 0.02-0.06 near the surface, keeps the zero level
within half a voxel and the volume within ~1 % of the voxel count, also for grains only
10-18 voxels across (uncompensated smoothing loses 9-19 % there).

Kernels first (numba, arrays and scalars only), the validated public functions after them.
"""

from __future__ import annotations

import math
import numbers

import numba as nb
import numpy as np
from scipy import ndimage
from scipy.spatial import ConvexHull, cKDTree
from scipy.spatial import QhullError
from skimage import measure

from .levelset import LevelSet

__all__ = [
    "disc",
    "sphere",
    "ellipse",
    "ellipsoid",
    "rounded_polygon",
    "rounded_polyhedron",
    "superellipse",
    "superquadric",
    "from_image",
    "from_voxels",
    "reinitialize",
]


# --------------------------------------------------------------------------------------------
# kernels
# --------------------------------------------------------------------------------------------


@nb.njit(cache=True)
def _polygon_sdf(px, py, vx, vy, out):
    """Signed distance of points (px, py) to the closed simple polygon (vx, vy); < 0 inside.

    Distance: minimum over edges of the point-to-segment distance (exact). Sign: even-odd
    crossing rule.
    """
    n = vx.shape[0]
    for p in range(px.shape[0]):
        x = px[p]
        y = py[p]
        d2min = np.inf
        inside = False
        j = n - 1
        for i in range(n):
            ax = vx[j]
            ay = vy[j]
            ex = vx[i] - ax
            ey = vy[i] - ay
            wx = x - ax
            wy = y - ay
            t = (wx * ex + wy * ey) / (ex * ex + ey * ey)
            t = min(max(t, 0.0), 1.0)
            dx = wx - t * ex
            dy = wy - t * ey
            d2 = dx * dx + dy * dy
            if d2 < d2min:
                d2min = d2
            if (ay > y) != (vy[i] > y):
                xc = ax + (y - ay) * ex / ey
                if x < xc:
                    inside = not inside
            j = i
        d = math.sqrt(d2min)
        out[p] = -d if inside else d


@nb.njit(cache=True, inline="always")
def _triangle_dist2(px, py, pz, ax, ay, az, bx, by, bz, cx, cy, cz):
    """Squared distance from p to triangle abc (closest point by Voronoi regions, Ericson 5.1.5)."""
    abx = bx - ax
    aby = by - ay
    abz = bz - az
    acx = cx - ax
    acy = cy - ay
    acz = cz - az
    apx = px - ax
    apy = py - ay
    apz = pz - az
    d1 = abx * apx + aby * apy + abz * apz
    d2 = acx * apx + acy * apy + acz * apz
    if d1 <= 0.0 and d2 <= 0.0:
        return apx * apx + apy * apy + apz * apz
    bpx = px - bx
    bpy = py - by
    bpz = pz - bz
    d3 = abx * bpx + aby * bpy + abz * bpz
    d4 = acx * bpx + acy * bpy + acz * bpz
    if d3 >= 0.0 and d4 <= d3:
        return bpx * bpx + bpy * bpy + bpz * bpz
    cpx = px - cx
    cpy = py - cy
    cpz = pz - cz
    d5 = abx * cpx + aby * cpy + abz * cpz
    d6 = acx * cpx + acy * cpy + acz * cpz
    if d6 >= 0.0 and d5 <= d6:
        return cpx * cpx + cpy * cpy + cpz * cpz
    vc = d1 * d4 - d3 * d2
    if vc <= 0.0 and d1 >= 0.0 and d3 <= 0.0:
        v = d1 / (d1 - d3)
        qx = apx - v * abx
        qy = apy - v * aby
        qz = apz - v * abz
        return qx * qx + qy * qy + qz * qz
    vb = d5 * d2 - d1 * d6
    if vb <= 0.0 and d2 >= 0.0 and d6 <= 0.0:
        w = d2 / (d2 - d6)
        qx = apx - w * acx
        qy = apy - w * acy
        qz = apz - w * acz
        return qx * qx + qy * qy + qz * qz
    va = d3 * d6 - d5 * d4
    if va <= 0.0 and (d4 - d3) >= 0.0 and (d5 - d6) >= 0.0:
        w = (d4 - d3) / ((d4 - d3) + (d5 - d6))
        qx = bpx - w * (cx - bx)
        qy = bpy - w * (cy - by)
        qz = bpz - w * (cz - bz)
        return qx * qx + qy * qy + qz * qz
    denom = 1.0 / (va + vb + vc)
    v = vb * denom
    w = vc * denom
    qx = apx - v * abx - w * acx
    qy = apy - v * aby - w * acy
    qz = apz - v * abz - w * acz
    return qx * qx + qy * qy + qz * qz


@nb.njit(cache=True)
def _convex_polytope_sdf(pts, normals, offsets, tri, out):
    """Exact signed distance to a convex polytope {x : normals . x + offsets <= 0}.

    Inside (all plane values <= 0) the distance to the boundary is the largest plane value;
    outside it is the distance to the nearest boundary triangle tri[t] (3 vertices x 3 coords).
    """
    nf = normals.shape[0]
    nt = tri.shape[0]
    for p in range(pts.shape[0]):
        x = pts[p, 0]
        y = pts[p, 1]
        z = pts[p, 2]
        s = -np.inf
        for f in range(nf):
            v = normals[f, 0] * x + normals[f, 1] * y + normals[f, 2] * z + offsets[f]
            if v > s:
                s = v
        if s <= 0.0:
            out[p] = s
        else:
            d2min = np.inf
            for t in range(nt):
                d2 = _triangle_dist2(
                    x, y, z,
                    tri[t, 0, 0], tri[t, 0, 1], tri[t, 0, 2],
                    tri[t, 1, 0], tri[t, 1, 1], tri[t, 1, 2],
                    tri[t, 2, 0], tri[t, 2, 1], tri[t, 2, 2],
                )
                if d2 < d2min:
                    d2min = d2
            out[p] = math.sqrt(d2min)


@nb.njit(cache=True, inline="always")
def _bweights(t, cubic):
    """Uniform B-spline weights of the 4 nodes i-1..i+2 at offset t from node i, and their
    first and second derivatives; ``cubic=False`` gives the linear hat functions (Eq. B.1)."""
    if cubic:
        s = 1.0 - t
        t2 = t * t
        t3 = t2 * t
        w = (s * s * s / 6.0, (3.0 * t3 - 6.0 * t2 + 4.0) / 6.0,
             (-3.0 * t3 + 3.0 * t2 + 3.0 * t + 1.0) / 6.0, t3 / 6.0)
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
            f, fx, fy, fz, _a, _b, _c, _d, _e, _f = _spline3(c, cubic, pts[n, 0], pts[n, 1],
                                                              pts[n, 2])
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


# --------------------------------------------------------------------------------------------
# validation helpers
# --------------------------------------------------------------------------------------------


def _positive(name, value):
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise ValueError(f"{name}: {value!r}; allowed: a finite number > 0")
    v = float(value)
    if not (v > 0.0 and math.isfinite(v)):
        raise ValueError(f"{name}: {value!r}; allowed: a finite number > 0")
    return v


def _nonnegative(name, value):
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise ValueError(f"{name}: {value!r}; allowed: a finite number >= 0")
    v = float(value)
    if not (v >= 0.0 and math.isfinite(v)):
        raise ValueError(f"{name}: {value!r}; allowed: a finite number >= 0")
    return v


def _int_at_least(name, value, lo):
    if isinstance(value, bool) or not isinstance(value, numbers.Integral) or value < lo:
        raise ValueError(f"{name}: {value!r}; allowed: an integer >= {lo}")
    return int(value)


def _check_dtype(dtype):
    dt = np.dtype(dtype)
    if dt not in (np.dtype(np.float64), np.dtype(np.float32)):
        raise ValueError(f"dtype: {dtype!r}; allowed: numpy.float64 or numpy.float32")
    return dt


def _grid(lo, hi, spacing, cells_across, margin):
    """Grid (origin, shape, spacing) covering the box [lo, hi] plus ``margin`` cells each side.

    spacing None -> (largest side) / cells_across. A grid point sits at the box centre.
    """
    lo = np.asarray(lo, dtype=np.float64)
    hi = np.asarray(hi, dtype=np.float64)
    margin = _int_at_least("margin", margin, 1)
    if spacing is None:
        cells_across = _int_at_least("cells_across", cells_across, 4)
        g = float(np.max(hi - lo)) / cells_across
    else:
        g = _positive("spacing", spacing)
    centre = 0.5 * (lo + hi)
    half = 0.5 * (hi - lo)
    n = 2 * np.ceil(half / g - 1e-9 + margin).astype(np.int64) + 1
    if int(np.prod(n)) > 400_000_000:
        raise ValueError(
            f"spacing: {g!r} gives a grid of {tuple(int(v) for v in n)} points; "
            "allowed: at most 4e8 points (use a coarser spacing or fewer cells_across)"
        )
    origin = centre - 0.5 * (n - 1) * g
    return origin, tuple(int(v) for v in n), g


def _grid_coords(origin, shape, g):
    """Coordinates (n_points, dim) of all grid points, C order."""
    axes = [origin[a] + g * np.arange(n) for a, n in enumerate(shape)]
    mesh = np.meshgrid(*axes, indexing="ij")
    return np.stack([m.ravel() for m in mesh], axis=1)


def _finish(phi, origin, g, dtype):
    return LevelSet(np.ascontiguousarray(phi, dtype=_check_dtype(dtype)), origin, g)


# --------------------------------------------------------------------------------------------
# re-initialization
# --------------------------------------------------------------------------------------------


_SPLINE_PAD = 16


def _pad_quadratic(a, p):
    """Pad every axis by p points extrapolated with f(-k) = 3 f(0) - 3 f(k) + f(2k) (exact for
    quadratics, so the spline of a smooth field stays smooth across the grid border)."""
    for ax in range(a.ndim):
        n = a.shape[ax]
        k = np.arange(1, p + 1)
        take = lambda i: np.take(a, i, axis=ax)  # noqa: E731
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

    Accuracy, measured in tests/rve/test_shapes.py (order 3; implicit circle / sphere
    ``|x|^2 - r^2``, r = 20 cells, whose spline zero set is the exact circle): |phi - exact|
    < 1e-6 cells (measured 5e-12); | |grad phi| - 1 | < 1e-3 (central differences) within 2
    cells of the surface; ellipse 2:1 at 40 cells across: 1.3e-5 cells from the exact distance.
    For a general smooth implicit function the error is that of the spline's zero set,
    O(g^4 f'''' / |grad f|). order 1 is ~100x less accurate. Corners and features smaller than
    ~2 cells are rounded at the cell scale.
    """
    if not isinstance(levelset, LevelSet):
        raise ValueError(f"levelset: {type(levelset).__name__}; allowed: an rve.levelset.LevelSet")
    if order not in (1, 3):
        raise ValueError(f"order: {order!r}; allowed: 1 (linear) or 3 (cubic spline)")
    if isinstance(band_cells, bool) or not isinstance(band_cells, numbers.Real) or \
            not band_cells >= 0:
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
    idx = np.stack([m.ravel() for m in np.meshgrid(
        *[np.arange(n, dtype=np.float64) for n in phi.shape], indexing="ij")], 1) + shift
    d, near = cKDTree(verts).query(idx)
    sel = np.nonzero(d <= band_cells)[0]
    if sel.size and iterations:
        out = np.empty(sel.size)
        closest(coeffs, cubic, np.ascontiguousarray(idx[sel]),
                np.ascontiguousarray(verts[near[sel]]), np.ascontiguousarray(d[sel]),
                iterations, out)
        d[sel] = out
    d = d.reshape(phi.shape) * levelset.spacing
    out = np.where(phi < 0.0, -d, d)
    return LevelSet(out.astype(dt), levelset.origin, levelset.spacing)


# --------------------------------------------------------------------------------------------
# analytic shapes
# --------------------------------------------------------------------------------------------


def disc(radius, spacing=None, cells_across=40, margin=3, *, dtype=np.float64):
    """Disc of ``radius`` centred at 0: exact signed distance ``|x| - radius``."""
    r = _positive("radius", radius)
    origin, shape, g = _grid([-r, -r], [r, r], spacing, cells_across, margin)
    x = _grid_coords(origin, shape, g)
    return _finish((np.sqrt(np.einsum("ij,ij->i", x, x)) - r).reshape(shape), origin, g, dtype)


def sphere(radius, spacing=None, cells_across=40, margin=3, *, dtype=np.float64):
    """Sphere of ``radius`` centred at 0: exact signed distance ``|x| - radius``."""
    r = _positive("radius", radius)
    origin, shape, g = _grid([-r] * 3, [r] * 3, spacing, cells_across, margin)
    x = _grid_coords(origin, shape, g)
    return _finish((np.sqrt(np.einsum("ij,ij->i", x, x)) - r).reshape(shape), origin, g, dtype)


def _implicit(gauge, half, spacing, cells_across, margin, dtype, reinit):
    """Sample s * (gauge(x) - 1) (s: smallest semi-axis) on a grid and re-initialize it."""
    half = np.asarray(half, dtype=np.float64)
    origin, shape, g = _grid(-half, half, spacing, cells_across, margin)
    x = _grid_coords(origin, shape, g)
    phi0 = (half.min() * (gauge(x) - 1.0)).reshape(shape)
    kw = dict(reinit or {})
    kw.setdefault("dtype", dtype)
    return reinitialize(LevelSet(phi0, origin, g), **kw)


def ellipse(a, b, spacing=None, cells_across=40, margin=3, *, dtype=np.float64, reinit=None):
    """Ellipse (x/a)^2 + (y/b)^2 <= 1, semi-axes a along x and b along y, centred at 0.

    The implicit function min(a, b) * (sqrt((x/a)^2 + (y/b)^2) - 1) is made a signed distance
    by :func:`reinitialize` (``reinit``: dict of its keyword arguments). ``cells_across`` counts
    cells across the LONG axis (2 max(a, b)); the default 40 gives area and inertia of a 2:1 or
    3:1 ellipse within 0.01 % (templates, :mod:`rve.template`) and phi within 1e-4 cells of
    the exact ellipse distance.
    """
    a = _positive("a", a)
    b = _positive("b", b)

    def gauge(x):
        return np.sqrt((x[:, 0] / a) ** 2 + (x[:, 1] / b) ** 2)

    return _implicit(gauge, [a, b], spacing, cells_across, margin, dtype, reinit)


def ellipsoid(a, b, c, spacing=None, cells_across=40, margin=3, *, dtype=np.float64,
              reinit=None):
    """Ellipsoid with semi-axes a, b, c along x, y, z, centred at 0 (re-initialized, see
    :func:`ellipse`); ``cells_across`` counts cells across the LONG axis: 40 gives volume and
    inertia of 2:1.5:1 and 3:2:1 ellipsoids within 0.01 % (:mod:`rve.template`)."""
    a = _positive("a", a)
    b = _positive("b", b)
    c = _positive("c", c)

    def gauge(x):
        return np.sqrt((x[:, 0] / a) ** 2 + (x[:, 1] / b) ** 2 + (x[:, 2] / c) ** 2)

    return _implicit(gauge, [a, b, c], spacing, cells_across, margin, dtype, reinit)


def superellipse(a, b, n, spacing=None, cells_across=40, margin=3, *, dtype=np.float64,
                 reinit=None):
    """Superellipse |x/a|^n + |y/b|^n <= 1 (n = 2: ellipse; n -> inf: rectangle), n >= 1.

    Implicit gauge (|x/a|^n + |y/b|^n)^(1/n), re-initialized; corners sharper than about two
    cells are rounded at the cell scale.
    """
    a = _positive("a", a)
    b = _positive("b", b)
    n = _positive("n", n)
    if n < 1.0:
        raise ValueError(f"n: {n!r}; allowed: a finite number >= 1 (convex superellipse)")

    def gauge(x):
        return (np.abs(x[:, 0] / a) ** n + np.abs(x[:, 1] / b) ** n) ** (1.0 / n)

    return _implicit(gauge, [a, b], spacing, cells_across, margin, dtype, reinit)


def superquadric(a, b, c, e1, e2, spacing=None, cells_across=40, margin=3, *,
                 dtype=np.float64, reinit=None):
    """Superquadric (Barr): (|x/a|^(2/e2) + |y/b|^(2/e2))^(e2/e1) + |z/c|^(2/e1) <= 1.

    e1 (north-south) and e2 (east-west) shape exponents in (0, 2]: 1 gives the ellipsoid,
    -> 0 a box, 2 an octahedron-like solid. Implicit gauge F^(e1/2), re-initialized.
    """
    a = _positive("a", a)
    b = _positive("b", b)
    c = _positive("c", c)
    e1 = _positive("e1", e1)
    e2 = _positive("e2", e2)
    for name, e in (("e1", e1), ("e2", e2)):
        if e > 2.0:
            raise ValueError(f"{name}: {e!r}; allowed: 0 < {name} <= 2 (convex superquadric)")

    def gauge(x):
        xy = np.abs(x[:, 0] / a) ** (2.0 / e2) + np.abs(x[:, 1] / b) ** (2.0 / e2)
        f = xy ** (e2 / e1) + np.abs(x[:, 2] / c) ** (2.0 / e1)
        return f ** (e1 / 2.0)

    return _implicit(gauge, [a, b, c], spacing, cells_across, margin, dtype, reinit)


def _regular_polygon(n_sides, circumradius):
    n = _int_at_least("polygon (n_sides)", n_sides, 3)
    R = _positive("polygon (circumradius)", circumradius)
    t = 2.0 * np.pi * np.arange(n) / n
    return R * np.stack([np.cos(t), np.sin(t)], axis=1)


def _segments_intersect(p1, p2, p3, p4):
    def orient(a, b, c):
        return (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0])

    d1 = orient(p3, p4, p1)
    d2 = orient(p3, p4, p2)
    d3 = orient(p1, p2, p3)
    d4 = orient(p1, p2, p4)
    return (d1 * d2 < 0.0) and (d3 * d4 < 0.0)


def rounded_polygon(polygon, corner_radius=0.0, spacing=None, cells_across=40, margin=3, *,
                    dtype=np.float64):
    """Polygon with rounded corners: Minkowski sum of a simple polygon and a disc.

    polygon: vertices (n >= 3, 2) in order (either orientation), or ``(n_sides, circumradius)``
    for a regular polygon with a vertex on +x. The vertices are the centres of the corner arcs,
    so the shape extends ``corner_radius`` beyond the polygon. phi = (exact signed distance to
    the polygon) - corner_radius: exact for convex polygons, and outside any polygon; inside a
    non-convex polygon it is exact except where the offset fills notches narrower than
    2 corner_radius. corner_radius = 0 keeps sharp corners.
    """
    if isinstance(polygon, (tuple, list)) and len(polygon) == 2 and all(
        isinstance(v, numbers.Real) for v in polygon
    ):
        verts = _regular_polygon(polygon[0], polygon[1])
    else:
        verts = np.asarray(polygon, dtype=np.float64)
        if verts.ndim != 2 or verts.shape[1] != 2 or verts.shape[0] < 3:
            raise ValueError(
                f"polygon: array of shape {verts.shape}; allowed: vertices (n >= 3, 2) "
                "or (n_sides, circumradius)"
            )
        if not np.all(np.isfinite(verts)):
            raise ValueError("polygon: vertices contain NaN or inf; allowed: finite values")
    r = _nonnegative("corner_radius", corner_radius)
    n = len(verts)
    x, y = verts[:, 0], verts[:, 1]
    area2 = float(np.dot(x, np.roll(y, -1)) - np.dot(np.roll(x, -1), y))
    span = float(np.max(verts.max(0) - verts.min(0)))
    if abs(area2) <= 1e-12 * span * span:
        raise ValueError("polygon: vertices enclose zero area; allowed: a simple polygon")
    for i in range(n):
        for j in range(i + 2, n):
            if i == 0 and j == n - 1:
                continue
            if _segments_intersect(verts[i], verts[(i + 1) % n], verts[j], verts[(j + 1) % n]):
                raise ValueError(
                    f"polygon: edges {i} and {j} cross; allowed: a simple (non-self-intersecting) "
                    "polygon"
                )
    origin, shape, g = _grid(verts.min(0) - r, verts.max(0) + r, spacing, cells_across, margin)
    pts = _grid_coords(origin, shape, g)
    out = np.empty(len(pts))
    _polygon_sdf(pts[:, 0].copy(), pts[:, 1].copy(), x.copy(), y.copy(), out)
    return _finish((out - r).reshape(shape), origin, g, dtype)


def rounded_polyhedron(vertices, corner_radius=0.0, spacing=None, cells_across=40, margin=3, *,
                       dtype=np.float64):
    """Convex polytope (convex hull of ``vertices``, (n >= 4, 3)) Minkowski-summed with a sphere.

    phi = (exact signed distance to the convex hull: largest face-plane value inside, distance
    to the nearest hull triangle outside) - corner_radius. Exact.
    """
    verts = np.asarray(vertices, dtype=np.float64)
    if verts.ndim != 2 or verts.shape[1] != 3 or verts.shape[0] < 4:
        raise ValueError(f"vertices: array of shape {verts.shape}; allowed: (n >= 4, 3)")
    if not np.all(np.isfinite(verts)):
        raise ValueError("vertices: contain NaN or inf; allowed: finite values")
    r = _nonnegative("corner_radius", corner_radius)
    try:
        hull = ConvexHull(verts)
    except QhullError as exc:
        raise ValueError(
            "vertices: their convex hull is degenerate (coplanar or coincident points); "
            "allowed: points spanning a 3D volume"
        ) from exc
    normals = np.ascontiguousarray(hull.equations[:, :3])
    offsets = np.ascontiguousarray(hull.equations[:, 3])
    tri = np.ascontiguousarray(verts[hull.simplices])
    hv = verts[hull.vertices]
    origin, shape, g = _grid(hv.min(0) - r, hv.max(0) + r, spacing, cells_across, margin)
    pts = _grid_coords(origin, shape, g)
    out = np.empty(len(pts))
    _convex_polytope_sdf(pts, normals, offsets, tri, out)
    return _finish((out - r).reshape(shape), origin, g, dtype)


# --------------------------------------------------------------------------------------------
# images
# --------------------------------------------------------------------------------------------


def _from_mask(mask, dim, spacing, origin, smooth, margin, dtype, compensate, what):
    m = np.asarray(mask)
    if m.ndim != dim:
        raise ValueError(f"mask: ndim={m.ndim}; allowed: {dim} ({what})")
    if m.dtype != np.bool_:
        if not np.issubdtype(m.dtype, np.number) or not np.all((m == 0) | (m == 1)):
            raise ValueError("mask: values other than 0/1; allowed: a boolean or 0/1 array")
        m = m.astype(bool)
    if not m.any():
        raise ValueError("mask: no voxel is inside; allowed: a mask with at least one True voxel")
    g = _positive("spacing", spacing)
    margin = _int_at_least("margin", margin, 1)
    smooth = _nonnegative("smooth", smooth)
    if not isinstance(compensate, (bool, np.bool_)):
        raise ValueError(f"compensate_shrinkage: {compensate!r}; allowed: True or False")
    if origin is None:
        o = np.zeros(dim)
    else:
        o = np.asarray(origin, dtype=np.float64).reshape(-1)
        if o.shape != (dim,) or not np.all(np.isfinite(o)):
            raise ValueError(f"origin: {origin!r}; allowed: {dim} finite coordinates")
    m = np.pad(m, margin, mode="constant", constant_values=False)
    d_out = ndimage.distance_transform_edt(~m)
    d_in = ndimage.distance_transform_edt(m)
    # half-voxel correction: neighbours across a face get -1/2 and +1/2, zero on the face
    phi = np.where(m, 0.5 - d_in, d_out - 0.5)
    o = o - margin * g
    if smooth == 0.0:
        return LevelSet((phi * g).astype(_check_dtype(dtype)), o, g)
    sm = ndimage.gaussian_filter(phi, smooth, mode="nearest")
    if compensate:
        # G * phi = phi + sigma^2/2 lap(phi) + O(sigma^4): undo the curvature shift
        sm = sm - 0.5 * smooth * smooth * ndimage.laplace(sm, mode="nearest")
    if not (sm.min() < 0.0):
        raise ValueError(
            f"smooth: {smooth!r} erases the body (it is thinner than the smoothing); "
            "allowed: a smaller value, or 0"
        )
    return reinitialize(LevelSet(sm * g, o, g), dtype=dtype)


def from_image(mask, spacing=1.0, origin=None, smooth=1.5, *, margin=3,
               compensate_shrinkage=True, dtype=np.float64):
    """Signed distance of a 2D binary image (True = grain); pixel [i, j] sits at
    ``origin + spacing * (i, j)`` (origin default 0).

    phi = (EDT outside - 1/2) outside, (1/2 - EDT inside) inside, times ``spacing``
    (``scipy.ndimage.distance_transform_edt``, exact Euclidean), so the zero level lies on the
    voxel faces; the mask is padded by ``margin`` empty voxels. ``smooth`` > 0: the staircase is
    smoothed by a Gaussian of that standard deviation (voxels) and re-initialized
    (:func:`reinitialize`), giving |grad phi| ~ 1; ``smooth=0`` returns the raw corrected EDT
    (| |grad phi| - 1 | up to 0.3 on slanted faces). Smoothing alone moves the surface inward
    by sigma^2 H (H: mean curvature; 2D: sigma^2 / (2 R)), which costs a grain 15 voxels across
    ~9 % of its volume at sigma = 1; ``compensate_shrinkage`` (default) subtracts
    sigma^2 / 2 times the Laplacian of the smoothed field first (second-order deconvolution),
    which leaves volumes within ~1 % of the voxel count (measured in the tests).
    """
    return _from_mask(mask, 2, spacing, origin, smooth, margin, dtype, compensate_shrinkage,
                      "a 2D image")


def from_voxels(mask, spacing=1.0, origin=None, smooth=1.5, *, margin=3,
                compensate_shrinkage=True, dtype=np.float64):
    """Signed distance of a 3D binary volume (True = grain); voxel [i, j, k] sits at
    ``origin + spacing * (i, j, k)`` (origin default 0). Same construction and knobs as
    :func:`from_image`."""
    return _from_mask(mask, 3, spacing, origin, smooth, margin, dtype, compensate_shrinkage,
                      "a 3D volume")

