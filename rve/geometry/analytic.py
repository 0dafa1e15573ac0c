"""Level sets of analytic shapes (thesis App. B.1): the exact or re-initialized signed distance.

Every function returns a :class:`rve.geometry.LevelSet` (phi < 0 inside, float64 unless
``dtype=np.float32`` is asked for) on a grid centred on the shape (:mod:`rve.geometry.grid`).

* ``disc``, ``sphere``: exact signed distance ``|x| - r``.
* ``rounded_polygon``, ``rounded_polyhedron``: exact signed distance to the polygon / convex
  polytope (distance to edges / triangles, plane distance inside a convex polytope), minus the
  corner radius (Minkowski sum with a disc / sphere: the given vertices are the centres of the
  corner arcs). Exact for convex polygons and polytopes.
* ``ellipse``, ``ellipsoid``, ``superellipse``, ``superquadric``: no closed-form distance; an
  implicit function (``s * (gauge(x) - 1)``, the gauge being homogeneous of degree 1) is sampled
  and turned into a signed distance by :func:`rve.geometry.reinitialize`.

Their accuracy against the exact distance is measured in ``tests/rve/geometry/`` and listed in
docs/theory.md ("Level sets"). Kernels first (numba, arrays and scalars only), the validated
public functions after them.
"""

from __future__ import annotations

import math
import numbers

import numba as nb
import numpy as np
from scipy.spatial import ConvexHull, QhullError

from .grid import _finish, _grid, _grid_coords, _int_at_least, _nonnegative, _positive
from .levelset import LevelSet
from .reinit import reinitialize

__all__ = [
    "disc",
    "sphere",
    "ellipse",
    "ellipsoid",
    "rounded_polygon",
    "rounded_polyhedron",
    "superellipse",
    "superquadric",
]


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
                    x,
                    y,
                    z,
                    tri[t, 0, 0],
                    tri[t, 0, 1],
                    tri[t, 0, 2],
                    tri[t, 1, 0],
                    tri[t, 1, 1],
                    tri[t, 1, 2],
                    tri[t, 2, 0],
                    tri[t, 2, 1],
                    tri[t, 2, 2],
                )
                if d2 < d2min:
                    d2min = d2
            out[p] = math.sqrt(d2min)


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
    cells across the LONG axis (2 max(a, b)); its accuracy at the default 40 is listed in
    docs/theory.md ("Level sets").
    """
    a = _positive("a", a)
    b = _positive("b", b)

    def gauge(x):
        return np.sqrt((x[:, 0] / a) ** 2 + (x[:, 1] / b) ** 2)

    return _implicit(gauge, [a, b], spacing, cells_across, margin, dtype, reinit)


def ellipsoid(a, b, c, spacing=None, cells_across=40, margin=3, *, dtype=np.float64, reinit=None):
    """Ellipsoid with semi-axes a, b, c along x, y, z, centred at 0 (re-initialized, see
    :func:`ellipse`); ``cells_across`` counts cells across the LONG axis."""
    a = _positive("a", a)
    b = _positive("b", b)
    c = _positive("c", c)

    def gauge(x):
        return np.sqrt((x[:, 0] / a) ** 2 + (x[:, 1] / b) ** 2 + (x[:, 2] / c) ** 2)

    return _implicit(gauge, [a, b, c], spacing, cells_across, margin, dtype, reinit)


def superellipse(a, b, n, spacing=None, cells_across=40, margin=3, *, dtype=np.float64, reinit=None):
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


def superquadric(a, b, c, e1, e2, spacing=None, cells_across=40, margin=3, *, dtype=np.float64, reinit=None):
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


def rounded_polygon(polygon, corner_radius=0.0, spacing=None, cells_across=40, margin=3, *, dtype=np.float64):
    """Polygon with rounded corners: Minkowski sum of a simple polygon and a disc.

    polygon: vertices (n >= 3, 2) in order (either orientation), or ``(n_sides, circumradius)``
    for a regular polygon with a vertex on +x. The vertices are the centres of the corner arcs,
    so the shape extends ``corner_radius`` beyond the polygon. phi = (exact signed distance to
    the polygon) - corner_radius: exact for convex polygons, and outside any polygon; inside a
    non-convex polygon it is exact except where the offset fills notches narrower than
    2 corner_radius. corner_radius = 0 keeps sharp corners.
    """
    if (
        isinstance(polygon, (tuple, list))
        and len(polygon) == 2
        and all(isinstance(v, numbers.Real) for v in polygon)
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
                    f"polygon: edges {i} and {j} cross; allowed: a simple (non-self-intersecting) polygon"
                )
    origin, shape, g = _grid(verts.min(0) - r, verts.max(0) + r, spacing, cells_across, margin)
    pts = _grid_coords(origin, shape, g)
    out = np.empty(len(pts))
    _polygon_sdf(pts[:, 0].copy(), pts[:, 1].copy(), x.copy(), y.copy(), out)
    return _finish((out - r).reshape(shape), origin, g, dtype)


def rounded_polyhedron(
    vertices, corner_radius=0.0, spacing=None, cells_across=40, margin=3, *, dtype=np.float64
):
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
