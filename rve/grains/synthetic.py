"""Synthetic grains: stand-ins for real parents, and 2D shapes of prescribed sphericity and roundness.

* :func:`synthetic_parents`: **synthetic** stand-ins for real grains (angular fragments), built in
  a way that shares nothing with the cloning model of :mod:`rve.grains.cloning` (which works on radial
  fields): the convex hull of a few random points, randomly elongated and flattened, randomly
  rotated, then rounded by a Minkowski offset (``phi = d(x, hull) - r``, exact), with a
  log-normal size. They are for tests and examples; they are not real grains.
* :func:`chart_shape`: a 2D shape of prescribed sphericity and roundness (for the thesis'
  sphericity-roundness chart, Fig. 3.6): a stretched regular polygon rounded by a Minkowski
  offset. For a convex core with inscribed radius r_i0 and circumscribed radius r_c0 rounded by
  r_c, ``r_in = r_i0 + r_c``, ``r_cir = r_c0 + r_c`` and every corner has radius r_c, so
  ``R = r_c / (r_i0 + r_c)`` and ``S = (r_i0 + r_c) / (r_c0 + r_c)``: the core needs sphericity
  ``s0 = S (1 - R) / (1 - S R)``, found by stretching.
"""

from __future__ import annotations

import numpy as np
from scipy import optimize
from scipy.spatial import ConvexHull
from scipy.spatial.transform import Rotation

from ..geometry.convex import convex_levelset
from ..geometry.levelset import LevelSet
from .enclosing_ball import min_enclosing_ball

__all__ = ["chart_shape", "synthetic_parents"]


def _core_polygon(n_sides: int, stretch: float) -> np.ndarray:
    t = 2 * np.pi * np.arange(n_sides) / n_sides
    return np.column_stack([stretch * np.cos(t), np.sin(t)])


def _polygon_inscribed(v: np.ndarray) -> float:
    eq = ConvexHull(v).equations  # n.x + d <= 0 inside, |n| = 1
    # max t s.t. n.x + d + t <= 0
    res = optimize.linprog(
        c=[0.0, 0.0, -1.0],
        A_ub=np.column_stack([eq[:, :2], np.ones(len(eq))]),
        b_ub=-eq[:, 2],
        bounds=[(None, None), (None, None), (0, None)],
        method="highs",
    )
    return float(res.x[2])


def _core_sphericity(n_sides: int, stretch: float) -> float:
    v = _core_polygon(n_sides, stretch)
    return _polygon_inscribed(v) / min_enclosing_ball(v)[1]


def chart_shape(
    sphericity: float,
    roundness: float,
    *,
    size: float = 1.0,
    n_sides: int = 6,
    cells_across: int = 48,
    min_corner_cells: float = 4.0,
    spacing: float | None = None,
    margin: int = 3,
) -> LevelSet:
    """A 2D grain with sphericity S (Eq. 3.1) and roundness R (Cho et al.) as prescribed.

    A regular ``n_sides``-gon (more sides are used if it is not round enough for the target)
    stretched along x until its sphericity is ``s0 = S (1 - R) / (1 - S R)``, rounded by the
    Minkowski offset that makes every corner radius ``R r_in``; R = 1 gives a stadium (a segment
    rounded), S = R = 1 a disc. ``size`` is the circumscribed diameter. The grid spacing is
    ``size / cells_across`` or finer so that the corner radius spans ``min_corner_cells`` cells
    (``spacing`` overrides both). Exact signed distance.
    """
    s, r = float(sphericity), float(roundness)
    if not (0.0 < s <= 1.0):
        raise ValueError(f"sphericity: {sphericity!r}; allowed: 0 < S <= 1")
    if not (0.0 < r <= 1.0):
        raise ValueError(f"roundness: {roundness!r}; allowed: 0 < R <= 1")
    if not (np.isfinite(size) and size > 0):
        raise ValueError(f"size: {size!r}; allowed: a finite value > 0")
    if int(n_sides) != n_sides or n_sides < 3:
        raise ValueError(f"n_sides: {n_sides!r}; allowed: an integer >= 3")
    if int(cells_across) != cells_across or cells_across < 8:
        raise ValueError(f"cells_across: {cells_across!r}; allowed: an integer >= 8")
    if r == 1.0 and s < 1.0:
        # stadium: segment of half-length l rounded by rc: S = rc / (l + rc)
        rc = 1.0
        half = rc * (1.0 / s - 1.0)
        core = np.array([[-half, -1e-9], [half, -1e-9], [half, 1e-9], [-half, 1e-9]])
        r_cir = half + rc
    elif r == 1.0:
        core = np.array([[-1e-9, -1e-9], [1e-9, -1e-9], [1e-9, 1e-9], [-1e-9, 1e-9]])
        rc, r_cir = 1.0, 1.0
    else:
        s0 = s * (1.0 - r) / (1.0 - s * r)
        n = int(n_sides)
        while np.cos(np.pi / n) < s0 * (1 + 1e-6):
            n += 1
            if n > 2000:
                raise ValueError(f"sphericity: {sphericity!r} with roundness {roundness!r} is out of reach")
        lo, hi = 1.0, 2.0
        while _core_sphericity(n, hi) > s0:
            hi *= 2.0
        stretch = (
            1.0
            if abs(_core_sphericity(n, 1.0) - s0) < 1e-12
            else optimize.brentq(lambda lam: _core_sphericity(n, lam) - s0, lo, hi, xtol=1e-12)
        )
        core = _core_polygon(n, stretch)
        ri0 = _polygon_inscribed(core)
        rc = r * ri0 / (1.0 - r)
        r_cir = min_enclosing_ball(core)[1] + rc
    scale = 0.5 * float(size) / r_cir
    core = core * scale
    rc *= scale
    g = float(size) / cells_across
    if r < 1.0:
        g = min(g, rc / float(min_corner_cells))
    if spacing is not None:
        g = float(spacing)
    return convex_levelset(core, rc, spacing=g, margin=margin)


# ----------------------------------------------------------------------------------------------
# synthetic parents (angular fragments)
# ----------------------------------------------------------------------------------------------


def _rng(seed):
    return seed if isinstance(seed, np.random.Generator) else np.random.default_rng(seed)


def synthetic_parents(
    n: int,
    *,
    dim: int = 2,
    seed=0,
    size: float = 1.0,
    size_cv: float = 0.2,
    n_points: tuple[int, int] = (6, 14),
    elongation: tuple[float, float] = (0.45, 1.0),
    flatness: tuple[float, float] = (0.5, 1.0),
    rounding: tuple[float, float] = (0.1, 0.6),
    cells_across: int = 24,
    margin: int = 3,
    return_info: bool = False,
):
    """``n`` SYNTHETIC angular grains (not real ones), seeded and deterministic.

    Each grain: the convex hull of k ~ U{n_points} random points in the unit ball, the axes scaled
    by (1, e, e f) with e ~ U(elongation) and (3D) f ~ U(flatness), a uniformly random rotation,
    then a Minkowski offset by ``rho * (half the smallest extent of the core)`` with
    rho ~ U(rounding), and scaled so that its largest extent is D ~ lognormal with mean ``size``
    and coefficient of variation ``size_cv``. Grid spacing: the smallest extent / ``cells_across``.
    Returned in world coordinates with the hull centre near the origin.
    ``return_info=True`` also returns, per grain, a dict with the core hull ``vertices`` and the
    ``rounding`` radius: every corner (vertex and, in 3D, edge) of the grain has that radius, so
    its Cho roundness is ``rounding / r_in`` where all corners are sharp enough to count.
    """
    if int(n) != n or n < 1:
        raise ValueError(f"n: {n!r}; allowed: an integer >= 1")
    if dim not in (2, 3):
        raise ValueError(f"dim: {dim!r}; allowed: 2 or 3")
    if not (np.isfinite(size) and size > 0):
        raise ValueError(f"size: {size!r}; allowed: a finite value > 0")
    if not (np.isfinite(size_cv) and size_cv >= 0):
        raise ValueError(f"size_cv: {size_cv!r}; allowed: a finite value >= 0")
    for name, rng_ in (("elongation", elongation), ("flatness", flatness), ("rounding", rounding)):
        lo, hi = rng_
        if not (0 < lo <= hi <= (1.0 if name != "rounding" else 5.0)):
            raise ValueError(f"{name}: {rng_!r}; allowed: (lo, hi) with 0 < lo <= hi <= 1")
    k0, k1 = n_points
    if not (dim + 1 <= k0 <= k1):
        raise ValueError(f"n_points: {n_points!r}; allowed: (lo, hi) with {dim + 1} <= lo <= hi")
    if int(cells_across) != cells_across or cells_across < 6:
        raise ValueError(f"cells_across: {cells_across!r}; allowed: an integer >= 6")
    rng = _rng(seed)
    info = []
    sig = np.sqrt(np.log1p(size_cv**2))
    mu = np.log(size) - 0.5 * sig**2
    out = []
    while len(out) < n:
        k = int(rng.integers(k0, k1 + 1))
        x = rng.normal(size=(k, dim))
        x *= (rng.random(k) ** (1.0 / dim) / np.linalg.norm(x, axis=1))[:, None]
        e = rng.uniform(*elongation)
        scale = np.array([1.0, e] if dim == 2 else [1.0, e, e * rng.uniform(*flatness)])
        x = x * scale
        if dim == 2:
            t = rng.uniform(0, 2 * np.pi)
            rot = np.array([[np.cos(t), -np.sin(t)], [np.sin(t), np.cos(t)]])
        else:
            rot = Rotation.random(random_state=rng).as_matrix()
        x = x @ rot.T
        try:
            hull = ConvexHull(x)
        except Exception:
            continue
        hv = x[hull.vertices]
        hv = hv - hv.mean(axis=0)
        w, vec = np.linalg.eigh(np.cov(hv.T))
        proj = hv @ vec
        ext = proj.max(axis=0) - proj.min(axis=0)
        if ext.min() < 1e-3:
            continue
        rc = rng.uniform(*rounding) * 0.5 * ext.min()
        d = np.exp(mu + sig * rng.normal())
        s = d / (ext.max() + 2 * rc)
        g = s * (ext.min() + 2 * rc) / cells_across
        out.append(convex_levelset(hv * s, rc * s, spacing=g, margin=margin))
        info.append({"vertices": hv * s, "rounding": rc * s})
    return (out, info) if return_info else out
