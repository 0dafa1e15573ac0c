"""Inscribed and circumscribed radii, sphericity (Eq. 3.1) and the radius field (Sec. 4.2).

* **Sphericity** (Eq. 3.1): ``S = r_in,max / r_cir,min``. The largest inscribed radius is the
  maximum of -phi, located on the grid and then refined off the grid by maximising the distance
  to the extracted surface (Nelder-Mead); the smallest circumscribed radius is the minimal
  enclosing circle/sphere of the surface vertices (Welzl's randomised incremental algorithm on
  the convex-hull vertices, exact up to round-off).
* **Radius field** (thesis Sec. 4.2): the distance from the centroid to the surface along the
  directions of a :class:`RadialMesh` given in the principal frame (outermost crossing along
  each ray). 3D: ``16 x (8 + poles)`` by default, the longest axis at (Phi=0, Theta=pi/2) and the
  shortest at the poles; 2D: a polar field R(theta) on N equally spaced angles.
"""

from __future__ import annotations

import numpy as np
from scipy import optimize
from scipy.spatial import cKDTree

from ..geometry.levelset import LevelSet
from .enclosing_ball import min_enclosing_ball
from .radial_mesh import RadialMesh
from .surface import Surface, _check_levelset, _frame, surface

__all__ = ["inscribed_radius", "circumscribed_radius", "sphericity", "radius_field"]


def _inscribed(ls: LevelSet, surf: Surface):
    g = ls.spacing
    tree = cKDTree(surf.vertices)
    phi = np.asarray(ls.phi)
    k = int(np.argmin(phi))
    x0 = ls.origin + g * np.array(np.unravel_index(k, phi.shape), dtype=np.float64)

    def f(x):
        v, _ = ls.evaluate(x)
        d = tree.query(x)[0]
        return -d if v[0] < 0 else d

    simplex = np.vstack([x0, x0 + 0.5 * g * np.eye(ls.dim)])
    res = optimize.minimize(
        f,
        x0,
        method="Nelder-Mead",
        options=dict(initial_simplex=simplex, xatol=1e-4 * g, fatol=1e-6 * g, maxiter=400),
    )
    r0 = -f(x0)
    if -res.fun >= r0:
        return np.asarray(res.x), float(-res.fun)
    return x0, float(r0)


def inscribed_radius(levelset: LevelSet) -> float:
    """Largest inscribed radius r_in,max: the maximum of -phi, refined off the grid."""
    ls = _check_levelset(levelset)
    return _inscribed(ls, surface(ls))[1]


def circumscribed_radius(levelset: LevelSet) -> float:
    """Smallest circumscribed radius r_cir,min: minimal enclosing ball of the surface."""
    return min_enclosing_ball(surface(levelset).vertices)[1]


def sphericity(levelset: LevelSet) -> float:
    """Eq. 3.1: S = r_in,max / r_cir,min."""
    return inscribed_radius(levelset) / circumscribed_radius(levelset)


def _radii_along(ls: LevelSet, center, dirs_world, rmax, n_bisect=30):
    g = ls.spacing
    k = int(np.ceil(rmax / (0.5 * g))) + 2
    r = np.linspace(0.0, rmax, k)
    pts = center[None, None, :] + r[None, :, None] * dirs_world[:, None, :]
    phi, _ = ls.evaluate(pts.reshape(-1, ls.dim))
    phi = phi.reshape(len(dirs_world), k)
    inside = phi < 0
    has = inside.any(axis=1)
    last = k - 1 - np.argmax(inside[:, ::-1], axis=1)
    last = np.minimum(last, k - 2)
    lo = r[last].copy()
    hi = r[last + 1].copy()
    for _ in range(n_bisect):
        mid = 0.5 * (lo + hi)
        v, _ = ls.evaluate(center[None, :] + mid[:, None] * dirs_world)
        ins = v < 0
        lo = np.where(ins, mid, lo)
        hi = np.where(ins, hi, mid)
    out = 0.5 * (lo + hi)
    return np.where(has, out, 0.0)


def radius_field(levelset: LevelSet, mesh: RadialMesh | None = None, *, center=None, axes=None) -> np.ndarray:
    """R on the mesh directions (given in the principal frame), from the centroid: (mesh.size,).

    center, axes: override the centroid and principal axes (columns) if given.
    Along each ray the outermost surface crossing is taken (bisection on the interpolant).
    """
    ls = _check_levelset(levelset)
    mesh = RadialMesh.default(ls.dim) if mesh is None else mesh
    if not isinstance(mesh, RadialMesh) or mesh.dim != ls.dim:
        raise ValueError(f"mesh: {mesh!r}; allowed: a RadialMesh with dim={ls.dim}")
    surf = surface(ls)
    if center is None or axes is None:
        _, c0, a0, _ = _frame(ls, surf)
        center = c0 if center is None else np.asarray(center, dtype=np.float64)
        axes = a0 if axes is None else np.asarray(axes, dtype=np.float64)
    dirs = mesh.directions() @ np.asarray(axes).T
    rmax = float(np.max(np.linalg.norm(surf.vertices - center, axis=1))) * 1.05 + 2 * ls.spacing
    return _radii_along(ls, np.asarray(center, dtype=np.float64), dirs, rmax)
