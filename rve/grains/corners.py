"""Corners, roundness (after Cho, Dodds & Santamarina 2006) and regularity of a grain.

* **Roundness** following Cho, Dodds & Santamarina (2006):
  ``R = mean_i(r_i) / r_in,max``, the mean radius of curvature of the corners over the largest
  inscribed radius. The thesis prints Eq. 3.2 with ``r_cir,min`` in the denominator; we follow
  Cho et al. (the definition the thesis says it uses, and the one whose disc value is 1 and whose
  values match the Krumbein chart).
  Corner detection works at a scale tied to the grain size, so that pixelation and
  segmentation noise (a rasterized disc's staircase has flats about sqrt(8 r g) long, whose
  curvature grows with the resolution) are not read as corners: the surface is smoothed by a
  Gaussian of width ``sigma = smoothing * r_in`` (knob ``smoothing``, default 0.15; in 2D never
  below one grid spacing g). Corners sharper than about sigma are not resolved: on exact 2D level
  sets a corner of radius r reads about sqrt(r^2 + sigma^2), in 3D more (docs/morphology.md,
  ``benchmarks/bench_morphology_noise.py``); ``smoothing=0`` (2D: sigma = g; 3D: none) suits
  exact, noise-free level sets.
  2D: the zero contour is resampled at uniform arc length (``n_points`` points, default spacing
  g/2), smoothed along its length by a periodic Gaussian of width sigma, and its curvature kappa
  taken by central differences (times exp(-sigma^2 kappa^2 / 2), which undoes the shrinkage of a
  circle by the Gaussian). Candidate corners are the maximal stretches with
  ``kappa r_in > 1 + tolerance`` (default 0); one is kept if it turns the boundary by more than
  the inscribed circle would over the same arc by at least ``min_excess`` (default 0.05 rad:
  ``int (kappa - 1/r_in) ds``; a rounded corner of radius r turning by theta gives
  theta (1 - r/r_in), a noise bump on a round grain far less). A circle is fitted (algebraic Kasa
  fit refined by geometric Gauss-Newton) to the *unsmoothed* points of each kept stretch, and the
  stretch is a corner when its fitted radius ``r_i < r_in``.
  3D analogue (the thesis' "Laplacian" curvature of Sec. 4.2/4.4, made principal): at every
  surface vertex the largest principal curvature kappa_max is the largest eigenvalue of the
  tangentially projected Hessian of phi divided by |grad phi| (central differences on the grid
  after a Gaussian of width sigma, the grid extended by odd reflection; trilinear interpolation
  to the vertex). Corner points are vertices with ``kappa_max r_in > 1 + tolerance`` (default
  0.1: on a voxelized sphere kappa_max, the larger of two noisy curvatures, sits above 1/r_in),
  grouped into corner patches by mesh connectivity; a patch is kept if
  ``int (kappa_max - 1/r_in) dA / r_in >= min_excess`` (default 0.5). The corners' radius is the
  area-weighted *median* of ``1/kappa_max`` over the kept corner surface (one global statistic:
  per-patch averages proved fragile, as patches merge and split with the grid, while the median
  over the corner surface tracks the true radius of rounded polytopes; the thesis averaged over
  corner points, Sec. 4.4). A rounded edge (cylinder of radius r) and a rounded vertex (sphere of
  radius r) both give r.
  A grain without corners (disc, sphere) has roundness 1; roundness is capped at 1.
  Resolution: see docs/morphology.md, "Morphology on images", for the accuracy on rasterized
  and noisy grains at several resolutions.
* **Regularity** (Cho et al.; thesis Sec. 3.4): ``rho = (S + R) / 2``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import ndimage

from ..geometry.levelset import LevelSet
from .radii import _inscribed, sphericity
from .surface import Surface, _check_levelset, _extract_3d, surface

__all__ = [
    "Corners",
    "CornerSettings",
    "SMOOTHING_DEFAULT",
    "TOLERANCE_DEFAULT",
    "MIN_EXCESS_DEFAULT",
    "corners",
    "roundness",
    "regularity",
]


@dataclass(frozen=True, eq=False)
class Corners:
    """Detected corners.

    2D: one entry per corner: radii (k,) fitted radius, weights (k,) ones, points (k, 2) the
    point of largest curvature of each.
    3D: one entry per corner *vertex*: radii (k,) 1/kappa_max, weights (k,) vertex areas,
    points (k, 3); ``n_patches`` connected corner patches (of >= 3 vertices) hold them.
    r_in: the largest inscribed radius used as the threshold.
    min_radius: the smallest local radius of curvature measured on the (smoothed) surface,
    1 / max kappa (3D: 1 / max kappa_max), inf where no point is convex; a grain without corners
    has min_radius >= r_in (up to ``tolerance``), the disc and the sphere exactly r_in.
    """

    radii: np.ndarray
    weights: np.ndarray
    points: np.ndarray
    r_in: float
    n_patches: int
    min_radius: float = float("inf")

    @property
    def count(self) -> int:
        """Number of corners (2D) / corner patches (3D)."""
        return int(self.n_patches)

    def radius(self) -> float:
        """The corners' representative radius: mean (2D, Cho et al.) / area-weighted median over
        the corner surface (3D); nan without corners."""
        if len(self.radii) == 0:
            return float("nan")
        if self.points.shape[1] == 2:
            return float(np.mean(self.radii))
        o = np.argsort(self.radii)
        cw = np.cumsum(self.weights[o])
        return float(self.radii[o][int(np.searchsorted(cw, 0.5 * cw[-1]))])


SMOOTHING_DEFAULT = 0.15
"""Default ``smoothing``: the Gaussian width of the corner detection, as a fraction of r_in."""
TOLERANCE_DEFAULT = {2: 0.0, 3: 0.1}
"""Default ``tolerance`` by dimension: corner points need ``kappa r_in > 1 + tolerance``."""
MIN_EXCESS_DEFAULT = {2: 0.05, 3: 0.5}
"""Default ``min_excess`` by dimension: the least excess curvature of a kept corner (see
:func:`corners`)."""


@dataclass(frozen=True)
class CornerSettings:
    """The numerical settings of the corner detection (see :func:`corners`), validated.

    smoothing:  Gaussian width as a fraction of the grain's r_in (2D: never below one grid spacing).
    tolerance:  corner points need ``kappa r_in > 1 + tolerance``.
    min_excess: the least excess curvature of a kept corner (2D: radians; 3D: area integral
                over r_in, see :func:`corners`).
    n_points:   surface points used (None: contour spacing g/2 in 2D, all vertices in 3D).
    """

    dim: int
    smoothing: float = SMOOTHING_DEFAULT
    tolerance: float | None = None
    min_excess: float | None = None
    n_points: int | None = None

    def __post_init__(self):
        for name in ("smoothing", "tolerance", "min_excess"):
            v = getattr(self, name)
            if v is None and name != "smoothing":
                v = (TOLERANCE_DEFAULT if name == "tolerance" else MIN_EXCESS_DEFAULT)[self.dim]
            if (
                isinstance(v, bool)
                or not isinstance(v, (int, float, np.floating, np.integer))
                or not (np.isfinite(v) and v >= 0)
            ):
                raise ValueError(f"{name}: {v!r}; allowed: a finite value >= 0")
            object.__setattr__(self, name, float(v))
        n = self.n_points
        if n is not None and (isinstance(n, bool) or int(n) != n or n < 16):
            raise ValueError(f"n_points: {n!r}; allowed: None or an integer >= 16")
        object.__setattr__(self, "n_points", None if n is None else int(n))

    def sigma(self, r_in: float, spacing: float) -> float:
        """The Gaussian width in length units: ``smoothing * r_in``; in 2D at least one grid
        spacing (the contour's curvature is taken by differences at g/2, which the marching-squares
        kinks would otherwise dominate)."""
        return max(self.smoothing * r_in, spacing) if self.dim == 2 else self.smoothing * r_in


def _circular_runs(mask: np.ndarray) -> list[np.ndarray]:
    n = len(mask)
    if n == 0 or not mask.any():
        return []
    if mask.all():
        return [np.arange(n)]
    start = int(np.argmin(mask))  # a False entry: runs never wrap past it
    m = np.roll(mask, -start).astype(np.int8)
    d = np.diff(np.concatenate([[0], m, [0]]))
    s = np.flatnonzero(d == 1)
    e = np.flatnonzero(d == -1)
    return [(np.arange(a, b) + start) % n for a, b in zip(s, e)]


def _fit_circle(p: np.ndarray):
    """Least-squares circle through 2D points: Kasa fit, then geometric Gauss-Newton."""
    x, y = p[:, 0], p[:, 1]
    a = np.column_stack([x, y, np.ones_like(x)])
    b = -(x * x + y * y)
    sol, *_ = np.linalg.lstsq(a, b, rcond=None)
    c = np.array([-0.5 * sol[0], -0.5 * sol[1]])
    r = np.sqrt(max(c @ c - sol[2], 0.0))
    for _ in range(20):
        d = p - c
        rho = np.linalg.norm(d, axis=1)
        rho = np.maximum(rho, 1e-300)
        res = rho - r
        j = np.column_stack([-d[:, 0] / rho, -d[:, 1] / rho, -np.ones_like(rho)])
        step, *_ = np.linalg.lstsq(j, -res, rcond=None)
        c = c + step[:2]
        r = r + step[2]
        if np.abs(step).max() < 1e-10 * (abs(r) + 1e-300):
            break
    return c, abs(r)


def _resample_loop(pts: np.ndarray, n: int) -> np.ndarray:
    closed = np.vstack([pts, pts[:1]])
    seg = np.linalg.norm(np.diff(closed, axis=0), axis=1)
    s = np.concatenate([[0.0], np.cumsum(seg)])
    t = np.linspace(0.0, s[-1], n, endpoint=False)
    return np.column_stack([np.interp(t, s, closed[:, 0]), np.interp(t, s, closed[:, 1])])


def _corners_2d(ls: LevelSet, surf: Surface, r_in: float, cs: CornerSettings) -> Corners:
    g = ls.spacing
    total = float(np.sum(surf.face_measures()))
    sigma = cs.sigma(r_in, g)
    radii, where = [], []
    kmax = 0.0
    for loop in surf.loops:
        pts = surf.vertices[loop]
        length = float(np.sum(np.linalg.norm(np.roll(pts, -1, axis=0) - pts, axis=1)))
        if cs.n_points is None:
            n = int(np.ceil(length / (0.5 * g)))
        else:
            n = int(np.ceil(cs.n_points * length / total))
        n = max(n, 16)
        q = _resample_loop(pts, n)
        ds = length / n
        sig = sigma / ds
        qs = ndimage.gaussian_filter1d(q, sig, axis=0, mode="wrap")
        d1 = (np.roll(qs, -1, axis=0) - np.roll(qs, 1, axis=0)) / (2 * ds)
        d2 = (np.roll(qs, -1, axis=0) - 2 * qs + np.roll(qs, 1, axis=0)) / ds**2
        speed = np.maximum(np.sqrt(np.sum(d1 * d1, axis=1)), 1e-300)
        kappa = (d1[:, 0] * d2[:, 1] - d1[:, 1] * d2[:, 0]) / speed**3
        # a Gaussian of width sigma shrinks a circle of radius r by exp(-sigma^2 / 2 r^2): undone
        kappa = kappa * np.exp(-0.5 * (sigma * kappa) ** 2)
        kmax = max(kmax, float(kappa.max()))
        for run in _circular_runs(kappa * r_in > 1.0 + cs.tolerance):
            if len(run) < 3:
                continue
            excess = float(np.sum((kappa[run] - 1.0 / r_in) * speed[run]) * ds)
            if excess < cs.min_excess:
                continue
            c, r = _fit_circle(q[run])
            if r < r_in:
                radii.append(r)
                where.append(q[run[np.argmax(kappa[run])]])
    radii = np.array(radii, dtype=np.float64)
    return Corners(
        radii,
        np.ones_like(radii),
        np.array(where, dtype=np.float64).reshape(-1, 2),
        r_in,
        len(radii),
        1.0 / kmax if kmax > 0 else float("inf"),
    )


def _smoothed_phi(phi: np.ndarray, sigma_cells: float) -> np.ndarray:
    """phi convolved with a Gaussian of ``sigma_cells`` cells; the grid is extended by odd
    reflection (linear extrapolation of phi, exact for a planar surface) so the grid edge, a few
    cells from the grain, does not pull the surface outward as a constant extension would."""
    if sigma_cells <= 0:
        return phi
    pad = int(np.ceil(4.0 * sigma_cells)) + 1
    ext = np.pad(phi, pad, mode="reflect", reflect_type="odd")
    return ndimage.gaussian_filter(ext, sigma_cells)[(slice(pad, -pad),) * phi.ndim]


def _hessian_curvature(ls: LevelSet, verts: np.ndarray, sigma_cells: float) -> np.ndarray:
    """Largest principal curvature at 3D points from the projected Hessian of phi smoothed by a
    Gaussian of ``sigma_cells`` cells."""
    g = ls.spacing
    phi = _smoothed_phi(np.asarray(ls.phi, dtype=np.float64), sigma_cells)
    p = np.pad(phi, 1, mode="edge")
    c = p[1:-1, 1:-1, 1:-1]
    sl = {-1: slice(0, -2), 0: slice(1, -1), 1: slice(2, None)}

    def sh(dx, dy, dz):
        return p[sl[dx], sl[dy], sl[dz]]

    grads = [(sh(1, 0, 0) - sh(-1, 0, 0)), (sh(0, 1, 0) - sh(0, -1, 0)), (sh(0, 0, 1) - sh(0, 0, -1))]
    grads = [q / (2 * g) for q in grads]
    hxx = (sh(1, 0, 0) - 2 * c + sh(-1, 0, 0)) / g**2
    hyy = (sh(0, 1, 0) - 2 * c + sh(0, -1, 0)) / g**2
    hzz = (sh(0, 0, 1) - 2 * c + sh(0, 0, -1)) / g**2
    hxy = (sh(1, 1, 0) - sh(1, -1, 0) - sh(-1, 1, 0) + sh(-1, -1, 0)) / (4 * g**2)
    hxz = (sh(1, 0, 1) - sh(1, 0, -1) - sh(-1, 0, 1) + sh(-1, 0, -1)) / (4 * g**2)
    hyz = (sh(0, 1, 1) - sh(0, 1, -1) - sh(0, -1, 1) + sh(0, -1, -1)) / (4 * g**2)
    idx = ((verts - ls.origin) / g).T
    ip = [
        ndimage.map_coordinates(a, idx, order=1, mode="nearest")
        for a in (*grads, hxx, hyy, hzz, hxy, hxz, hyz)
    ]
    gv = np.column_stack(ip[:3])
    hm = np.empty((len(verts), 3, 3))
    hm[:, 0, 0], hm[:, 1, 1], hm[:, 2, 2] = ip[3], ip[4], ip[5]
    hm[:, 0, 1] = hm[:, 1, 0] = ip[6]
    hm[:, 0, 2] = hm[:, 2, 0] = ip[7]
    hm[:, 1, 2] = hm[:, 2, 1] = ip[8]
    gn = np.maximum(np.linalg.norm(gv, axis=1), 1e-300)
    n = gv / gn[:, None]
    pm = np.eye(3)[None] - n[:, :, None] * n[:, None, :]
    a = pm @ hm @ pm / gn[:, None, None]
    return np.linalg.eigvalsh(a)[:, -1]


def _corners_3d(ls: LevelSet, surf: Surface, r_in: float, cs: CornerSettings) -> Corners:
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

    if cs.n_points is not None:
        # about n_points surface vertices, through a coarser marching-cubes step
        step = int(max(1, np.round(np.sqrt(len(surf.vertices) / max(cs.n_points, 1)))))
        if step > 1:
            surf = _extract_3d(ls, step_size=step)
    verts, faces = surf.vertices, surf.faces
    kmax = _hessian_curvature(ls, verts, cs.sigma(r_in, ls.spacing) / ls.spacing)
    corner = kmax * r_in > 1.0 + cs.tolerance
    area = np.zeros(len(verts))
    np.add.at(area, faces.ravel(), np.repeat(surf.face_measures() / 3.0, 3))
    e = np.concatenate([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]])
    e = e[corner[e[:, 0]] & corner[e[:, 1]]]
    nv = len(verts)
    adj = coo_matrix((np.ones(len(e)), (e[:, 0], e[:, 1])), shape=(nv, nv))
    _, lab = connected_components(adj, directed=False)
    lab = np.where(corner, lab, -1)
    excess = np.zeros(nv)
    np.add.at(excess, lab[corner], (kmax[corner] - 1.0 / r_in) * area[corner] / r_in)
    good = np.flatnonzero(excess >= cs.min_excess)
    keep = corner & np.isin(lab, good)
    top = float(kmax.max())
    return Corners(
        1.0 / kmax[keep],
        area[keep],
        verts[keep],
        r_in,
        int(len(good)),
        1.0 / top if top > 0 else float("inf"),
    )


def _settings(dim: int, n_points, smoothing, tolerance, min_excess) -> CornerSettings:
    return CornerSettings(
        dim, SMOOTHING_DEFAULT if smoothing is None else smoothing, tolerance, min_excess, n_points
    )


def corners(
    levelset: LevelSet,
    *,
    n_points: int | None = None,
    smoothing: float | None = None,
    tolerance: float | None = None,
    min_excess: float | None = None,
) -> Corners:
    """Detected corners and their radii of curvature (see the module docstring).

    smoothing:  width of the Gaussian that removes pixel and segmentation noise before the
                curvature is taken, as a fraction of the grain's largest inscribed radius r_in
                (default :data:`SMOOTHING_DEFAULT` = 0.15; in 2D never below one grid spacing). 2D: along
                the contour; 3D: on phi. Corners sharper than about this width are not resolved.
    tolerance:  corner points need ``kappa r_in > 1 + tolerance`` (default 0 in 2D, 0.1 in 3D,
                where the largest principal curvature of a noisy sphere sits above 1 / r_in).
    min_excess: a candidate corner is kept if its excess curvature over the inscribed circle
                reaches this (default 0.05 in 2D, 0.5 in 3D): 2D, the turning angle in excess of
                the inscribed circle's over the same arc, ``int (kappa - 1/r_in) ds`` [rad]; 3D,
                ``int (kappa_max - 1/r_in) dA / r_in`` over the patch. Noise bumps on a round
                grain turn little; a rounded corner of radius r turning by theta gives
                ``theta (1 - r / r_in)``.
    n_points:   surface points used (2D: contour resampling, default spacing g/2; 3D: about this
                many marching-cubes vertices, default all); knob 5 of the cloning algorithm.
    """
    ls = _check_levelset(levelset)
    cs = _settings(ls.dim, n_points, smoothing, tolerance, min_excess)
    surf = surface(ls)
    r_in = _inscribed(ls, surf)[1]
    if ls.dim == 2:
        return _corners_2d(ls, surf, r_in, cs)
    return _corners_3d(ls, surf, r_in, cs)


def _roundness_from(c: Corners) -> float:
    if len(c.radii) == 0:
        return 1.0
    return float(min(1.0, c.radius() / c.r_in))


def roundness(levelset: LevelSet, **kw) -> float:
    """Roundness R = mean corner radius / r_in,max (Cho et al. 2006; thesis Eq. 3.2 uses r_cir,min
    in print, see the module docstring); 1 when no corner is found, capped at 1. Keywords: those
    of :func:`corners`."""
    return _roundness_from(corners(levelset, **kw))


def regularity(levelset: LevelSet, **kw) -> float:
    """Regularity rho = (S + R) / 2 (Cho et al. 2006, thesis Sec. 3.4)."""
    return 0.5 * (sphericity(levelset) + roundness(levelset, **kw))
