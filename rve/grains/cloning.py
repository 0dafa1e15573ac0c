"""Geometric stochastic cloning of grains (thesis Chapter 4): clones that inherit the parents' statistics.

From a set of parent level sets, new grains ("clones") are generated that inherit the parents'
morphological statistics (their DNA, :mod:`rve.grains.dna`) without copying any parent.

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

Method ``"pca"`` (:mod:`rve.grains.pca`) samples whole radius fields jointly instead. The finer
default mesh in 3D (48 x (24 + poles)) lets its development resolve corners. Its roundness
matching is the thesis' sorted assignment, with two changes: each polishing round restores the
volume (a constant shift of the signed distance, ``delta = (V0 - V) / A``: volume-preserving
curvature flow), and the last round is refined by bisection between the last two states, keeping
the one closest to the target. Its roundness targets are drawn by smoothed bootstrap instead of
from a histogram.

The seven knobs of Sec. 4.4 are the fields of :class:`CloningKnobs` (with ``max_rounds``,
``interpolation``, ``pca_model``, ``pca_variance``, ``pca_bandwidth`` and ``dtype`` as further,
non-thesis, settings).
Everything is seeded by a ``numpy.random.Generator`` and deterministic.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from .corners import roundness
from .descriptors import Descriptors, describe
from .dna import MorphologicalDNA, _ellipsoid_radius, extract_dna
from .knobs import METHODS, CloningKnobs
from .pca import _develop_pca, _match_targets, _restore_proportions
from .polish import _resample, polish
from .radial_levelset import radial_levelset
from .radial_mesh import RadialMesh
from .sampling import _kernel_bootstrap, _sample_histogram, _sample_smooth_bootstrap, _truncated_normal
from .surface import centroid, clear_cache

__all__ = ["CloneSet", "clone"]

_EMBRYO_BYTES = 512 * 2**20  # embryos kept between development and polishing; beyond, rebuilt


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
        return {
            "method": self.method,
            "knobs": self.knobs.to_dict(),
            "seed": self.seed,
            "mesh": self.mesh.name,
        }

    @property
    def elongation(self) -> np.ndarray:
        """(n,) elongation L / S of each clone (1 / aspect ratio; 1 = isometric)."""
        return np.array([1.0 / d.aspect_ratio for d in self.descriptors])

    def subset(self, indices) -> CloneSet:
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
        dna = extract_dna(
            items, mesh=mesh, n_points=knobs.roundness_points, smoothing=knobs.roundness_smoothing
        )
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
        targets = np.clip(
            _kernel_bootstrap(dna.roundness[:, None], n, knobs.pca_bandwidth, rng)[:, 0], 0.0, 1.0
        )
    else:
        targets = np.clip(_sample_smooth_bootstrap(dna.roundness, n, rng, balanced=model == "v2"), 0.0, 1.0)

    it = range(n)
    if progress:
        from tqdm import tqdm

        it = tqdm(it, desc="embryos")

    def embryo(i):
        return radial_levelset(
            fields_[i], dna.mesh, cells_across=knobs.cells_across, interpolation=knobs.interpolation
        )

    embryos, r_emb, kept = [], np.empty(n), 0
    for i in it:
        e = embryo(i)
        if smooth is not None:
            e, fields_[i] = _restore_proportions(e, fields_[i], smooth[i], dna.mesh, knobs)
        elif gene_targets is not None:
            e, fields_[i] = _match_targets(e, fields_[i], gene_targets[i], dna.mesh, knobs)
        r_emb[i] = roundness(e, n_points=knobs.roundness_points, smoothing=knobs.roundness_smoothing)
        kept += e.phi.nbytes
        embryos.append(e if kept <= _EMBRYO_BYTES else None)  # beyond the budget: rebuilt later
        clear_cache(e)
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
            e,
            assigned[i],
            attack=knobs.attack,
            iterations=knobs.polish_iterations,
            max_rounds=knobs.max_rounds,
            n_points=knobs.roundness_points,
            smoothing=knobs.roundness_smoothing,
            preserve_volume=pv,
            refine=pv,
        )
        ls = res.levelset
        rounds[i] = res.rounds
        if knobs.output_cells is not None:
            ls = _resample(ls, knobs.output_cells)
        ls = ls.translated(-centroid(ls))
        if knobs.dtype == "float32":
            ls = ls.astype(np.float32)
        lsets.append(ls)
        descs.append(
            describe(ls, mesh=dna.mesh, n_points=knobs.roundness_points, smoothing=knobs.roundness_smoothing)
        )
        clear_cache(ls)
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
