"""Geometric stochastic cloning of grains (thesis Chapter 4) and its mutation report (Sec. 4.4).

From a set of parent level sets, new grains ("clones") are generated that inherit the parents'
morphological statistics without copying any parent.

Morphological DNA (Sec. 4.2, :func:`extract_dna`)
--------------------------------------------------
Per parent: aspect ratio S/L, minimum principal dimension S, roundness (Cho et al., see
:mod:`rve.morphology`) and the radius field R(Phi, Theta) (2D: R(theta)) on a
:class:`~rve.morphology.RadialMesh` in the parent's principal frame (longest axis at
Phi = 0, Theta = pi/2, shortest at the poles). The radius field is *normalised* by the parent's
own equivalent ellipsoid, the ellipsoid of semi-axes L/2, I/2, S/2 in the same frame:
``rho_p(m) = R_p(m) / E_p(m)``; the per-mesh-point distribution of rho is the dimensionless
"spherical radius distribution" f(R) of Fig. 4.6.

Method ``"thesis"`` (Sec. 4.3, faithful)
----------------------------------------
1. *Embryo* (equivalent ellipsoid, Fig. 4.7): Monte Carlo sample (acceptance-rejection on the
   histogram, as in the thesis) an aspect ratio and a minimum principal dimension S; the maximum
   is ``L = S / AR``; in 3D the middle one is ``I ~ U(S, L)``. The embryo radius R*(m) is the
   radius of the ellipsoid (L/2, I/2, S/2) along each mesh direction.
2. *Development*: at each mesh point ``R** ~ f(R | mu = R*, sigma^2)`` with the standard deviation
   of the parents' normalised radius at that point, ``sigma(m) = R*(m) std_p rho_p(m)``, a normal
   truncated at ``truncation`` standard deviations (knob 3); mesh points are independent.
3. *Level set*: the star-shaped surface through the points (Phi, Theta, R**), linear between mesh
   points (``interpolation``), is turned into a signed distance on a grid of ``cells_across``
   cells across its shortest extent (knob 1): the distance to a dense sampling of the surface
   (spacing g/3 in 2D, 0.75 g in 3D; point-to-plane near it), the sign from the radial inside
   test.
4. *Roundness matching*: roundness values are sampled from the parents' distribution, sorted and
   assigned one-to-one to the embryos sorted by their own roundness (computed on
   ``roundness_points`` surface points, knob 5). An embryo rounder than its value is left alone;
   the others are *polished* by a Laplacian (curvature) smoother, ``phi <- phi + dt lap(phi)``
   with ``dt = attack g^2 / (2 dim)`` (knob 6, 0 < attack <= 1 for stability) for
   ``polish_iterations`` steps (knob 7) per round, re-initialised to a signed distance after each
   round, until it reaches its value (or ``max_rounds``).
5. The clone's level set is stored on a grid of ``output_cells`` cells across its shortest extent
   (knob 4, the accuracy of the clone's LS; default: the construction grid), centred at its
   centroid, in its (embryo) principal frame.

Method ``"pca"`` (improved; keeps the correlations)
---------------------------------------------------
The thesis samples each gene independently (aspect ratio, size, each mesh point), so the
correlations between them are lost: e.g. a large minimum dimension drawn with a small aspect
ratio gives an oversized grain (the thesis' 19 % diameter spread error). Here whole radius
fields are sampled jointly, through a linear model of ``f_p(m) = log R_p(m)``,
``f = mean + Z basis + residual``. Three versions (knob ``pca_model``; default "v3" in 3D, "v1" in
2D, where v1 already meets the goals):

* **v1**: PCA of f itself, size (the mean of f is ``log`` of a length) and normalised shape
  together; the leading ``k`` components explain ``pca_variance`` (0.95) of the variance.
* **v2**: the size ``s_p = mean_m f_p(m)`` is split off first and the PCA runs on the shape
  ``f_p - s_p`` (``pca_variance`` 0.8 of the shape variance); Z = [s - mean s, shape scores].
  In v1 the size dominates the variance, so that in 3D two components (size and one elongation
  mode) carried 95 % of it and everything else became white residual.

In both, the scores Z of a clone are drawn *jointly* by a variance-preserving smoothed bootstrap
(a kernel density sampler): a parent's score vector plus Gaussian noise of ``pca_bandwidth``
times each component's standard deviation, shrunk by ``1/sqrt(1 + h^2)`` so that the covariance
is kept. Sizes, elongations and radii stay jointly distributed; a clone equals no parent (h > 0).
v1 picks the parents at random; v2 picks each parent equally often (a balanced bootstrap; the
roundness targets too), which removes the picks' sampling noise from the clone means.
The residual (small-scale roughness) is sampled independently per mesh point, normal with the
residual's standard deviation there, truncated at ``truncation`` (knob 3) - the thesis'
development step applied to what PCA leaves out (a factor-analysis model overall). This
roughness is what lets the roundness matching reach low roundness targets (polishing only
raises roundness; the radial representation alone rounds the corners), but it biases the
measured proportions: 3D clones came out about 8 % too elongated. v2 therefore stretches each
developed clone along its principal axes (volume kept) until its principal dimensions have the
proportions of its smooth part (the sampled components without the residual).

* **v3** (the 3D default): v2's PCA and residual, with four descriptor genes sampled *jointly*
  with the scores: the equivalent diameter D and the proportions I / L, S / L of the principal
  dimensions (2D: D and S / L). One kernel sampler draws [scores, D, I / L, S / L]: balanced
  picks, Gaussian noise with ``pca_bandwidth``^2 times the genes' full covariance (correlations
  kept), antithetic (the second pick of a parent gets the negated noise of the first). Each
  developed clone is then mapped linearly along its principal axes (composed twice from the
  developed field) to the sampled proportions and diameter; the volume-preserving polishing keeps
  D. The roundness targets come from the same (1D) sampler. v2's smooth-part proportions left the
  aspect-ratio mean 3 % off (the 80 % shape part is itself biased), and its size (the mean of
  log R, not D) gave a 6 % diameter spread error; v3 samples what the report measures. The
  volume/surface ratio stays a control.

The finer default mesh in 3D (48 x (24 + poles)) lets the development resolve corners. The
roundness matching is the thesis' sorted assignment, with two changes: each polishing round
restores the volume (a constant shift of the signed distance, ``delta = (V0 - V) / A``:
volume-preserving curvature flow), and the last round is refined by bisection between the last
two states, keeping the one closest to the target. Roundness targets are drawn by smoothed
bootstrap instead of from a histogram.

The seven knobs of Sec. 4.4 are the fields of :class:`CloningKnobs` (with ``max_rounds``,
``interpolation``, ``pca_model``, ``pca_variance``, ``pca_bandwidth`` and ``dtype`` as further,
non-thesis, settings).
Everything is seeded by a ``numpy.random.Generator`` and deterministic.

Mutation report (Sec. 4.4, :func:`mutation_report`): relative errors of mean and standard deviation
of aspect ratio, roundness, equivalent diameter and volume/surface ratio (a control, not used by
the cloning), C_u = D60/D10 and C_c = D30^2/(D10 D60) of the diameter distribution (the thesis
prints C_c without the square, a typo of the standard definition), and two-sample
Kolmogorov-Smirnov statistics; :func:`plot_histograms` (Figs. 4.9-4.12) and :func:`plot_gallery`
(Fig. 4.8) write PNGs.
"""

from __future__ import annotations

import dataclasses
import os
from dataclasses import dataclass, field

import numpy as np
from scipy import ndimage, stats
from scipy.spatial import cKDTree

from rve import morphology as morph
from rve.levelset import LevelSet
from rve.morphology import Descriptors, RadialMesh

__all__ = [
    "CloningKnobs",
    "MorphologicalDNA",
    "CloneSet",
    "MutationReport",
    "extract_dna",
    "radial_levelset",
    "polish",
    "PolishResult",
    "clone",
    "select_clones",
    "mutation_report",
    "radius_spectrum",
    "plot_histograms",
    "plot_gallery",
]

METHODS = ("thesis", "pca")
_EMBRYO_BYTES = 512 * 2**20  # embryos kept between development and polishing; beyond, rebuilt
INTERPOLATIONS = ("linear", "cubic")
PCA_MODELS = ("v1", "v2", "v3")
PCA_VARIANCE_DEFAULT = {"v1": 0.95, "v2": 0.8, "v3": 0.8}


# ----------------------------------------------------------------------------------------------
# knobs
# ----------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class CloningKnobs:
    """The seven knobs of the cloning algorithm (thesis Sec. 4.4), plus a few settings.

    1. ``cells_across`` (24): cells of the clone's construction grid across its shortest extent.
    2. ``mesh`` (None: 16 x (8 + poles) in 3D for "thesis", 48 x (24 + poles) for "pca",
       64 angles in 2D): the radial mesh used both to extract the parents' radius distributions
       and to develop the embryo.
    3. ``truncation`` (2.5): width of the per-mesh-point radius sampling (the thesis'
       development; method "pca": its residual), in standard deviations; draws beyond are redrawn.
    4. ``output_cells`` (None: the construction grid): cells across the shortest extent of the
       clone's stored level set (its accuracy).
    5. ``roundness_points`` (None: contour spacing g/2 in 2D, all marching-cubes vertices in 3D):
       surface points used to compute roundness at each polishing round;
       ``roundness_smoothing`` (None: :data:`rve.morphology.SMOOTHING_DEFAULT`, 0.15 of r_in) the
       corner smoothing of that roundness, of the parents' and of the clones' (one definition
       throughout, so that the mutation report compares like with like).
    6. ``attack`` (0.5): polishing intensity, ``dt = attack g^2 / (2 dim)``; 0 < attack <= 1.
    7. ``polish_iterations`` (2): Laplacian steps per roundness-matching round.

    Not thesis knobs: ``max_rounds`` (60) cap on matching rounds; ``interpolation`` ("linear")
    of the radial surface between mesh points, in angle ("linear" | "cubic");
    ``pca_model`` (None: "v3" in 3D, "v1" in 2D) the model of method "pca" (see the module
    docstring): "v1" PCA of log R (size and shape together), random bootstrap picks; "v2" the size
    split off before the PCA, balanced bootstrap picks, proportions restored after the residual;
    "v3" as v2, with the diameter and proportions sampled jointly with the scores and matched;
    ``pca_variance`` (None: 0.95 for "v1", 0.8 for "v2" and "v3") share of the variance (v1: of log R; v2:
    of its shape part) carried by the jointly sampled principal components; ``pca_bandwidth``
    (0.3) kernel width of the PC-score sampler in standard deviations; ``dtype`` ("float64" |
    "float32") of the stored level sets.
    """

    cells_across: int = 24
    mesh: RadialMesh | None = None
    truncation: float = 2.5
    output_cells: int | None = None
    roundness_points: int | None = None
    roundness_smoothing: float | None = None
    attack: float = 0.5
    polish_iterations: int = 2
    max_rounds: int = 60
    interpolation: str = "linear"
    pca_variance: float | None = None
    pca_bandwidth: float = 0.3
    pca_model: str | None = None
    dtype: str = "float64"

    def __post_init__(self):
        def _int(name, v, lo, none_ok=False):
            if v is None and none_ok:
                return
            if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or v < lo:
                allowed = f"an integer >= {lo}" + (" or None" if none_ok else "")
                raise ValueError(f"CloningKnobs.{name}: {v!r}; allowed: {allowed}")

        _int("cells_across", self.cells_across, 6)
        if self.mesh is not None and not isinstance(self.mesh, RadialMesh):
            raise ValueError(f"CloningKnobs.mesh: {self.mesh!r}; allowed: None or a RadialMesh")
        t = self.truncation
        if isinstance(t, bool) or not isinstance(t, (int, float, np.floating)) or not (np.isfinite(t) and t >= 0.5):
            raise ValueError(f"CloningKnobs.truncation: {t!r}; allowed: a finite value >= 0.5 (standard deviations)")
        _int("output_cells", self.output_cells, 6, none_ok=True)
        _int("roundness_points", self.roundness_points, 16, none_ok=True)
        rs = self.roundness_smoothing
        if rs is not None and (isinstance(rs, bool) or not isinstance(rs, (int, float, np.floating))
                               or not (np.isfinite(rs) and rs >= 0)):
            raise ValueError(f"CloningKnobs.roundness_smoothing: {rs!r}; allowed: None or a finite value >= 0")
        a = self.attack
        if isinstance(a, bool) or not isinstance(a, (int, float, np.floating)) or not (0.0 < a <= 1.0):
            raise ValueError(f"CloningKnobs.attack: {a!r}; allowed: 0 < attack <= 1 (stability of the smoother)")
        _int("polish_iterations", self.polish_iterations, 1)
        _int("max_rounds", self.max_rounds, 0)
        if self.interpolation not in INTERPOLATIONS:
            raise ValueError(f"CloningKnobs.interpolation: {self.interpolation!r}; allowed: {INTERPOLATIONS}")
        pv = self.pca_variance
        if pv is not None and (isinstance(pv, bool) or not isinstance(pv, (int, float, np.floating))
                               or not (0.0 < pv <= 1.0)):
            raise ValueError(f"CloningKnobs.pca_variance: {pv!r}; allowed: None or 0 < pca_variance <= 1")
        hb = self.pca_bandwidth
        if isinstance(hb, bool) or not isinstance(hb, (int, float, np.floating)) or not (np.isfinite(hb) and hb >= 0):
            raise ValueError(f"CloningKnobs.pca_bandwidth: {hb!r}; allowed: a finite value >= 0")
        if self.pca_model is not None and self.pca_model not in PCA_MODELS:
            raise ValueError(f"CloningKnobs.pca_model: {self.pca_model!r}; allowed: None or one of {PCA_MODELS}")
        if self.dtype not in ("float64", "float32"):
            raise ValueError(f"CloningKnobs.dtype: {self.dtype!r}; allowed: 'float64' or 'float32'")

    def mesh_for(self, dim: int, method: str = "thesis") -> RadialMesh:
        """The radial mesh: ``mesh`` if set, else the thesis' 16 x (8 + poles) (3D, method
        "thesis"), 48 x (24 + poles) (3D, method "pca"), 64 angles (2D)."""
        if self.mesh is None:
            m = RadialMesh(3, 48, 24) if (dim == 3 and method == "pca") else RadialMesh.default(dim)
        else:
            m = self.mesh
        if m.dim != dim:
            raise ValueError(f"CloningKnobs.mesh: {m.name} is {m.dim}D; the parents are {dim}D")
        return m

    def pca_model_for(self, dim: int) -> str:
        """The PCA model used for grains of dimension dim: ``pca_model``, else "v3" in 3D, "v1" in 2D."""
        return self.pca_model if self.pca_model is not None else ("v3" if dim == 3 else "v1")

    def pca_variance_for(self, model: str) -> float:
        """``pca_variance``, else the model's default (v1 0.95, v2 and v3 0.8)."""
        return float(self.pca_variance) if self.pca_variance is not None else PCA_VARIANCE_DEFAULT[model]

    def to_dict(self) -> dict:
        d = {k: getattr(self, k) for k in self.__dataclass_fields__}
        m = d.pop("mesh")
        d["mesh"] = None if m is None else [m.dim, m.n_azimuth, m.n_polar]
        return d

    @classmethod
    def from_dict(cls, d: dict) -> "CloningKnobs":
        d = dict(d)
        m = d.pop("mesh", None)
        if m is not None:
            m = RadialMesh(int(m[0]), int(m[1]), int(m[2]))
        for k in ("cells_across", "output_cells", "roundness_points", "polish_iterations", "max_rounds"):
            if d.get(k) is not None:
                d[k] = int(d[k])
        return cls(mesh=m, **d)


# ----------------------------------------------------------------------------------------------
# morphological DNA (Sec. 4.2)
# ----------------------------------------------------------------------------------------------


def _ellipsoid_radius(dirs: np.ndarray, semi: np.ndarray) -> np.ndarray:
    """Radius of the ellipsoid with semi-axes ``semi`` (.., dim) along unit dirs (M, dim)."""
    semi = np.asarray(semi, dtype=np.float64)
    return 1.0 / np.sqrt(np.sum((dirs / semi[..., None, :]) ** 2, axis=-1))


@dataclass(frozen=True, eq=False)
class MorphologicalDNA:
    """The parents' morphological DNA (thesis Sec. 4.2), n parents, M mesh points.

    aspect_ratio, min_dimension, roundness, volume_surface_ratio, equivalent_diameter: (n,).
    principal_dimensions: (n, dim), descending.
    radius: (n, M) radius fields in the principal frames; normalised: (n, M) R / E, E the radius
    of each parent's equivalent ellipsoid (semi-axes = principal dimensions / 2).
    """

    dim: int
    mesh: RadialMesh
    aspect_ratio: np.ndarray
    min_dimension: np.ndarray
    principal_dimensions: np.ndarray
    roundness: np.ndarray
    volume_surface_ratio: np.ndarray
    equivalent_diameter: np.ndarray
    radius: np.ndarray
    normalised: np.ndarray
    descriptors: tuple = field(default=(), repr=False)

    @property
    def n(self) -> int:
        return int(len(self.aspect_ratio))

    def normalised_mean(self) -> np.ndarray:
        return self.normalised.mean(axis=0)

    def normalised_std(self) -> np.ndarray:
        """Per mesh point standard deviation of R / E (ddof=1 when n > 1)."""
        return self.normalised.std(axis=0, ddof=1 if self.n > 1 else 0)


def _as_descriptors(items, mesh, n_points, name, smoothing=None) -> list[Descriptors]:
    items = list(items)
    if not items:
        raise ValueError(f"{name}: empty; allowed: a non-empty list of LevelSet or Descriptors")
    out = []
    for i, it in enumerate(items):
        if isinstance(it, Descriptors):
            if mesh is not None and it.mesh != mesh:
                raise ValueError(f"{name}[{i}]: descriptors on mesh {it.mesh.name}; allowed: {mesh.name}")
            out.append(it)
        elif isinstance(it, LevelSet):
            out.append(morph.describe(it, mesh=mesh, n_points=n_points, smoothing=smoothing))
        else:
            raise ValueError(f"{name}[{i}]: {type(it).__name__}; allowed: LevelSet or Descriptors")
    dims = {d.dim for d in out}
    if len(dims) != 1:
        raise ValueError(f"{name}: mixes dimensions {sorted(dims)}; allowed: all 2D or all 3D")
    return out


def extract_dna(parents, *, mesh: RadialMesh | None = None, n_points: int | None = None,
                smoothing: float | None = None) -> MorphologicalDNA:
    """The morphological DNA of parents (list of LevelSet, or of Descriptors on ``mesh``);
    ``n_points`` and ``smoothing`` are the corner settings of :func:`rve.morphology.corners`."""
    items = list(parents) if not isinstance(parents, (LevelSet, Descriptors)) else [parents]
    if not items:
        raise ValueError("parents: empty; allowed: a non-empty list of LevelSet or Descriptors")
    first = items[0]
    dim = first.dim
    if mesh is None:
        mesh = first.mesh if isinstance(first, Descriptors) else RadialMesh.default(dim)
    if not isinstance(mesh, RadialMesh) or mesh.dim != dim:
        raise ValueError(f"mesh: {mesh!r}; allowed: a RadialMesh with dim={dim}")
    ds = _as_descriptors(items, mesh, n_points, "parents", smoothing)
    dims = np.array([d.principal_dimensions for d in ds])
    radius = np.array([d.radius_field for d in ds])
    if np.any(radius <= 0):
        bad = int(np.flatnonzero(np.any(radius <= 0, axis=1))[0])
        raise ValueError(f"parents[{bad}]: its centroid is outside the grain (radius 0); allowed: star-shaped grains")
    ell = _ellipsoid_radius(mesh.directions(), 0.5 * dims)
    return MorphologicalDNA(
        dim=dim,
        mesh=mesh,
        aspect_ratio=np.array([d.aspect_ratio for d in ds]),
        min_dimension=dims[:, -1].copy(),
        principal_dimensions=dims,
        roundness=np.array([d.roundness for d in ds]),
        volume_surface_ratio=np.array([d.volume_surface_ratio for d in ds]),
        equivalent_diameter=np.array([d.equivalent_diameter for d in ds]),
        radius=radius,
        normalised=radius / ell,
        descriptors=tuple(ds),
    )


# ----------------------------------------------------------------------------------------------
# sampling helpers
# ----------------------------------------------------------------------------------------------


def _sample_histogram(values: np.ndarray, n: int, rng: np.random.Generator, bins="auto") -> np.ndarray:
    """Acceptance-rejection Monte Carlo from the histogram of values (thesis [76])."""
    v = np.asarray(values, dtype=np.float64)
    lo, hi = float(v.min()), float(v.max())
    if hi - lo <= 1e-12 * max(abs(hi), 1.0):
        return np.full(n, lo)
    dens, edges = np.histogram(v, bins=bins, range=(lo, hi), density=True)
    top = dens.max()
    out = np.empty(0)
    while len(out) < n:
        x = rng.uniform(lo, hi, size=2 * (n - len(out)) + 8)
        u = rng.uniform(0.0, top, size=len(x))
        k = np.clip(np.searchsorted(edges, x, side="right") - 1, 0, len(dens) - 1)
        out = np.concatenate([out, x[u <= dens[k]]])
    return out[:n]


def _sample_smooth_bootstrap(values: np.ndarray, n: int, rng: np.random.Generator, clip=True,
                             balanced=False) -> np.ndarray:
    """Variance-preserving smoothed bootstrap (Silverman bandwidth), clipped to the data range;
    ``balanced``: every value is picked equally often (up to the remainder of n / len)."""
    v = np.asarray(values, dtype=np.float64)
    m, s = v.mean(), v.std()
    if s <= 0 or len(v) < 2:
        return np.full(n, m)
    iqr = np.subtract(*np.percentile(v, [75, 25]))
    h = 0.9 * min(s, iqr / 1.34 if iqr > 0 else s) * len(v) ** (-0.2)
    pick = _balanced_picks(len(v), n, rng) if balanced else rng.integers(0, len(v), n)
    x = v[pick] + h * rng.normal(size=n)
    x = m + (x - m) / np.sqrt(1.0 + (h / s) ** 2)
    return np.clip(x, v.min(), v.max()) if clip else x


def _truncated_normal(shape, trunc: float, rng: np.random.Generator) -> np.ndarray:
    z = rng.normal(size=shape)
    bad = np.abs(z) > trunc
    while bad.any():
        z[bad] = rng.normal(size=int(bad.sum()))
        bad = np.abs(z) > trunc
    return z


def _develop_thesis(dna: MorphologicalDNA, n: int, knobs: CloningKnobs, rng) -> np.ndarray:
    """Embryos (equivalent ellipsoids) and their development, Sec. 4.3: (n, M) radius fields."""
    ar = _sample_histogram(dna.aspect_ratio, n, rng)
    smin = _sample_histogram(dna.min_dimension, n, rng)
    lmax = smin / ar
    if dna.dim == 3:
        mid = rng.uniform(smin, lmax)
        semi = 0.5 * np.column_stack([lmax, mid, smin])
    else:
        semi = 0.5 * np.column_stack([lmax, smin])
    embryo = _ellipsoid_radius(dna.mesh.directions(), semi)  # (n, M) = R*
    sig = dna.normalised_std()[None, :]
    z = _truncated_normal(embryo.shape, knobs.truncation, rng)
    return embryo * np.maximum(1.0 + sig * z, 0.05)


def _balanced_picks(n_items: int, n: int, rng: np.random.Generator) -> np.ndarray:
    """n indices into n_items, each used floor(n / n_items) or one more times, in random order (a
    balanced bootstrap: the picked set's means are those of the items up to the remainder)."""
    rounds = -(-n // n_items)
    idx = np.concatenate([rng.permutation(n_items) for _ in range(rounds)])[:n]
    return rng.permutation(idx)


def _pca(dna: MorphologicalDNA, variance: float, size: str = "separate"):
    """Linear model of the log radius fields f = log R (n, M): ``f = mean + Z @ basis + resid``.

    size "separate": the log geometric-mean radius s_p = mean_m f_p(m) (the size) is split off,
    and PCA runs on the shape g_p = f_p - s_p only, keeping the leading k components that carry
    ``variance`` of the shape variance; Z = [s - mean s, shape scores] (n, 1 + k), basis =
    [ones; components]. size "joint": PCA of f itself (size and shape together), Z = scores.
    Returns mean (M,), basis (k', M), Z (n, k') and the residual fields (n, M) left out.
    """
    f = np.log(dna.radius)
    if size == "separate":
        s = f.mean(axis=1)
        g = f - s[:, None]
    else:
        s = None
        g = f
    mu = g.mean(axis=0)
    _, sv, vt = np.linalg.svd(g - mu, full_matrices=False)
    ev = sv**2
    tot = float(ev.sum())
    if tot <= 0:
        k = 0
    else:
        k = int(np.searchsorted(np.cumsum(ev) / tot, variance - 1e-12) + 1)
        k = min(k, int(np.sum(sv > 1e-12 * sv.max())))
    comps = vt[:k]
    scores = (g - mu) @ comps.T
    resid = (g - mu) - scores @ comps
    if s is None:
        return mu, comps, scores, resid
    basis = np.vstack([np.ones((1, f.shape[1])), comps])
    return mu + s.mean(), basis, np.column_stack([s - s.mean(), scores]), resid


def _develop_pca(dna: MorphologicalDNA, n: int, knobs: CloningKnobs, rng, smooth_too: bool = False):
    """Joint sampling of log radius fields (see :func:`_pca`): the scores by a variance-preserving
    smoothed bootstrap (model "v2": balanced picks; "v3": :func:`_kernel_bootstrap` jointly with
    the descriptor genes), plus a residual of independent normal noise per mesh point with the
    residual's standard deviation there. (n, M); with ``smooth_too`` also the fields without the
    residual; model "v3" returns (fields, targets [D, 1, I / L, S / L] (n, 1 + dim))."""
    model = knobs.pca_model_for(dna.dim)
    mu, basis, Z, resid = _pca(dna, knobs.pca_variance_for(model), "joint" if model == "v1" else "separate")
    k = basis.shape[0]
    h = knobs.pca_bandwidth
    if model == "v3":
        # scores, equivalent diameter and proportions of the parents, one joint kernel sampler
        X = np.column_stack([Z, _descriptor_genes(dna)])
        samp_all = _kernel_bootstrap(X, n, h, rng)
        samp, genes = samp_all[:, :k], samp_all[:, k:]
    else:
        pick = _balanced_picks(dna.n, n, rng) if model == "v2" else rng.integers(0, dna.n, n)
        sd = Z.std(axis=0)
        samp = (Z[pick] + h * sd[None, :] * rng.normal(size=(n, k))) / np.sqrt(1.0 + h * h)
    sres = resid.std(axis=0, ddof=1)
    noise = sres[None, :] * _truncated_normal((n, len(mu)), knobs.truncation, rng)
    smooth = mu[None, :] + samp @ basis
    if model == "v3":
        return np.exp(smooth + noise), _genes_to_targets(genes, dna)
    if smooth_too:
        return np.exp(smooth + noise), np.exp(smooth)
    return np.exp(smooth + noise)


def _descriptor_genes(dna: MorphologicalDNA) -> np.ndarray:
    """(n, dim) descriptor genes of model "v3": the equivalent diameter D and the proportions of
    the principal dimensions, I / L and S / L in 3D (S / L in 2D). Linear units: the sampler keeps
    their means and spreads (sampled in logs, the spreads of D and S / L came out 3-4 % too wide)."""
    d = dna.principal_dimensions
    return np.column_stack([dna.equivalent_diameter, d[:, 1:] / d[:, :1]])


def _genes_to_targets(genes: np.ndarray, dna: MorphologicalDNA) -> np.ndarray:
    """(n, 1 + dim) targets [D, 1, I / L, S / L] from sampled genes, made admissible: each at
    least half the parents' smallest value (a kernel draw near the thinnest parents can reach
    S / L <= 0; clipping to the parents' range instead narrowed the spreads by 1-2 %), the
    proportions at most 1 and ordered, I / L >= S / L."""
    g = np.maximum(genes, 0.5 * _descriptor_genes(dna).min(axis=0))
    D = g[:, 0]
    r = -np.sort(-np.minimum(g[:, 1:], 1.0), axis=1)  # descending: I / L >= S / L
    return np.column_stack([D, np.ones(len(D)), r])


def _kernel_bootstrap(X: np.ndarray, n: int, h: float, rng: np.random.Generator) -> np.ndarray:
    """Variance-preserving smoothed bootstrap of the rows of X (n_items, q), jointly: balanced picks
    shrunk towards the mean by 1 / sqrt(1 + h^2), plus Gaussian kernel noise whose covariance makes
    the clones' covariance the rows' sample covariance (ddof = 1), correlations included. h is the
    kernel width in units of the data's own covariance (h = 0: balanced resampling of the rows).

    The kernel noise is antithetic: the second pick of a row gets the negated noise of the first
    (the third fresh noise, the fourth its negation, ...). Each draw is still a kernel draw around
    its row, and two clones of one row differ (by twice the noise), but the noise adds nothing to
    the means and no row-noise cross term to the covariance: their sampling noise is much lower.
    """
    m = X.mean(axis=0)
    n_items = X.shape[0]
    c1 = np.atleast_2d(np.cov(X, rowvar=False, ddof=1))
    s2 = 1.0 + h * h
    # picks contribute C0 / s2 (C0 = (n-1)/n C1, their population covariance): the noise adds the rest
    cn = c1 * (1.0 - (n_items - 1) / (n_items * s2))
    w, v = np.linalg.eigh(0.5 * (cn + cn.T))
    a = v * np.sqrt(np.clip(w, 0.0, None))[None, :]
    pick = _balanced_picks(n_items, n, rng)
    eps = rng.normal(size=(n, X.shape[1]))
    seen = np.zeros(n_items, dtype=np.int64)
    first = np.empty(n_items, dtype=np.int64)
    for i, p in enumerate(pick):  # antithetic pairs of the picks of one row
        if seen[p] % 2:
            eps[i] = -eps[first[p]]
        else:
            first[p] = i
        seen[p] += 1
    return m + (X[pick] - m) / np.sqrt(s2) + eps @ a.T


def _stretched_field(values: np.ndarray, mesh: RadialMesh, T: np.ndarray, interpolation: str) -> np.ndarray:
    """Radius field, on the same mesh, of the star-shaped surface R(direction) mapped by the
    invertible linear map T (x -> T x): R'(d) = R(u) / |T^-1 d|, u = T^-1 d / |T^-1 d|."""
    d = mesh.directions()
    q = d @ np.linalg.inv(T).T
    nq = np.linalg.norm(q, axis=1)
    return _RadialSurface(mesh, values, interpolation).at_points(q) / nq


def _restore_proportions(embryo: LevelSet, values: np.ndarray, smooth: np.ndarray, mesh: RadialMesh,
                         knobs: CloningKnobs) -> tuple[LevelSet, np.ndarray]:
    """Stretch a developed clone (its radius field ``values``) along its principal axes so that
    its principal dimensions have the proportions of its smooth part (``smooth``: the sampled
    principal components without the residual); the volume-preserving stretch keeps the size.
    The per-point residual roughens the surface and biases the measured proportions (3D clones
    came out about 8 % too elongated); the smooth part's are unbiased. Returns (level set, field).
    """
    ls_s = radial_levelset(smooth, mesh, cells_across=knobs.cells_across, interpolation=knobs.interpolation)
    dims_s = morph.principal_dimensions(ls_s)
    morph.clear_cache(ls_s)
    _, axes = morph.principal_frame(embryo)
    dims = morph.principal_dimensions(embryo)
    c = dims_s / dims
    c = c / np.exp(np.mean(np.log(c)))
    if np.max(np.abs(c - 1.0)) < 1e-3:
        return embryo, values
    T = axes @ np.diag(c) @ axes.T
    v = _stretched_field(values, mesh, T, knobs.interpolation)
    morph.clear_cache(embryo)
    return radial_levelset(v, mesh, cells_across=knobs.cells_across, interpolation=knobs.interpolation), v


_MATCH_STEPS = 2  # linear maps of model "v3"'s target matching (the first one is off by 2-4 %)
_MATCH_TOL = 5e-3  # relative mismatch below which the second map is skipped


def _match_targets(embryo: LevelSet, values: np.ndarray, target: np.ndarray, mesh: RadialMesh,
                   knobs: CloningKnobs) -> tuple[LevelSet, np.ndarray]:
    """Model "v3": map a developed clone (its radius field ``values``) linearly, along its principal
    axes, so that its principal dimensions have the sampled proportions and its equivalent
    diameter the sampled one (``target`` = [D, 1, I / L, S / L]). Returns (level set, field)."""
    ls, v, T_all = embryo, values, np.eye(len(target) - 1)
    for it in range(_MATCH_STEPS):
        _, axes = morph.principal_frame(ls)
        dims = morph.principal_dimensions(ls)
        c = target[1:] / (dims / dims[0])
        c = c / np.exp(np.mean(np.log(c)))  # volume kept by the stretch
        k = float(target[0]) / morph.equivalent_diameter(ls)
        morph.clear_cache(ls)
        if it > 0 and max(np.max(np.abs(c - 1.0)), abs(k - 1.0)) < _MATCH_TOL:
            break
        T_all = k * (axes @ np.diag(c) @ axes.T) @ T_all
        # one map of the developed field (composed): each resampling of the field smooths it
        v = _stretched_field(values, mesh, T_all, knobs.interpolation)
        ls = radial_levelset(v, mesh, cells_across=knobs.cells_across, interpolation=knobs.interpolation)
    return ls, v


# ----------------------------------------------------------------------------------------------
# radial surface -> level set; signed distance from surface samples
# ----------------------------------------------------------------------------------------------


def _padded_mesh_grid(mesh: RadialMesh, values: np.ndarray):
    g = mesh.to_grid(values)
    if mesh.dim == 2:
        p = 4
        return np.pad(g, p, mode="wrap"), p, 0
    n_rows = g.shape[0]
    p = min(3, n_rows - 1)
    half = mesh.n_azimuth // 2
    top = np.roll(g[p:0:-1], half, axis=1)
    bottom = np.roll(g[n_rows - 2 : n_rows - 2 - p : -1], half, axis=1)
    rows = np.concatenate([top, g, bottom], axis=0)
    q = 4
    return np.pad(rows, ((0, 0), (q, q)), mode="wrap"), p, q


class _RadialSurface:
    """R(direction) of a star-shaped surface from its values on a RadialMesh."""

    def __init__(self, mesh: RadialMesh, values: np.ndarray, interpolation: str):
        self.mesh = mesh
        self.order = 1 if interpolation == "linear" else 3
        self.grid, self.prow, self.pcol = _padded_mesh_grid(mesh, values)
        if self.order == 3:
            self.coef = ndimage.spline_filter(self.grid, order=3, mode="nearest")
        else:
            self.coef = self.grid

    def __call__(self, *angles) -> np.ndarray:
        m = self.mesh
        if m.dim == 2:
            (t,) = angles
            x = np.mod(t, 2 * np.pi) / (2 * np.pi / m.n_azimuth) + self.prow
            return ndimage.map_coordinates(self.coef, [x], order=self.order, mode="nearest", prefilter=False)
        ph, th = angles
        r = th / (np.pi / (m.n_polar + 1)) + self.prow
        c = np.mod(ph, 2 * np.pi) / (2 * np.pi / m.n_azimuth) + self.pcol
        return ndimage.map_coordinates(self.coef, [r, c], order=self.order, mode="nearest", prefilter=False)

    def at_points(self, x: np.ndarray) -> np.ndarray:
        """R along the directions of points x (n, dim)."""
        if self.mesh.dim == 2:
            return self(np.arctan2(x[:, 1], x[:, 0]))
        rr = np.maximum(np.linalg.norm(x, axis=1), 1e-300)
        th = np.arccos(np.clip(x[:, 2] / rr, -1.0, 1.0))
        ph = np.arctan2(x[:, 1], x[:, 0])
        return self(ph, th)

    def samples(self, spacing: float, rmax: float):
        """Dense surface points (n, dim), outward unit normals (n, dim)."""
        m = self.mesh
        if m.dim == 2:
            nt = int(np.ceil(2 * np.pi * rmax / spacing))
            t = 2 * np.pi * np.arange(nt) / nt
            r = self(t)
            d = np.column_stack([np.cos(t), np.sin(t)])
            x = r[:, None] * d
            tan = (np.roll(x, -1, axis=0) - np.roll(x, 1, axis=0))
            nrm = np.column_stack([tan[:, 1], -tan[:, 0]])
        else:
            nth = int(np.ceil(np.pi * rmax / spacing))
            nph = int(np.ceil(2 * np.pi * rmax / spacing))
            th = (np.arange(nth) + 0.5) * np.pi / nth
            ph = 2 * np.pi * np.arange(nph) / nph
            pp, tt = np.meshgrid(ph, th)
            r = self(pp.ravel(), tt.ravel()).reshape(pp.shape)
            d = np.stack([np.sin(tt) * np.cos(pp), np.sin(tt) * np.sin(pp), np.cos(tt)], axis=-1)
            x = r[..., None] * d
            dph = np.roll(x, -1, axis=1) - np.roll(x, 1, axis=1)
            dth = np.gradient(x, axis=0)
            nrm = np.cross(dth, dph).reshape(-1, 3)
            x = x.reshape(-1, 3)
            d = d.reshape(-1, 3)
            # near the poles the Phi-tangent vanishes: fall back to the radial direction
            weak = np.linalg.norm(nrm, axis=1) < 1e-12 * rmax**2
            nrm[weak] = d[weak]
        nn = np.linalg.norm(nrm, axis=1, keepdims=True)
        nrm = nrm / np.maximum(nn, 1e-300)
        flip = np.sum(nrm * x, axis=1) < 0
        nrm[flip] = -nrm[flip]
        return x, nrm


def _grid_coords(origin, shape, g):
    axes = [origin[a] + g * np.arange(n) for a, n in enumerate(shape)]
    return np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, len(shape))


def _plane_distance(x, pts, nrm, d, j, lateral):
    v = x - pts[j]
    dn = np.abs(np.einsum("ij,ij->i", v, nrm[j]))
    lat2 = np.maximum(d * d - dn * dn, 0.0)
    return np.where(lat2 <= lateral**2, dn, d)


def _sdf_from_samples(origin, shape, g, fine, coarse, sign, band: float = 1.5) -> np.ndarray:
    """Signed distance on a grid from surface samples.

    fine, coarse: (points, outward unit normals, sample spacing) of the surface, the fine one
    with spacing well below g, the coarse one about g. Within ``band`` cells of the surface:
    distance to the nearest fine sample, point-to-plane where that sample is within 1.5 sample
    spacings laterally (first-order exact near the surface); farther, the same with the coarse
    samples (never less than the band). The sign is given.
    """
    x = _grid_coords(origin, shape, g)
    pts, nrm, sp = fine
    d, j = cKDTree(pts).query(x, distance_upper_bound=band * g)
    near = np.isfinite(d)
    out = np.empty(len(x))
    out[near] = _plane_distance(x[near], pts, nrm, d[near], j[near], 1.5 * sp)
    far = np.flatnonzero(~near)
    if len(far):
        pc, nc, spc = coarse
        tree = cKDTree(pc)
        bound = 4.0 * band * g
        while len(far):  # growing bounds: KD queries are slow for points far from everything
            ub = bound if bound < 1e3 * band * g else np.inf
            dc, jc = tree.query(x[far], distance_upper_bound=ub)
            ok = np.isfinite(dc)
            sel = far[ok]
            out[sel] = np.maximum(_plane_distance(x[sel], pc, nc, dc[ok], jc[ok], 1.5 * spc), band * g)
            far = far[~ok]
            bound *= 4.0
    return (sign.reshape(-1) * out).reshape(shape)


def _extent_grid(pts, cells_across, margin):
    ext = pts.max(axis=0) - pts.min(axis=0)
    g = float(ext.min()) / cells_across
    lo = pts.min(axis=0) - margin * g
    hi = pts.max(axis=0) + margin * g
    shape = tuple(int(s) for s in np.ceil((hi - lo) / g).astype(int) + 1)
    return lo, shape, g


def radial_levelset(values, mesh: RadialMesh, *, cells_across: int = 24, interpolation: str = "linear", margin: int = 4) -> LevelSet:
    """Signed-distance LevelSet of the star-shaped surface R(direction) given on ``mesh`` (centre
    at the origin, mesh frame = grid frame), on a grid of ``cells_across`` cells across its
    shortest extent (knob 1)."""
    if not isinstance(mesh, RadialMesh):
        raise ValueError(f"mesh: {mesh!r}; allowed: a RadialMesh")
    v = np.asarray(values, dtype=np.float64)
    if v.shape != (mesh.size,):
        raise ValueError(f"values: shape {v.shape}; allowed: ({mesh.size},) for mesh {mesh.name}")
    if not np.all(np.isfinite(v)) or np.any(v <= 0):
        raise ValueError("values: radii must be finite and > 0")
    if interpolation not in INTERPOLATIONS:
        raise ValueError(f"interpolation: {interpolation!r}; allowed: {INTERPOLATIONS}")
    if int(cells_across) != cells_across or cells_across < 6:
        raise ValueError(f"cells_across: {cells_across!r}; allowed: an integer >= 6")
    surf = _RadialSurface(mesh, v, interpolation)
    rmax = float(v.max()) * 1.1
    coarse, _ = surf.samples(rmax * 2 * np.pi / 720, rmax)
    lo, shape, g = _extent_grid(coarse, cells_across, margin)
    s = g / 3.0 if mesh.dim == 2 else 0.75 * g
    fine = (*surf.samples(s, rmax), s)
    coarse = (*surf.samples(g, rmax), g)
    x = _grid_coords(lo, shape, g)
    sign = np.where(np.linalg.norm(x, axis=1) < surf.at_points(x), -1.0, 1.0)
    phi = _sdf_from_samples(lo, shape, g, fine, coarse, sign)
    return LevelSet(phi, lo, g)


def _reinitialize(ls: LevelSet) -> LevelSet:
    """Signed distance to the zero level set of ls on the same grid (sign kept)."""
    surf = morph.surface(ls)
    g = ls.spacing
    s = g / 3.0 if ls.dim == 2 else 0.75 * g
    def with_normals(p, sp):
        _, grad = ls.evaluate(p)
        return p, grad / np.maximum(np.linalg.norm(grad, axis=1, keepdims=True), 1e-300), sp

    fine = with_normals(surf.dense_points(s), s)
    coarse = with_normals(surf.vertices, g)
    phi = _sdf_from_samples(ls.origin, ls.shape, g, fine, coarse, np.sign(np.asarray(ls.phi, dtype=np.float64)))
    return LevelSet(phi, ls.origin, g)


def _heat(phi: np.ndarray, c: float, steps: int) -> np.ndarray:
    """``steps`` explicit Laplacian steps phi += c * (sum of neighbours - 2 dim phi)."""
    phi = np.array(phi, dtype=np.float64)
    dim = phi.ndim
    for _ in range(steps):
        p = np.pad(phi, 1, mode="edge")
        lap = -2.0 * dim * phi
        for a in range(dim):
            lo = [slice(1, -1)] * dim
            hi = [slice(1, -1)] * dim
            lo[a] = slice(0, -2)
            hi[a] = slice(2, None)
            lap += p[tuple(lo)] + p[tuple(hi)]
        phi += c * lap
    return phi


@dataclass(frozen=True)
class PolishResult:
    """What :func:`polish` returns: the polished level set, its roundness, the rounds used."""

    levelset: LevelSet
    roundness: float
    rounds: int


_REFINE_STEPS = 4  # bisection steps of the refined (method "pca") roundness matching


def polish(
    levelset: LevelSet,
    target: float,
    *,
    attack: float = 0.5,
    iterations: int = 4,
    max_rounds: int = 60,
    n_points: int | None = None,
    smoothing: float | None = None,
    preserve_volume: bool = False,
    refine: bool = False,
) -> PolishResult:
    """Laplacian (curvature) polishing until roundness >= target (thesis Sec. 4.3).

    Each round: ``iterations`` steps ``phi += dt lap(phi)``, ``dt = attack g^2 / (2 dim)``, then
    re-initialisation to a signed distance; ``preserve_volume`` shifts phi by (V0 - V) / A after
    each round; ``refine`` bisects (4 steps) between the last two rounds and keeps the state
    closest to the target. ``n_points``, ``smoothing``: the corner settings of the roundness
    (:func:`rve.morphology.corners`).
    Returns (levelset, roundness reached, rounds used).
    """
    if not (0.0 < attack <= 1.0):
        raise ValueError(f"attack: {attack!r}; allowed: 0 < attack <= 1")
    if int(iterations) != iterations or iterations < 1:
        raise ValueError(f"iterations: {iterations!r}; allowed: an integer >= 1")
    ls = levelset
    r = morph.roundness(ls, n_points=n_points, smoothing=smoothing)
    if r >= target:
        return PolishResult(ls, r, 0)
    v0 = morph.volume(ls) if preserve_volume else None
    c = attack / (2.0 * ls.dim)
    prev, r_prev = ls, r
    for k in range(1, max_rounds + 1):
        phi = _heat(prev.phi, c, iterations)
        if not np.any(phi < 0):
            return PolishResult(prev, r_prev, k - 1)
        cur = _reinitialize(LevelSet(phi, prev.origin, prev.spacing))
        if preserve_volume:
            delta = (v0 - morph.volume(cur)) / morph.surface_area(cur)
            cur = LevelSet(np.asarray(cur.phi) - delta, cur.origin, cur.spacing)
        r = morph.roundness(cur, n_points=n_points, smoothing=smoothing)
        if r >= target:
            if refine:
                lo, hi, best, rbest = 0.0, 1.0, cur, r
                if abs(r_prev - target) < abs(rbest - target):
                    best, rbest = prev, r_prev
                for _ in range(_REFINE_STEPS):
                    t = 0.5 * (lo + hi)
                    mix = LevelSet((1 - t) * np.asarray(prev.phi) + t * np.asarray(cur.phi), cur.origin, cur.spacing)
                    rm = morph.roundness(mix, n_points=n_points, smoothing=smoothing)
                    if rm >= target:
                        hi = t
                    else:
                        lo = t
                    if abs(rm - target) < abs(rbest - target):
                        best, rbest = mix, rm
                return PolishResult(best, rbest, k)
            return PolishResult(cur, r, k)
        prev, r_prev = cur, r
    return PolishResult(prev, r_prev, max_rounds)


def _resample(ls: LevelSet, cells_across: int) -> LevelSet:
    surf = morph.surface(ls)
    c, axes = morph.principal_frame(ls)
    ext = np.ptp(surf.vertices @ axes, axis=0).min()
    g = float(ext) / cells_across
    lo_box = surf.vertices.min(axis=0) - 4 * g
    hi_box = surf.vertices.max(axis=0) + 4 * g
    shape = tuple(int(s) for s in np.ceil((hi_box - lo_box) / g).astype(int) + 1)
    x = _grid_coords(lo_box, shape, g)
    idx = ((x - ls.origin) / ls.spacing).T
    phi = ndimage.map_coordinates(np.asarray(ls.phi, dtype=np.float64), idx, order=1, mode="nearest")
    # outside the old grid: distance grows at least linearly
    far = np.linalg.norm(np.maximum(0, np.maximum(ls.origin - x, x - (ls.origin + ls.spacing * (np.array(ls.shape) - 1)))), axis=1)
    return LevelSet((phi + far).reshape(shape), lo_box, g)


# ----------------------------------------------------------------------------------------------
# cloning
# ----------------------------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class CloneSet:
    """Clones and their history. levelsets / descriptors: n each; target_roundness,
    embryo_roundness, final roundness in descriptors; polish_rounds: (n,) ints."""

    levelsets: tuple
    descriptors: tuple
    target_roundness: np.ndarray
    embryo_roundness: np.ndarray
    polish_rounds: np.ndarray
    method: str
    knobs: CloningKnobs
    seed: int | None
    mesh: RadialMesh

    def __len__(self) -> int:
        return len(self.levelsets)

    def meta(self) -> dict:
        """Generating settings for a clone library."""
        return {"method": self.method, "knobs": self.knobs.to_dict(), "seed": self.seed, "mesh": self.mesh.name}

    @property
    def elongation(self) -> np.ndarray:
        """(n,) elongation L / S of each clone (1 / aspect ratio; 1 = isometric)."""
        return np.array([1.0 / d.aspect_ratio for d in self.descriptors])

    def subset(self, indices) -> "CloneSet":
        """The clones at ``indices`` (in that order), with their histories."""
        idx = np.asarray(indices, dtype=np.int64).reshape(-1)
        if idx.size and (idx.min() < -len(self) or idx.max() >= len(self)):
            raise ValueError(f"indices: {indices!r}; allowed: integers in [0, {len(self)})")
        return dataclasses.replace(
            self,
            levelsets=tuple(self.levelsets[i] for i in idx),
            descriptors=tuple(self.descriptors[i] for i in idx),
            target_roundness=np.asarray(self.target_roundness)[idx],
            embryo_roundness=np.asarray(self.embryo_roundness)[idx],
            polish_rounds=np.asarray(self.polish_rounds)[idx],
        )


def select_clones(clones: CloneSet, *, max_elongation: float | None = None, count: int | None = None) -> CloneSet:
    """Clones kept for a packing: those with elongation L / S <= ``max_elongation`` (None: all), the
    first ``count`` of them (None: all), in generation order.

    Very elongated clones need large bounding spheres (a low initial solid fraction, many
    neighbours per grain) and many surface nodes; an RVE that must stay cheap leaves them out. The
    kept set no longer has the parents' elongation statistics: compare it with a mutation report.
    """
    if not isinstance(clones, CloneSet):
        raise ValueError(f"clones: {type(clones).__name__}; allowed: a CloneSet")
    if max_elongation is not None and not (np.isfinite(max_elongation) and max_elongation >= 1.0):
        raise ValueError(f"max_elongation: {max_elongation!r}; allowed: None or a finite value >= 1 (L / S)")
    if count is not None and (isinstance(count, bool) or not isinstance(count, (int, np.integer)) or count < 1):
        raise ValueError(f"count: {count!r}; allowed: None or an integer >= 1")
    keep = np.arange(len(clones))
    if max_elongation is not None:
        keep = keep[clones.elongation <= max_elongation]
    if count is not None:
        if keep.size < count:
            raise ValueError(f"count: {count}; only {keep.size} of {len(clones)} clones have elongation <= "
                             f"{max_elongation}; allowed: more clones, a larger max_elongation or a smaller count")
        keep = keep[:count]
    if keep.size == 0:
        raise ValueError(f"max_elongation: {max_elongation}; no clone qualifies (smallest elongation "
                         f"{clones.elongation.min():.3g})")
    return clones.subset(keep)


def clone(
    source,
    n: int,
    *,
    method: str = "thesis",
    knobs: CloningKnobs | None = None,
    seed=None,
    progress: bool = False,
) -> CloneSet:
    """Generate ``n`` clones from parents (list of LevelSet / Descriptors) or their DNA.

    method: "thesis" (Sec. 4.3 as published) or "pca" (joint sampling, see the module docstring).
    seed: int, None or numpy Generator; the same int gives identical arrays.
    """
    if method not in METHODS:
        raise ValueError(f"method: {method!r}; allowed: {METHODS}")
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 1:
        raise ValueError(f"n: {n!r}; allowed: an integer >= 1")
    knobs = CloningKnobs() if knobs is None else knobs
    if not isinstance(knobs, CloningKnobs):
        raise ValueError(f"knobs: {type(knobs).__name__}; allowed: CloningKnobs")
    if isinstance(source, MorphologicalDNA):
        dna = source
        if knobs.mesh is not None and knobs.mesh != dna.mesh:
            raise ValueError(f"knobs.mesh: {knobs.mesh.name}; the DNA was extracted on {dna.mesh.name}")
    else:
        items = list(source)
        if not items:
            raise ValueError("source: empty; allowed: parents (LevelSet / Descriptors) or a MorphologicalDNA")
        if knobs.mesh is None and isinstance(items[0], Descriptors):
            mesh = items[0].mesh
        else:
            mesh = knobs.mesh_for(items[0].dim, method)
        dna = extract_dna(items, mesh=mesh, n_points=knobs.roundness_points, smoothing=knobs.roundness_smoothing)
    if dna.n < 2:
        raise ValueError(f"source: {dna.n} parent; allowed: at least 2 parents")
    seed_rec = int(seed) if isinstance(seed, (int, np.integer)) and not isinstance(seed, bool) else None
    rng = seed if isinstance(seed, np.random.Generator) else np.random.default_rng(seed)

    smooth = gene_targets = None
    model = knobs.pca_model_for(dna.dim) if method == "pca" else None
    if method == "thesis":
        fields_ = _develop_thesis(dna, n, knobs, rng)
    elif model == "v2":
        fields_, smooth = _develop_pca(dna, n, knobs, rng, smooth_too=True)
    elif model == "v3":
        fields_, gene_targets = _develop_pca(dna, n, knobs, rng)
    else:
        fields_ = _develop_pca(dna, n, knobs, rng)
    if method == "thesis":
        targets = _sample_histogram(dna.roundness, n, rng)
    elif model == "v3":
        targets = np.clip(_kernel_bootstrap(dna.roundness[:, None], n, knobs.pca_bandwidth, rng)[:, 0], 0.0, 1.0)
    else:
        targets = np.clip(_sample_smooth_bootstrap(dna.roundness, n, rng, balanced=model == "v2"), 0.0, 1.0)

    it = range(n)
    if progress:
        from tqdm import tqdm

        it = tqdm(it, desc="embryos")
    def embryo(i):
        return radial_levelset(fields_[i], dna.mesh, cells_across=knobs.cells_across, interpolation=knobs.interpolation)

    embryos, r_emb, kept = [], np.empty(n), 0
    for i in it:
        e = embryo(i)
        if smooth is not None:
            e, fields_[i] = _restore_proportions(e, fields_[i], smooth[i], dna.mesh, knobs)
        elif gene_targets is not None:
            e, fields_[i] = _match_targets(e, fields_[i], gene_targets[i], dna.mesh, knobs)
        r_emb[i] = morph.roundness(e, n_points=knobs.roundness_points, smoothing=knobs.roundness_smoothing)
        kept += e.phi.nbytes
        embryos.append(e if kept <= _EMBRYO_BYTES else None)  # beyond the budget: rebuilt later
        morph.clear_cache(e)
    # sorted one-to-one assignment (Sec. 4.3)
    assigned = np.empty(n)
    assigned[np.argsort(r_emb, kind="stable")] = np.sort(targets)

    pv = method == "pca"
    lsets, descs, rounds = [], [], np.zeros(n, dtype=np.int64)
    it = range(n)
    if progress:
        from tqdm import tqdm

        it = tqdm(it, desc="polishing")
    for i in it:
        e = embryos[i] if embryos[i] is not None else embryo(i)
        embryos[i] = None
        res = polish(
            e, assigned[i], attack=knobs.attack, iterations=knobs.polish_iterations,
            max_rounds=knobs.max_rounds, n_points=knobs.roundness_points, smoothing=knobs.roundness_smoothing,
            preserve_volume=pv, refine=pv,
        )
        ls = res.levelset
        rounds[i] = res.rounds
        if knobs.output_cells is not None:
            ls = _resample(ls, knobs.output_cells)
        ls = ls.translated(-morph.centroid(ls))
        if knobs.dtype == "float32":
            ls = ls.astype(np.float32)
        lsets.append(ls)
        descs.append(morph.describe(ls, mesh=dna.mesh, n_points=knobs.roundness_points,
                                    smoothing=knobs.roundness_smoothing))
        morph.clear_cache(ls)
    return CloneSet(
        levelsets=tuple(lsets),
        descriptors=tuple(descs),
        target_roundness=assigned,
        embryo_roundness=r_emb,
        polish_rounds=rounds,
        method=method,
        knobs=knobs,
        seed=seed_rec,
        mesh=dna.mesh,
    )


# ----------------------------------------------------------------------------------------------
# mutation report (Sec. 4.4)
# ----------------------------------------------------------------------------------------------

REPORT_QUANTITIES = ("aspect_ratio", "roundness", "equivalent_diameter", "volume_surface_ratio", "sphericity")
SPECTRUM_DEGREES = 8
"""Highest degree (3D: spherical-harmonic l; 2D: Fourier mode) of the radius-field spectrum."""


def _real_sph_harm(l_max: int, dirs: np.ndarray) -> np.ndarray:
    """Real spherical harmonics Y_lm (l = 0..l_max, m = -l..l) at unit directions: (n, (l_max+1)^2),
    columns in order (0,0), (1,-1), (1,0), (1,1), (2,-2), ..."""
    from scipy.special import sph_harm_y

    theta = np.arccos(np.clip(dirs[:, 2], -1.0, 1.0))
    phi = np.arctan2(dirs[:, 1], dirs[:, 0])
    cols = []
    for l in range(l_max + 1):
        for m in range(-l, l + 1):
            y = sph_harm_y(l, abs(m), theta, phi)
            if m < 0:
                cols.append(np.sqrt(2.0) * (-1) ** m * y.imag)
            elif m == 0:
                cols.append(y.real)
            else:
                cols.append(np.sqrt(2.0) * (-1) ** m * y.real)
    return np.column_stack(cols)


def radius_spectrum(descriptors, degrees: int = SPECTRUM_DEGREES) -> np.ndarray:
    """Mean power spectrum of the grains' normalised radius fields r = R / mean(R) - 1: (degrees,)
    for degree / mode 1..degrees.

    2D: the Fourier power |c_k|^2 of r(theta) on its polar mesh (mode k = k lobes).
    3D: the power sum_m a_lm^2 / (4 pi) of degree l of the least-squares real spherical-harmonic
    fit of r on the mesh directions (l <= ``degrees``; the thesis' 16 x (8 + poles) mesh has 130
    directions for the 81 coefficients of l <= 8). Each grain uses its own mesh, so that parents
    and clones on different meshes compare; degree 2 is the elongation, higher degrees the
    angularity.
    """
    ds = list(descriptors)
    if not ds:
        raise ValueError("descriptors: empty; allowed: a non-empty list of Descriptors")
    if int(degrees) != degrees or degrees < 1:
        raise ValueError(f"degrees: {degrees!r}; allowed: an integer >= 1")
    out = []
    basis = {}
    for d in ds:
        r = np.asarray(d.radius_field, dtype=np.float64)
        r = r / r.mean() - 1.0
        if d.dim == 2:
            if len(r) < 2 * degrees + 1:
                raise ValueError(f"degrees: {degrees} needs a polar mesh of >= {2 * degrees + 1} angles; "
                                 f"allowed: degrees <= {(len(r) - 1) // 2}")
            c = np.fft.rfft(r) / len(r)
            out.append(2.0 * np.abs(c[1:degrees + 1]) ** 2)
        else:
            key = d.mesh
            if key not in basis:
                if d.mesh.size < (degrees + 1) ** 2:
                    raise ValueError(f"degrees: {degrees} needs >= {(degrees + 1) ** 2} mesh directions; "
                                     f"{d.mesh.name} has {d.mesh.size}")
                basis[key] = np.linalg.pinv(_real_sph_harm(degrees, d.mesh.directions()))
            a = basis[key] @ r
            out.append(np.array([np.sum(a[l * l:(l + 1) ** 2] ** 2) for l in range(1, degrees + 1)]) / (4 * np.pi))
    return np.mean(out, axis=0)


def _descs(x, name) -> list[Descriptors]:
    if isinstance(x, CloneSet):
        return list(x.descriptors)
    if isinstance(x, MorphologicalDNA):
        return list(x.descriptors)
    return _as_descriptors(x, None, None, name)


def _gradation(d: np.ndarray):
    d10, d30, d60 = np.percentile(d, [10, 30, 60])
    return d10, d30, d60, d60 / d10, d30**2 / (d10 * d60)


@dataclass(frozen=True)
class MutationReport:
    """Relative errors |clone - parent| / |parent| (thesis Sec. 4.4).

    rows: {quantity: {parent_mean, clone_mean, mean_error, parent_std, clone_std, std_error,
    ks, ks_pvalue}}; gradation: {"parents": (D10, D30, D60, Cu, Cc), "clones": (...),
    "cu_error": .., "cc_error": ..}; spectrum: {"parents": (L,), "clones": (L,), "error": (L,)
    relative error of the mean radius-field power per degree 1..L (:func:`radius_spectrum`)}.
    """

    rows: dict
    gradation: dict
    n_parents: int
    n_clones: int
    spectrum: dict = field(default_factory=dict)

    def max_mean_error(self) -> float:
        return max(r["mean_error"] for r in self.rows.values())

    def max_std_error(self) -> float:
        return max(r["std_error"] for r in self.rows.values())

    def table(self) -> str:
        lines = [
            f"mutation report: {self.n_parents} parents, {self.n_clones} clones",
            f"{'quantity':<22}{'parent mean':>12}{'clone mean':>12}{'err %':>8}"
            f"{'parent std':>12}{'clone std':>12}{'err %':>8}{'KS':>7}{'p':>7}",
        ]
        for k, r in self.rows.items():
            lines.append(
                f"{k:<22}{r['parent_mean']:>12.4g}{r['clone_mean']:>12.4g}{100 * r['mean_error']:>8.2f}"
                f"{r['parent_std']:>12.4g}{r['clone_std']:>12.4g}{100 * r['std_error']:>8.2f}"
                f"{r['ks']:>7.3f}{r['ks_pvalue']:>7.3f}"
            )
        gp, gc = self.gradation["parents"], self.gradation["clones"]
        lines.append(
            f"Cu = D60/D10: parents {gp[3]:.3f}, clones {gc[3]:.3f} ({100 * self.gradation['cu_error']:.2f} %); "
            f"Cc = D30^2/(D10 D60): parents {gp[4]:.3f}, clones {gc[4]:.3f} ({100 * self.gradation['cc_error']:.2f} %)"
        )
        if self.spectrum:
            e = self.spectrum["error"]
            lines.append("radius-field power per degree 1.." + str(len(e)) + ", error %: "
                         + " ".join(f"{100 * v:.1f}" for v in e))
        return "\n".join(lines)


def mutation_report(parents, clones, *, quantities=REPORT_QUANTITIES) -> MutationReport:
    """Compare parents and clones (lists of LevelSet / Descriptors, a CloneSet or a DNA)."""
    p = _descs(parents, "parents")
    c = _descs(clones, "clones")
    if len(p) < 2 or len(c) < 2:
        raise ValueError(f"parents/clones: {len(p)} and {len(c)}; allowed: at least 2 of each")
    rows = {}
    for q in quantities:
        if q not in morph.SCALARS:
            raise ValueError(f"quantities: {q!r}; allowed: {morph.SCALARS}")
        a = np.array([float(getattr(d, q)) for d in p])
        b = np.array([float(getattr(d, q)) for d in c])
        ks = stats.ks_2samp(a, b)
        pm, cm, ps, cs = a.mean(), b.mean(), a.std(ddof=1), b.std(ddof=1)
        rows[q] = dict(
            parent_mean=float(pm), clone_mean=float(cm), mean_error=float(abs(cm - pm) / abs(pm)),
            parent_std=float(ps), clone_std=float(cs), std_error=float(abs(cs - ps) / ps) if ps > 0 else float("nan"),
            ks=float(ks.statistic), ks_pvalue=float(ks.pvalue),
        )
    dp = np.array([d.equivalent_diameter for d in p])
    dc = np.array([d.equivalent_diameter for d in c])
    gp, gc = _gradation(dp), _gradation(dc)
    grad = {"parents": gp, "clones": gc, "cu_error": abs(gc[3] - gp[3]) / gp[3], "cc_error": abs(gc[4] - gp[4]) / gp[4]}
    sp, sc = radius_spectrum(p), radius_spectrum(c)
    err = np.full_like(sp, np.nan)
    np.divide(np.abs(sc - sp), sp, out=err, where=sp > 0)
    spec = {"parents": sp, "clones": sc, "error": err}
    return MutationReport(rows=rows, gradation=grad, n_parents=len(p), n_clones=len(c), spectrum=spec)


# ----------------------------------------------------------------------------------------------
# plots (matplotlib's object API with the Agg canvas: no global pyplot state)
# ----------------------------------------------------------------------------------------------

_LABELS = {
    "aspect_ratio": "aspect ratio S/L",
    "roundness": "roundness",
    "equivalent_diameter": "equivalent diameter",
    "volume_surface_ratio": "volume / surface",
    "sphericity": "sphericity",
}


def _save(fig, path):
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    FigureCanvasAgg(fig)
    d = os.path.dirname(os.fspath(path))
    if d:
        os.makedirs(d, exist_ok=True)
    fig.savefig(path, dpi=110)


def plot_histograms(parents, clones, path, *, quantities=REPORT_QUANTITIES, bins: int = 25):
    """Histogram overlays parents (red) / clones (blue) per quantity (Figs. 4.9-4.12), plus the
    percent-passing curve of the equivalent diameter (Fig. 4.11 right); PNG at ``path``."""
    from matplotlib.figure import Figure

    p = _descs(parents, "parents")
    c = _descs(clones, "clones")
    nq = len(quantities) + 1
    ncol = 3
    nrow = int(np.ceil(nq / ncol))
    fig = Figure(figsize=(4.2 * ncol, 3.3 * nrow))
    for i, q in enumerate(quantities):
        ax = fig.add_subplot(nrow, ncol, i + 1)
        a = np.array([float(getattr(d, q)) for d in p])
        b = np.array([float(getattr(d, q)) for d in c])
        edges = np.histogram_bin_edges(np.concatenate([a, b]), bins=bins)
        ax.hist(a, bins=edges, density=True, histtype="step", color="tab:red", lw=1.6, label=f"parents ({len(a)})")
        ax.hist(b, bins=edges, density=True, histtype="step", color="tab:blue", lw=1.6, label=f"clones ({len(b)})")
        ax.set_xlabel(_LABELS.get(q, q))
        ax.set_ylabel("density")
        ax.legend(fontsize=7)
    ax = fig.add_subplot(nrow, ncol, nq)
    for ds, col, lab in ((p, "tab:red", "parents"), (c, "tab:blue", "clones")):
        d = np.sort([x.equivalent_diameter for x in ds])
        ax.semilogx(d, 100 * np.arange(1, len(d) + 1) / len(d), color=col, label=lab)
    ax.set_xlabel("equivalent diameter D")
    ax.set_ylabel("% passing")
    ax.legend(fontsize=7)
    fig.tight_layout()
    _save(fig, path)
    return path


def _draw(ax, ls: LevelSet, color):
    if ls.dim == 2:
        x, y = ls.grid_points()
        ax.contourf(x, y, np.asarray(ls.phi, dtype=np.float64).T, levels=[-1e30, 0.0], colors=[color])
        ax.contour(x, y, np.asarray(ls.phi, dtype=np.float64).T, levels=[0.0], colors="k", linewidths=0.8)
        ax.set_aspect("equal")
        ax.axis("off")
        return
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection

    s = morph.surface(ls)
    tri = s.vertices[s.faces]
    nrm = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    nrm /= np.maximum(np.linalg.norm(nrm, axis=1, keepdims=True), 1e-300)
    shade = 0.35 + 0.65 * np.clip(nrm @ np.array([0.3, 0.4, 0.87]), 0, 1)
    base = np.array(__import__("matplotlib.colors", fromlist=["to_rgb"]).to_rgb(color))
    ax.add_collection3d(Poly3DCollection(tri, facecolors=shade[:, None] * base, edgecolor="none"))
    lo, hi = s.vertices.min(axis=0), s.vertices.max(axis=0)
    c, r = 0.5 * (lo + hi), 0.5 * np.max(hi - lo)
    ax.set_xlim(c[0] - r, c[0] + r)
    ax.set_ylim(c[1] - r, c[1] + r)
    ax.set_zlim(c[2] - r, c[2] + r)
    ax.set_box_aspect((1, 1, 1))
    ax.axis("off")


def plot_gallery(parents, clones, path, *, n: int = 5, seed=0):
    """``n`` random parents (left column) beside ``n`` clones (right column), Fig. 4.8; PNG."""
    from matplotlib.figure import Figure

    pl = [x for x in (parents.levelsets if isinstance(parents, CloneSet) else parents)]
    cl = [x for x in (clones.levelsets if isinstance(clones, CloneSet) else clones)]
    if not pl or not cl:
        raise ValueError("parents/clones: need level sets to draw")
    for name, lst in (("parents", pl), ("clones", cl)):
        for i, x in enumerate(lst):
            if not isinstance(x, LevelSet):
                raise ValueError(f"{name}[{i}]: {type(x).__name__}; allowed: LevelSet")
    rng = np.random.default_rng(seed)
    k = min(n, len(pl), len(cl))
    ip = rng.choice(len(pl), k, replace=False)
    ic = rng.choice(len(cl), k, replace=False)
    fig = Figure(figsize=(4.4, 2.2 * k))
    proj = "3d" if pl[0].dim == 3 else None
    for row in range(k):
        ax = fig.add_subplot(k, 2, 2 * row + 1, projection=proj)
        _draw(ax, pl[ip[row]], "tab:red")
        if row == 0:
            ax.set_title("parents")
        ax = fig.add_subplot(k, 2, 2 * row + 2, projection=proj)
        _draw(ax, cl[ic[row]], "tab:blue")
        if row == 0:
            ax.set_title("clones")
    fig.tight_layout()
    _save(fig, path)
    return path
