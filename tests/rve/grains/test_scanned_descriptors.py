"""Descriptors on rasterized and noisy grains of known shape (issue 16, "morphology that survives
real images"), at several resolutions, against the analytic values.

Each grain is scanned as :func:`rve.grains.synthetic_scan` renders it (partial volume, then
either thresholded at 1/2, "binary", or blurred by 1 px, given Gaussian noise of 0.2 of the
contrast and segmented by Otsu's threshold after a 1 px prefilter, "noisy") and turned back into
a level set by :func:`rve.grains.load_labels`, as a user's CT grains are.

Tolerances, in grid spacings g of the scan over the inscribed radius r_in:

* sphericity: the inscribed radius sits on the innermost steps of the staircase and the
  circumscribed one on the outermost, each up to about half a cell off, and noise moves the
  boundary by up to about half a cell more: |S - S_true| <= S (1 + 1) g / r_in for binary scans,
  S (1.5 + 1) g / r_in for noisy ones (measured: 0.85 and 1.3 cells on the disc,
  benchmarks/bench_morphology_noise.py);
* roundness: corner radii measured to within 3 cells: |R - R_exact| <= 3 g / r_in, where R_exact
  is the same definition on the exact level set (the smoothing's own bias, asserted separately
  against the analytic value), and the number of corners exact;
* a disc and a sphere have no corner (R = 1) at every resolution tested: from r_in = 30 px
  (binary) and 60 px (noisy) in 2D, 20 voxels in 3D; below that, false corners appear
  (docs/morphology.md gives the numbers).
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from rve import geometry
from rve import grains as G

CONDITIONS = {
    "binary": dict(blur=0.0, noise=0.0, prefilter=0.0, threshold=0.5),
    "noisy": dict(blur=1.0, noise=0.2, prefilter=1.0, threshold=None),
}
S_CELLS = {"binary": 2.0, "noisy": 2.5}


def scanned(ls, h, cond, seed):
    """The level set of ``ls`` as segmented from a scan of pixel size h."""
    c = CONDITIONS[cond]
    img, _, _ = G.synthetic_scan([ls], h, blur=c["blur"], noise=c["noise"], seed=seed)
    lab = G.segment_scan(img, prefilter=c["prefilter"], threshold=c["threshold"], neck_ratio=None)
    if lab.max() > 1:  # specks of noise: the grain is the largest component
        lab = np.where(lab == 1 + np.argmax(np.bincount(lab.ravel())[1:]), 1, 0)
    return G.load_labels(lab, spacing=h)[1]


def _rot(t):
    return np.array([[np.cos(t), -np.sin(t)], [np.sin(t), np.cos(t)]])


def rounded_polygon(n_sides, rc, t):
    """Regular n-gon rounded by rc, inscribed radius 1 (every corner has radius rc): exact SDF
    (the builder's grid spacing is set by the caller through ``spacing``)."""
    a = 2 * np.pi * np.arange(n_sides) / n_sides + np.pi / n_sides
    v = (1.0 - rc) / np.cos(np.pi / n_sides) * np.column_stack([np.cos(a), np.sin(a)])
    return v @ _rot(t).T, rc


@pytest.mark.parametrize(
    "cond,px", [("binary", 30), ("binary", 60), ("binary", 120), ("noisy", 60), ("noisy", 120)]
)
def test_disc_has_no_corner_at_every_resolution(cond, px):
    h = 1.0 / px
    for seed in range(3):
        shift = np.random.default_rng(seed).uniform(0, h, 2)
        d = G.describe(scanned(geometry.disc(1.0, spacing=h / 2).translated(shift), h, cond, seed))
        assert d.n_corners == 0 and d.roundness == 1.0, (seed, d.n_corners, d.roundness)
        assert d.sphericity == pytest.approx(1.0, abs=S_CELLS[cond] * h / d.inscribed_radius)
        assert d.equivalent_diameter == pytest.approx(2.0, rel=0.5 * h)  # area to a cell per pixel of radius


@pytest.mark.parametrize("n_sides,rc", [(4, 0.4), (4, 0.7), (6, 0.4)])
def test_rounded_polygons_keep_roundness_and_sphericity(n_sides, rc):
    """R = rc / r_in and S = 1 / (circumradius) analytically; r_c >= 2 sigma, so the default
    smoothing's own bias is small (asserted on the exact level set)."""
    v0, _ = rounded_polygon(n_sides, rc, 0.0)
    s_true = 1.0 / (np.linalg.norm(v0[0]) + rc)
    exact = G.describe(geometry.convex_levelset(v0, rc, spacing=1.0 / 240))
    assert exact.roundness == pytest.approx(rc, abs=0.01)
    assert exact.sphericity == pytest.approx(s_true, abs=2e-3)
    for px in (30, 60):
        h = 1.0 / px
        for cond in CONDITIONS:
            for seed in range(2):
                rng = np.random.default_rng(100 * seed + px)
                v, _ = rounded_polygon(n_sides, rc, rng.uniform(0, 2 * np.pi))
                ls = geometry.convex_levelset(v, rc, spacing=h / 2).translated(rng.uniform(0, h, 2))
                d = G.describe(scanned(ls, h, cond, seed))
                where = (px, cond, seed)
                assert d.n_corners == n_sides, where
                assert d.roundness == pytest.approx(exact.roundness, abs=3 * h / d.inscribed_radius), where
                assert d.sphericity == pytest.approx(s_true, abs=S_CELLS[cond] * s_true * h), where


def test_ellipse_sphericity_aspect_ratio_and_roundness():
    """Ellipse a = 1 / 0.6, b = 1: S = b / a = aspect ratio; two corners at the ends of the long
    axis, whose roundness (no closed form) is the definition's value on the exact level set."""
    a = 1.0 / 0.6
    exact = G.describe(geometry.ellipse(a, 1.0, spacing=1.0 / 240))
    assert exact.sphericity == pytest.approx(0.6, abs=2e-3) and exact.n_corners == 2
    for px in (60, 120):
        h = 1.0 / px
        for cond in CONDITIONS:
            ls = geometry.ellipse(a, 1.0, spacing=h / 2).translated([0.3 * h, 0.7 * h])
            d = G.describe(scanned(ls, h, cond, px))
            assert d.n_corners == 2, (px, cond)
            assert d.roundness == pytest.approx(exact.roundness, abs=3 * h / d.inscribed_radius), (px, cond)
            assert d.sphericity == pytest.approx(0.6, abs=S_CELLS[cond] * 0.6 * h), (px, cond)
            assert d.aspect_ratio == pytest.approx(0.6, abs=S_CELLS[cond] * 0.6 * h), (px, cond)


@pytest.mark.parametrize("cond", list(CONDITIONS))
def test_sphere_and_rounded_box_3d(cond):
    """3D at r_in = 20 voxels: the sphere has no corner; a box (1.6, 1.3, 1) with every edge
    rounded by 0.5 has R = 0.5 (the exact level set with the default smoothing reads 0.54, the
    definition's bias at r_c = 3.3 sigma) and S = 1 / (|(1.1, 0.8, 0.5)| + 0.5)."""
    h = 1.0 / 20
    d = G.describe(
        scanned(geometry.sphere(1.0, spacing=h / 2).translated([0.3 * h, 0.1 * h, 0.6 * h]), h, cond, 7)
    )
    assert d.n_corners == 0 and d.roundness == 1.0
    assert d.sphericity == pytest.approx(1.0, abs=S_CELLS[cond] * h)
    box = np.array([[x, y, z] for x in (-1.1, 1.1) for y in (-0.8, 0.8) for z in (-0.5, 0.5)])
    rot = Rotation.from_euler("xyz", [0.3, 0.5, 0.2]).as_matrix()
    s_true = 1.0 / (np.linalg.norm([1.1, 0.8, 0.5]) + 0.5)
    exact = G.describe(geometry.convex_levelset(box @ rot.T, 0.5, spacing=1.0 / 30))
    assert exact.roundness == pytest.approx(0.5, abs=0.05)
    d = G.describe(scanned(geometry.convex_levelset(box @ rot.T, 0.5, spacing=h / 2), h, cond, 8))
    assert d.n_corners == 1  # the rounded edges and vertices form one connected corner surface
    assert d.roundness == pytest.approx(exact.roundness, abs=3 * h / d.inscribed_radius)
    assert d.sphericity == pytest.approx(s_true, abs=S_CELLS[cond] * s_true * h)


def test_smoothing_knob_is_what_removes_the_pixel_corners():
    """The failure of issue 16: a rasterized disc of radius 80 px read R = 0.075 with 76 corners
    at the old one-cell smoothing; the grain-size-tied default reads none."""
    h = 1.0 / 80
    ls = scanned(geometry.disc(1.0, spacing=h / 2), h, "binary", 0)
    assert G.corners(ls, smoothing=0.0).count > 10
    assert G.corners(ls).count == 0
