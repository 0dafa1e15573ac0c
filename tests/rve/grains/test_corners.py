"""Corners and roundness (rve.grains.corners, after Cho et al. 2006) on shapes of known corner radii."""

from __future__ import annotations

import numpy as np
import pytest

from rve import grains as G
from rve.geometry import convex_levelset

from known_shapes import rounded_box


@pytest.mark.parametrize("r,smoothing", [(0.15, 0.0), (0.3, None), (0.5, None)])
def test_rounded_square_roundness_is_r_over_rin(r, smoothing):
    """Exact level set, 40 cells across r_in. The default smoothing (0.15 r_in) resolves corners
    of radius >= 2 sigma; a sharper corner needs a smaller one (smoothing 0: one grid spacing)."""
    ls = rounded_box([1.0, 1.0], r, 0.025)
    c = G.corners(ls, smoothing=smoothing)
    assert c.count == 4
    np.testing.assert_allclose(c.radii, r, rtol=0.05)
    assert G.inscribed_radius(ls) == pytest.approx(1.0, abs=3e-3)
    assert G.roundness(ls, smoothing=smoothing) == pytest.approx(r, rel=0.05)


def test_sharp_corners_read_about_sigma():
    """The resolution limit of the default: a corner of radius 0.1 r_in, sharper than sigma =
    0.15 r_in, reads larger (between r and 2 sigma), and the reading falls with the smoothing."""
    ls = rounded_box([1.0, 1.0], 0.1, 0.0125)
    r_default = G.roundness(ls)
    r_fine = G.roundness(ls, smoothing=0.0)
    assert 0.1 < r_default < 0.3
    assert r_fine == pytest.approx(0.1, rel=0.05)


@pytest.mark.parametrize("r", [0.8, 0.9])
def test_blunt_corners_are_still_corners(r):
    """Near the disc (r -> r_in) the corners are still found and measured: a square corner of
    radius r turns pi/2 (1 - r / r_in) beyond the inscribed circle, 0.16 rad at r = 0.9, above
    min_excess (0.05); from r = 0.97 (0.047 rad) the square reads as round (R = 1)."""
    ls = rounded_box([1.0, 1.0], r, 0.025)
    c = G.corners(ls)
    assert c.count == 4
    assert G.roundness(ls) == pytest.approx(r, abs=0.01)
    assert G.roundness(rounded_box([1.0, 1.0], 0.98, 0.025)) == 1.0
    # sphericity = 1 / (sqrt(2)(1 - r) + r)
    assert G.sphericity(ls) == pytest.approx(1.0 / (np.sqrt(2) * (1 - r) + r), abs=3e-3)


def test_rounded_rectangle_roundness():
    ls = rounded_box([1.0, 0.5], 0.2, 0.0125)  # r_in = 0.5: 40 cells; corner radius 0.4 r_in
    assert G.roundness(ls) == pytest.approx(0.4, rel=0.05)
    assert G.aspect_ratio(ls) == pytest.approx(0.5, abs=3e-3)


@pytest.mark.parametrize("half,r,expected", [([1.0, 1.0, 1.0], 0.3, 0.3), ([1.0, 0.7, 0.5], 0.2, 0.4)])
def test_rounded_box_3d_roundness(half, r, expected):
    """Exact level sets with 4 cells across the corner radius: no smoothing (the default, 0.15
    r_in, is for images and blurs corners of 0.3 r_in, see docs/morphology.md)."""
    ls = rounded_box(half, r, 0.075 if half[2] == 1.0 else 0.05)
    assert G.roundness(ls, smoothing=0.0) == pytest.approx(expected, rel=0.08)
    assert G.inscribed_radius(ls) == pytest.approx(half[2], rel=0.01)


def test_corner_detection_on_rounded_polygon():
    verts = np.array([[0.0, 0.0], [2.0, 0.1], [2.3, 1.2], [0.9, 2.0], [-0.4, 1.1]])
    rc = 0.2
    ls = convex_levelset(verts, rc, spacing=0.02)
    c = G.corners(ls, smoothing=0.0)  # exact level set, corner radius 0.2 of r_in ~ 1
    assert c.count == len(verts)
    np.testing.assert_allclose(c.radii, rc, rtol=0.08)
    # each corner lies on the arc of radius rc around one polygon vertex
    dist = np.linalg.norm(c.points[:, None, :] - verts[None, :, :], axis=-1)
    assert sorted(np.argmin(dist, axis=1).tolist()) == list(range(len(verts)))
    np.testing.assert_allclose(dist.min(axis=1), rc, atol=0.03)
