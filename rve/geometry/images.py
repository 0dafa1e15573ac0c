"""Level sets of binary images (2D) and voxel volumes (3D): the half-voxel-corrected distance.

The raw corrected Euclidean distance transform has the pixel staircase; the default smoothing (a
Gaussian of 1.5 voxels, its curvature shrinkage compensated, then re-initialized) removes it. Its
accuracy on rasterized discs, spheres and small grains is measured in
``tests/rve/geometry/test_images.py`` and listed in docs/theory.md ("Level sets").
"""

from __future__ import annotations

import numpy as np
from scipy import ndimage

from .grid import _check_dtype, _int_at_least, _nonnegative, _positive
from .levelset import LevelSet
from .reinit import reinitialize

__all__ = ["from_image", "from_voxels"]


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


def from_image(
    mask, spacing=1.0, origin=None, smooth=1.5, *, margin=3, compensate_shrinkage=True, dtype=np.float64
):
    """Signed distance of a 2D binary image (True = grain); pixel [i, j] sits at
    ``origin + spacing * (i, j)`` (origin default 0).

    phi = (EDT outside - 1/2) outside, (1/2 - EDT inside) inside, times ``spacing``
    (``scipy.ndimage.distance_transform_edt``, exact Euclidean), so the zero level lies on the
    voxel faces; the mask is padded by ``margin`` empty voxels. ``smooth`` > 0: the staircase is
    smoothed by a Gaussian of that standard deviation (voxels) and re-initialized
    (:func:`reinitialize`), giving |grad phi| ~ 1; ``smooth=0`` returns the raw corrected EDT
    (| |grad phi| - 1 | up to 0.3 on slanted faces). Smoothing alone moves the surface inward
    by sigma^2 H (H: mean curvature; 2D: sigma^2 / (2 R)); ``compensate_shrinkage`` (default)
    subtracts sigma^2 / 2 times the Laplacian of the smoothed field first (second-order
    deconvolution), which keeps the volume of small grains (docs/theory.md, "Level sets").
    """
    return _from_mask(mask, 2, spacing, origin, smooth, margin, dtype, compensate_shrinkage, "a 2D image")


def from_voxels(
    mask, spacing=1.0, origin=None, smooth=1.5, *, margin=3, compensate_shrinkage=True, dtype=np.float64
):
    """Signed distance of a 3D binary volume (True = grain); voxel [i, j, k] sits at
    ``origin + spacing * (i, j, k)`` (origin default 0). Same construction and knobs as
    :func:`from_image`."""
    return _from_mask(mask, 3, spacing, origin, smooth, margin, dtype, compensate_shrinkage, "a 3D volume")
