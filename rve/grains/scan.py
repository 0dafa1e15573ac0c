"""The image pipeline of a CT scan, on synthetic data: touching grains -> grey-level scan -> labels.

* :func:`touching_cluster`, :func:`synthetic_scan`, :func:`segment_scan`: the image pipeline of
  a CT scan on synthetic data: grains translated into a cluster of touching grains, rendered as
  a grey-level image (partial volume, blur, noise), then thresholded and split by a watershed
  back into labels, which :func:`rve.grains.load_labels` turns into level sets.
"""

from __future__ import annotations

import numpy as np
from scipy import ndimage

from ..geometry.levelset import LevelSet
from .surface import centroid, surface
from .synthetic import _rng

__all__ = ["touching_cluster", "synthetic_scan", "segment_scan"]


def _check_grains(grains, name="grains") -> list[LevelSet]:
    gs = list(grains)
    if not gs or not all(isinstance(g, LevelSet) for g in gs):
        raise ValueError(f"{name}: allowed: a non-empty list of rve.levelset.LevelSet")
    if len({g.dim for g in gs}) != 1:
        raise ValueError(f"{name}: mixed dimensions {sorted({g.dim for g in gs})}; allowed: all 2D or all 3D")
    return gs


def _surface_points(ls: LevelSet) -> np.ndarray:
    return surface(ls).vertices


def _min_gap(points: np.ndarray, placed: list[LevelSet]) -> float:
    """Smallest phi of the placed grains at the points (their grids' OUTSIDE beyond them)."""
    return min(float(np.min(q.evaluate(points)[0])) for q in placed)


def touching_cluster(grains, *, gap: float = 0.0, seed=0) -> list[LevelSet]:
    """The grains translated into one cluster in which each touches one placed before it.

    Grain 0 stays where it is; each next grain approaches a randomly chosen placed grain along a
    random direction (seeded) and stops where the smallest distance from its surface to the
    placed grains is ``gap`` (bisection on the travel, to 1e-3 of the grid spacing). ``gap`` > 0
    leaves a thin void between neighbours that the blur of :func:`synthetic_scan` closes: grains
    that touch in the image while their true shapes are disjoint.
    """
    gs = _check_grains(grains)
    if not (np.isfinite(gap) and gap >= 0):
        raise ValueError(f"gap: {gap!r}; allowed: a finite value >= 0")
    rng = _rng(seed)
    placed = [gs[0]]
    cents = [centroid(gs[0])]
    for ls in gs[1:]:
        c0 = centroid(ls)
        pts0 = _surface_points(ls) - c0
        target = cents[int(rng.integers(len(placed)))]
        d = rng.normal(size=ls.dim)
        d /= np.linalg.norm(d)
        reach = max(
            float(np.max(np.linalg.norm(_surface_points(q) - cq, axis=1))) for q, cq in zip(placed, cents)
        ) + float(np.max(np.linalg.norm(pts0, axis=1)))
        hi = 2.0 * reach + float(np.max([np.linalg.norm(cq - target) for cq in cents]))
        lo = 0.0  # at the target centre: overlapping
        tol = 1e-3 * min(ls.spacing, min(q.spacing for q in placed))
        while hi - lo > tol:
            mid = 0.5 * (lo + hi)
            if _min_gap(target + mid * d + pts0, placed) < gap:
                lo = mid
            else:
                hi = mid
        shift = target + hi * d - c0
        placed.append(ls.translated(shift))
        cents.append(c0 + shift)
    return placed


def synthetic_scan(grains, spacing: float, *, blur: float = 1.0, noise: float = 0.0, seed=0, margin: int = 4):
    """A grey-level image (2D) / volume (3D) of the grains, as a scanner would record them.

    Each pixel (voxel) of size ``spacing`` gets the partial-volume value of the grains at its
    centre, ``clip(1/2 - phi / spacing, 0, 1)`` (1 inside, 0 in the void, linear across the
    surface), the image is blurred by a Gaussian of ``blur`` pixels (the scanner's point-spread
    function) and Gaussian noise of standard deviation ``noise`` (in units of the grain/void
    contrast) is added (seeded). The grid covers the grains plus ``margin`` pixels.

    Returns (image, truth, origin): truth labels each pixel with 1 + the index of the grain whose
    interior holds its centre (0: void); pixel [i, j(, k)] sits at ``origin + spacing * (i, j(, k))``.
    """
    gs = _check_grains(grains)
    h = float(spacing)
    if not (np.isfinite(h) and h > 0):
        raise ValueError(f"spacing: {spacing!r}; allowed: a finite value > 0")
    for name, v in (("blur", blur), ("noise", noise)):
        if not (np.isfinite(v) and v >= 0):
            raise ValueError(f"{name}: {v!r}; allowed: a finite value >= 0")
    if int(margin) != margin or margin < 0:
        raise ValueError(f"margin: {margin!r}; allowed: an integer >= 0")
    dim = gs[0].dim
    lo = np.min([g.origin for g in gs], axis=0)
    hi = np.max([g.origin + g.spacing * (np.array(g.shape) - 1) for g in gs], axis=0)
    origin = np.floor(lo / h) * h - margin * h
    n = np.ceil((hi - origin) / h).astype(int) + margin + 1
    axes = [origin[a] + h * np.arange(n[a]) for a in range(dim)]
    pts = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, dim)
    phi = np.stack([g.evaluate(pts)[0] for g in gs])
    k = np.argmin(phi, axis=0)
    best = phi[k, np.arange(len(k))]
    truth = np.where(best < 0, k + 1, 0).reshape(tuple(n)).astype(np.int32)
    image = np.clip(0.5 - best / h, 0.0, 1.0).reshape(tuple(n))
    if blur > 0:
        image = ndimage.gaussian_filter(image, blur, mode="nearest")
    if noise > 0:
        image = image + _rng(seed).normal(0.0, noise, image.shape)
    return image, truth, origin


def segment_scan(
    image,
    *,
    prefilter: float = 1.0,
    threshold: float | None = None,
    neck_ratio: float | None = 0.85,
    min_voxels: int = 8,
) -> np.ndarray:
    """Labels of the grains in a grey-level image / volume: the usual CT pipeline.

    1. a Gaussian of ``prefilter`` pixels against the noise;
    2. threshold (default Otsu's, ``skimage.filters.threshold_otsu``), holes filled;
    3. the Euclidean distance transform d of the solid; one marker per regional maximum of d
       unless a higher one is reached over a saddle above ``neck_ratio`` times its height
       (the h-maxima of log(1 + d) at depth -log(neck_ratio), by morphological reconstruction,
       ``skimage.morphology.reconstruction``: a relative depth, so that large and small grains
       are split alike);
    4. a watershed of -d from those markers inside the solid (``skimage.segmentation.watershed``):
       touching grains are split along their necks;
    5. labels smaller than ``min_voxels`` pixels dropped; labels renumbered 1..n.

    ``neck_ratio`` (default 0.85) is the knob of the separation: two touching grains are split
    where the half-width of the neck between them is below ``neck_ratio`` times the smaller one's
    inscribed radius; a grain whose own distance ridge dips below that is over-split (elongated,
    bent grains), a wide face-to-face contact is not split. ``neck_ratio=None``: no watershed, one
    label per connected component of the solid.
    """
    from skimage.filters import threshold_otsu
    from skimage.morphology import reconstruction
    from skimage.segmentation import watershed

    img = np.asarray(image, dtype=np.float64)
    if img.ndim not in (2, 3):
        raise ValueError(f"image: ndim {img.ndim}; allowed: 2 (image) or 3 (volume)")
    if not np.all(np.isfinite(img)):
        raise ValueError("image: contains NaN or inf; allowed: finite grey values")
    if isinstance(prefilter, bool) or not (np.isfinite(prefilter) and prefilter >= 0):
        raise ValueError(f"prefilter: {prefilter!r}; allowed: a finite value >= 0 (pixels)")
    if neck_ratio is not None and (isinstance(neck_ratio, bool) or not (0 < neck_ratio < 1)):
        raise ValueError(f"neck_ratio: {neck_ratio!r}; allowed: None or 0 < neck_ratio < 1")
    if int(min_voxels) != min_voxels or min_voxels < 1:
        raise ValueError(f"min_voxels: {min_voxels!r}; allowed: an integer >= 1")
    sm = ndimage.gaussian_filter(img, prefilter, mode="nearest") if prefilter > 0 else img
    t = threshold_otsu(sm) if threshold is None else float(threshold)
    solid = ndimage.binary_fill_holes(sm > t)
    if not solid.any():
        raise ValueError(
            f"threshold: {t:g} leaves no solid pixel; allowed: a value below the grains' grey level"
        )
    if neck_ratio is None:
        labels = ndimage.label(solid)[0]
    else:
        dist = ndimage.distance_transform_edt(solid)
        # the domes of log(1 + d) that stand h above the saddles to higher ones; one marker per
        # dome (its peaks of equal height are several separate pixels, joined by the dome)
        f = np.log1p(dist)
        h = -np.log(neck_ratio)
        rec = reconstruction(f - h, f, method="dilation")
        caps, _ = ndimage.label(f - rec > 1e-9 * h, structure=np.ones((3,) * img.ndim))
        top = ndimage.maximum(f - rec, caps, np.arange(1, caps.max() + 1))
        lut = np.zeros(caps.max() + 1, dtype=np.int32)
        lut[1:][np.asarray(top) >= h * (1 - 1e-9)] = 1
        markers, _ = ndimage.label(lut[caps] > 0, structure=np.ones((3,) * img.ndim))
        labels = watershed(-dist, markers, mask=solid)
    sizes = np.bincount(labels.ravel())
    keep = np.flatnonzero(sizes >= min_voxels)
    keep = keep[keep > 0]
    lut = np.zeros(len(sizes), dtype=np.int32)
    lut[keep] = np.arange(1, len(keep) + 1)
    return lut[labels]
