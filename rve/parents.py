"""Parent grains: real segmented grains from images, synthetic parents, and chart shapes.

Three sources of grain level sets for the morphology studies (thesis Ch. 3) and the cloning
algorithm (Ch. 4):

* :func:`load_labels` / :func:`read_labels`: one :class:`~rve.levelset.LevelSet` per label of a
  segmented 2D image or 3D voxel volume (``.npy``, ``.npz``, ``.tif``/``.tiff``). The signed
  distance comes from two Euclidean distance transforms with the half-voxel correction (the
  surface sits half-way between an inside and an outside voxel centre), optionally smoothed.
* :func:`synthetic_parents`: **synthetic** stand-ins for real grains (angular fragments), built in
  a way that shares nothing with the cloning model of :mod:`rve.cloning` (which works on radial
  fields): the convex hull of a few random points, randomly elongated and flattened, randomly
  rotated, then rounded by a Minkowski offset (``phi = d(x, hull) - r``, exact), with a
  log-normal size. They are for tests and examples; they are not real grains.
* :func:`touching_cluster`, :func:`synthetic_scan`, :func:`segment_scan`: the image pipeline of
  a CT scan on synthetic data: grains translated into a cluster of touching grains, rendered as
  a grey-level image (partial volume, blur, noise), then thresholded and split by a watershed
  back into labels, which :func:`load_labels` turns into level sets.
* :func:`chart_shape`: a 2D shape of prescribed sphericity and roundness (for the thesis'
  sphericity-roundness chart, Fig. 3.6): a stretched regular polygon rounded by a Minkowski
  offset. For a convex core with inscribed radius r_i0 and circumscribed radius r_c0 rounded by
  r_c, ``r_in = r_i0 + r_c``, ``r_cir = r_c0 + r_c`` and every corner has radius r_c, so
  ``R = r_c / (r_i0 + r_c)`` and ``S = (r_i0 + r_c) / (r_c0 + r_c)``: the core needs sphericity
  ``s0 = S (1 - R) / (1 - S R)``, found by stretching.

Signed distance to a convex polytope (:func:`convex_sdf`, exact, numba): the largest facet-plane
distance inside, the distance to the nearest hull facet outside. Its Minkowski rounding by r is
exactly ``convex_sdf - r``.
"""

from __future__ import annotations

import os

import numba as nb
import numpy as np
from scipy import ndimage, optimize
from scipy.spatial import ConvexHull
from scipy.spatial.transform import Rotation

from rve.geometry.convex import convex_levelset, convex_sdf  # noqa: F401
from rve.levelset import LevelSet

__all__ = [
    "convex_sdf",
    "convex_levelset",
    "chart_shape",
    "synthetic_parents",
    "read_labels",
    "mask_to_levelset",
    "load_labels",
    "touching_cluster",
    "synthetic_scan",
    "segment_scan",
]


# ----------------------------------------------------------------------------------------------
# shapes of prescribed sphericity and roundness (2D chart)
# ----------------------------------------------------------------------------------------------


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
    from rve.morphology import min_enclosing_ball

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
        stretch = 1.0 if abs(_core_sphericity(n, 1.0) - s0) < 1e-12 else optimize.brentq(
            lambda lam: _core_sphericity(n, lam) - s0, lo, hi, xtol=1e-12
        )
        core = _core_polygon(n, stretch)
        from rve.morphology import min_enclosing_ball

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


# ----------------------------------------------------------------------------------------------
# real grains from labelled images / voxel volumes
# ----------------------------------------------------------------------------------------------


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
            raise ValueError(f"path: {p!r}: dtype {arr.dtype} with non-integer values; allowed: integer labels")
        arr = arr.astype(np.int64)
    return arr


def _own_mask_to_phi(mask: np.ndarray, spacing: float, smooth: float) -> np.ndarray:
    inside = mask.astype(bool)
    d_out = ndimage.distance_transform_edt(~inside)  # outside voxels: distance to nearest inside
    d_in = ndimage.distance_transform_edt(inside)  # inside voxels: distance to nearest outside
    phi = np.where(inside, -(d_in - 0.5), d_out - 0.5) * spacing
    if smooth > 0:
        phi = ndimage.gaussian_filter(phi, smooth, mode="nearest")
    return phi


def mask_to_levelset(mask, spacing: float = 1.0, *, origin=None, margin: int = 3, smooth: float = 1.0) -> LevelSet:
    """LevelSet of a binary mask (2D or 3D): EDT signed distance with the half-voxel correction.

    ``phi = (EDT_outside - 1/2)`` outside and ``(1/2 - EDT_inside)`` inside, times ``spacing``,
    so the zero level lies on the voxel faces. The mask is padded by ``margin`` empty voxels;
    voxel (i, j(, k)) of the mask sits at ``origin + spacing * (i, j(, k))`` (origin default 0).
    ``smooth``: Gaussian width in voxels that softens the staircase before curvature
    measurements (0: the raw corrected EDT).
    Uses :func:`rve.shapes.from_image` / :func:`rve.shapes.from_voxels` (same conventions; they
    re-initialize after smoothing) when that module provides them, else the implementation here
    (Gaussian-smoothed EDT, not re-initialized).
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
    try:  # the project's image pipeline, when present (looked up at call time)
        from rve import shapes as _shapes

        fn = _shapes.from_image if m.ndim == 2 else _shapes.from_voxels
    except (ImportError, AttributeError):
        fn = None
    if fn is not None:
        return fn(m, g, o, sm, margin=int(margin))
    padded = np.pad(m, int(margin))
    phi = _own_mask_to_phi(padded, g, sm)
    return LevelSet(phi, o - margin * g, g)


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


# ----------------------------------------------------------------------------------------------
# the image pipeline on synthetic data: touching grains -> grey-level scan -> labels
# ----------------------------------------------------------------------------------------------


def _check_grains(grains, name="grains") -> list[LevelSet]:
    gs = list(grains)
    if not gs or not all(isinstance(g, LevelSet) for g in gs):
        raise ValueError(f"{name}: allowed: a non-empty list of rve.levelset.LevelSet")
    if len({g.dim for g in gs}) != 1:
        raise ValueError(f"{name}: mixed dimensions {sorted({g.dim for g in gs})}; allowed: all 2D or all 3D")
    return gs


def _surface_points(ls: LevelSet) -> np.ndarray:
    from rve.morphology import surface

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
    from rve.morphology import centroid

    placed = [gs[0]]
    cents = [centroid(gs[0])]
    for ls in gs[1:]:
        c0 = centroid(ls)
        pts0 = _surface_points(ls) - c0
        target = cents[int(rng.integers(len(placed)))]
        d = rng.normal(size=ls.dim)
        d /= np.linalg.norm(d)
        reach = max(float(np.max(np.linalg.norm(_surface_points(q) - cq, axis=1)))
                    for q, cq in zip(placed, cents)) + float(np.max(np.linalg.norm(pts0, axis=1)))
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


def synthetic_scan(grains, spacing: float, *, blur: float = 1.0, noise: float = 0.0, seed=0,
                   margin: int = 4):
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


def segment_scan(image, *, prefilter: float = 1.0, threshold: float | None = None,
                 neck_ratio: float | None = 0.85, min_voxels: int = 8) -> np.ndarray:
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
        raise ValueError(f"threshold: {t:g} leaves no solid pixel; allowed: a value below the grains' grey level")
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
