"""Method ``"pca"`` of the cloning: whole radius fields sampled jointly through a linear model.

The thesis samples each gene independently (aspect ratio, size, each mesh point), so the
correlations between them are lost: e.g. a large minimum dimension drawn with a small aspect
ratio gives an oversized grain (the thesis' diameter spread error). Here whole radius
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
measured proportions (3D clones came out too elongated). v2 therefore stretches each
developed clone along its principal axes (volume kept) until its principal dimensions have the
proportions of its smooth part (the sampled components without the residual).

* **v3** (the 3D default): v2's PCA and residual, with four descriptor genes sampled *jointly*
  with the scores: the equivalent diameter D and the proportions I / L, S / L of the principal
  dimensions (2D: D and S / L). One kernel sampler draws [scores, D, I / L, S / L]: balanced
  picks, Gaussian noise with ``pca_bandwidth``^2 times the genes' full covariance (correlations
  kept), antithetic (the second pick of a parent gets the negated noise of the first). Each
  developed clone is then mapped linearly along its principal axes (composed twice from the
  developed field) to the sampled proportions and diameter; the volume-preserving polishing keeps
  D. The roundness targets come from the same (1D) sampler. v3 samples what the mutation report
  measures (v2's smooth-part proportions are themselves biased, and its size is the mean of log R,
  not D); the volume/surface ratio stays a control. The errors of each model are measured in
  docs/morphology.md.
"""

from __future__ import annotations

import numpy as np

from ..geometry.levelset import LevelSet
from .dna import MorphologicalDNA
from .knobs import CloningKnobs
from .radial_levelset import _RadialSurface, radial_levelset
from .radial_mesh import RadialMesh
from .sampling import _balanced_picks, _kernel_bootstrap, _truncated_normal
from .surface import clear_cache, equivalent_diameter, principal_dimensions, principal_frame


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


def _stretched_field(values: np.ndarray, mesh: RadialMesh, T: np.ndarray, interpolation: str) -> np.ndarray:
    """Radius field, on the same mesh, of the star-shaped surface R(direction) mapped by the
    invertible linear map T (x -> T x): R'(d) = R(u) / |T^-1 d|, u = T^-1 d / |T^-1 d|."""
    d = mesh.directions()
    q = d @ np.linalg.inv(T).T
    nq = np.linalg.norm(q, axis=1)
    return _RadialSurface(mesh, values, interpolation).at_points(q) / nq


def _restore_proportions(
    embryo: LevelSet, values: np.ndarray, smooth: np.ndarray, mesh: RadialMesh, knobs: CloningKnobs
) -> tuple[LevelSet, np.ndarray]:
    """Stretch a developed clone (its radius field ``values``) along its principal axes so that
    its principal dimensions have the proportions of its smooth part (``smooth``: the sampled
    principal components without the residual); the volume-preserving stretch keeps the size.
    The per-point residual roughens the surface and biases the measured proportions (3D clones
    came out too elongated, docs/morphology.md); the smooth part's are unbiased. Returns (level set, field).
    """
    ls_s = radial_levelset(smooth, mesh, cells_across=knobs.cells_across, interpolation=knobs.interpolation)
    dims_s = principal_dimensions(ls_s)
    clear_cache(ls_s)
    _, axes = principal_frame(embryo)
    dims = principal_dimensions(embryo)
    c = dims_s / dims
    c = c / np.exp(np.mean(np.log(c)))
    if np.max(np.abs(c - 1.0)) < 1e-3:
        return embryo, values
    T = axes @ np.diag(c) @ axes.T
    v = _stretched_field(values, mesh, T, knobs.interpolation)
    clear_cache(embryo)
    return radial_levelset(v, mesh, cells_across=knobs.cells_across, interpolation=knobs.interpolation), v


_MATCH_STEPS = 2  # linear maps of model "v3"'s target matching (the first one is off by 2-4 %)
_MATCH_TOL = 5e-3  # relative mismatch below which the second map is skipped


def _match_targets(
    embryo: LevelSet, values: np.ndarray, target: np.ndarray, mesh: RadialMesh, knobs: CloningKnobs
) -> tuple[LevelSet, np.ndarray]:
    """Model "v3": map a developed clone (its radius field ``values``) linearly, along its principal
    axes, so that its principal dimensions have the sampled proportions and its equivalent
    diameter the sampled one (``target`` = [D, 1, I / L, S / L]). Returns (level set, field)."""
    ls, v, T_all = embryo, values, np.eye(len(target) - 1)
    for it in range(_MATCH_STEPS):
        _, axes = principal_frame(ls)
        dims = principal_dimensions(ls)
        c = target[1:] / (dims / dims[0])
        c = c / np.exp(np.mean(np.log(c)))  # volume kept by the stretch
        k = float(target[0]) / equivalent_diameter(ls)
        clear_cache(ls)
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
