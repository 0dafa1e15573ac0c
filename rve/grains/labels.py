"""Real grains: one level set per label of a segmented 2D image or 3D voxel volume.

* :func:`load_labels` / :func:`read_labels`: one :class:`~rve.geometry.LevelSet` per label of a
  segmented 2D image or 3D voxel volume (``.npy``, ``.npz``, ``.tif``/``.tiff``). The signed
  distance comes from two Euclidean distance transforms with the half-voxel correction (the
  surface sits half-way between an inside and an outside voxel centre), optionally smoothed.
"""

from __future__ import annotations

import os

import numpy as np
from scipy import ndimage

from ..geometry.images import from_image, from_voxels
from ..geometry.levelset import LevelSet

__all__ = ["read_labels", "mask_to_levelset", "load_labels"]


def read_labels(path, *, key: str | None = None) -> np.ndarray:
    """A labelled 2D image or 3D volume from .npy, .npz (``key`` or the only/first array) or
    .tif/.tiff (tifffile if installed, else scikit-image's reader)."""
    p = os.fspath(path)
    ext = os.path.splitext(p)[1].lower()
    if not os.path.exists(p):
        raise ValueError(f"path: {p!r} does not exist")
    if ext == ".npy":
        arr = np.load(p, allow_pickle=False)
    elif ext == ".npz":
        with np.load(p, allow_pickle=False) as z:
            names = list(z.keys())
            if key is None:
                if not names:
                    raise ValueError(f"path: {p!r} holds no array")
                key = names[0]
            if key not in names:
                raise ValueError(f"key: {key!r} not in {p!r}; allowed: {names}")
            arr = z[key]
    elif ext in (".tif", ".tiff"):
        try:
            import tifffile

            arr = tifffile.imread(p)
        except ImportError:
            try:
                from skimage import io

                arr = io.imread(p)
            except Exception as exc:  # pragma: no cover - depends on the installed plugins
                raise ValueError(
                    f"path: {p!r}: TIFF needs the 'tifffile' package (pip install tifffile) "
                    f"or a scikit-image TIFF plugin ({exc})"
                ) from exc
    else:
        raise ValueError(f"path: {p!r}: extension {ext!r}; allowed: .npy, .npz, .tif, .tiff")
    arr = np.asarray(arr)
    if arr.ndim not in (2, 3):
        raise ValueError(f"path: {p!r}: array ndim {arr.ndim}; allowed: 2 (image) or 3 (volume)")
    if not (np.issubdtype(arr.dtype, np.integer) or arr.dtype == bool):
        if not np.all(arr == np.round(arr)):
            raise ValueError(
                f"path: {p!r}: dtype {arr.dtype} with non-integer values; allowed: integer labels"
            )
        arr = arr.astype(np.int64)
    return arr


def mask_to_levelset(
    mask, spacing: float = 1.0, *, origin=None, margin: int = 3, smooth: float = 1.0
) -> LevelSet:
    """LevelSet of a binary mask (2D or 3D): EDT signed distance with the half-voxel correction.

    ``phi = (EDT_outside - 1/2)`` outside and ``(1/2 - EDT_inside)`` inside, times ``spacing``,
    so the zero level lies on the voxel faces. The mask is padded by ``margin`` empty voxels;
    voxel (i, j(, k)) of the mask sits at ``origin + spacing * (i, j(, k))`` (origin default 0).
    ``smooth``: Gaussian width in voxels that softens the staircase before curvature
    measurements (0: the raw corrected EDT).
    Built by :func:`rve.geometry.from_image` / :func:`rve.geometry.from_voxels` (they
    re-initialize after smoothing).
    """
    m = np.asarray(mask).astype(bool)
    if m.ndim not in (2, 3):
        raise ValueError(f"mask: ndim {m.ndim}; allowed: 2 or 3")
    if not m.any():
        raise ValueError("mask: empty (no True voxel)")
    g = float(spacing)
    if not (np.isfinite(g) and g > 0):
        raise ValueError(f"spacing: {spacing!r}; allowed: a finite value > 0")
    if int(margin) != margin or margin < 1:
        raise ValueError(f"margin: {margin!r}; allowed: an integer >= 1")
    sm = float(smooth)
    if not (np.isfinite(sm) and sm >= 0):
        raise ValueError(f"smooth: {smooth!r}; allowed: a finite value >= 0 (voxels)")
    o = np.zeros(m.ndim) if origin is None else np.asarray(origin, dtype=np.float64)
    fn = from_image if m.ndim == 2 else from_voxels
    return fn(m, g, o, sm, margin=int(margin))


def load_labels(
    source,
    spacing: float = 1.0,
    *,
    labels=None,
    key: str | None = None,
    background: int = 0,
    min_voxels: int = 8,
    margin: int = 3,
    smooth: float = 1.0,
) -> dict[int, LevelSet]:
    """One LevelSet per label of a segmented image/volume (array or path, see :func:`read_labels`).

    Each grain is cropped to its bounding box plus ``margin`` voxels; its grid keeps the image
    coordinates (voxel (i, j, k) of the image at ``spacing * (i, j, k)``). Labels with fewer than
    ``min_voxels`` voxels are skipped. Returns {label: LevelSet} in increasing label order.
    """
    arr = read_labels(source, key=key) if isinstance(source, (str, os.PathLike)) else np.asarray(source)
    if arr.ndim not in (2, 3):
        raise ValueError(f"source: ndim {arr.ndim}; allowed: 2 (image) or 3 (volume)")
    if not (np.issubdtype(arr.dtype, np.integer) or arr.dtype == bool):
        raise ValueError(f"source: dtype {arr.dtype}; allowed: integer labels")
    arr = arr.astype(np.int64)
    if int(min_voxels) != min_voxels or min_voxels < 1:
        raise ValueError(f"min_voxels: {min_voxels!r}; allowed: an integer >= 1")
    present = np.unique(arr)
    present = present[present != background]
    if labels is None:
        want = present
    else:
        want = np.asarray(list(labels), dtype=np.int64)
        missing = set(want.tolist()) - set(present.tolist())
        if missing:
            raise ValueError(f"labels: {sorted(missing)} not in the image; present: {present.tolist()[:20]}")
    out: dict[int, LevelSet] = {}
    relab = np.zeros(arr.shape, dtype=np.int64)
    # find_objects needs 1..n labels
    idx = {int(v): i + 1 for i, v in enumerate(want)}
    sel = np.isin(arr, want)
    relab[sel] = np.vectorize(idx.get, otypes=[np.int64])(arr[sel]) if sel.any() else 0
    boxes = ndimage.find_objects(relab)
    for lab, box in zip(want, boxes):
        if box is None:
            continue
        crop = relab[box] == idx[int(lab)]
        if crop.sum() < min_voxels:
            continue
        origin = np.array([s.start for s in box], dtype=np.float64) * spacing
        out[int(lab)] = mask_to_levelset(crop, spacing, origin=origin, margin=margin, smooth=smooth)
    return out
