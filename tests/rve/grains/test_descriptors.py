"""Descriptors (rve.grains: surface, radii, descriptors) on shapes with known values (thesis Eq. 3.1)."""

from __future__ import annotations

import numpy as np
import pytest

from rve import grains as G
from rve.geometry import LevelSet
from rve.grains import chart_shape

from known_shapes import ball, ellipse, ellipsoid_implicit, rounded_box


def assert_roundness_measures_one(ls, atol):
    """R = 1 of a disc / sphere as a measurement, not the no-corner convention: the detector at
    its most sensitive (tolerance 0, min_excess 0) takes the discretization noise for corners,
    and the radii it fits to them are r_in, so R reads 1 (measured: 0.9987 for the disc at 20
    cells across r_in, 0.9994 for the sphere at 10); a curvature or circle fit off by a factor
    would read R far from 1 here."""
    c = G.corners(ls, tolerance=0.0, min_excess=0.0)
    assert c.count > 0 and len(c.radii) > 0
    np.testing.assert_allclose(c.radii / c.r_in, 1.0, atol=atol)
    assert G.roundness(ls, tolerance=0.0, min_excess=0.0) == pytest.approx(1.0, abs=atol)


def test_disc_known_values():
    ls = ball(1.0, 0.05)
    d = G.describe(ls)
    assert d.sphericity == pytest.approx(1.0, abs=2e-3)
    # measured: the local radius of curvature is r_in everywhere on the contour (a disc is one
    # "corner" of radius r_in, Wadell's reading), so no stretch is sharper and R = 1
    c = G.corners(ls)
    assert c.min_radius / c.r_in == pytest.approx(1.0, abs=2e-3)
    assert d.n_corners == 0 and d.roundness == 1.0  # the default detector finds no corner
    assert_roundness_measures_one(ls, atol=3e-3)
    assert d.regularity == pytest.approx(1.0, abs=1e-3)
    assert d.aspect_ratio == pytest.approx(1.0, abs=2e-3)
    assert d.volume == pytest.approx(np.pi, rel=2e-3)
    assert d.surface_area == pytest.approx(2 * np.pi, rel=2e-3)
    assert d.equivalent_diameter == pytest.approx(2.0, rel=1e-3)
    assert d.volume_surface_ratio == pytest.approx(0.5, rel=3e-3)
    np.testing.assert_allclose(d.radius_field, 1.0, atol=2e-3)
    np.testing.assert_allclose(d.centroid, 0.0, atol=1e-6)


def test_sphere_known_values():
    ls = ball(1.0, 0.1, dim=3)
    d = G.describe(ls)
    assert d.sphericity == pytest.approx(1.0, abs=5e-3)
    c = G.corners(ls)  # measured: the largest principal curvature is 1 / r_in everywhere
    assert c.min_radius / c.r_in == pytest.approx(1.0, abs=5e-3)
    assert d.n_corners == 0 and d.roundness == 1.0
    assert_roundness_measures_one(ls, atol=5e-3)
    assert d.volume == pytest.approx(4 / 3 * np.pi, rel=1e-2)
    assert d.surface_area == pytest.approx(4 * np.pi, rel=1e-2)
    assert d.radius_field.shape == (G.RadialMesh.thesis().size,) == (130,)
    np.testing.assert_allclose(d.radius_field, 1.0, atol=5e-3)


@pytest.mark.parametrize("b", [0.4, 0.7])
def test_ellipse_sphericity_is_b_over_a(b):
    d = G.describe(ellipse(1.0, b, 0.025))
    assert d.sphericity == pytest.approx(b, abs=4e-3)  # r_in = b, r_cir = a
    assert d.aspect_ratio == pytest.approx(b, abs=4e-3)
    np.testing.assert_allclose(d.principal_dimensions, [2.0, 2 * b], atol=5e-3)
    assert d.volume == pytest.approx(np.pi * b, rel=3e-3)
    # radius field in the principal frame: R(0) = a, R(pi/2) = b
    n = d.mesh.n_azimuth
    assert d.radius_field[0] == pytest.approx(1.0, abs=3e-3)
    assert d.radius_field[n // 4] == pytest.approx(b, abs=3e-3)


def test_ellipsoid_3d():
    d = G.describe(ellipsoid_implicit(1.0, 0.7, 0.5, 0.05))
    assert d.sphericity == pytest.approx(0.5, abs=5e-3)
    assert d.aspect_ratio == pytest.approx(0.5, abs=5e-3)
    np.testing.assert_allclose(d.principal_dimensions, [2.0, 1.4, 1.0], atol=1e-2)
    assert d.volume == pytest.approx(4 / 3 * np.pi * 0.35, rel=1e-2)
    # longest axis at (Phi=0, Theta=pi/2), shortest at the poles: R = ellipsoid radius per direction
    dirs = d.mesh.directions()
    expected = 1.0 / np.sqrt(np.sum((dirs / [1.0, 0.7, 0.5]) ** 2, axis=1))
    np.testing.assert_allclose(d.radius_field, expected, atol=1e-2)


def test_rotation_and_translation_objectivity():
    a = G.describe(ellipse(1.0, 0.6, 0.025))
    b = G.describe(ellipse(1.0, 0.6, 0.025, angle=0.7))
    for k in ("sphericity", "aspect_ratio", "volume", "surface_area", "roundness"):
        assert getattr(b, k) == pytest.approx(getattr(a, k), rel=1e-2), k
    np.testing.assert_allclose(b.radius_field, a.radius_field, atol=5e-3)
    ls = rounded_box([1.0, 0.6], 0.2, 0.025)
    sh = ls.translated([3.0, -2.0])
    d0, d1 = G.describe(ls), G.describe(sh)
    assert d1.roundness == pytest.approx(d0.roundness, abs=1e-9)
    np.testing.assert_allclose(d1.centroid, d0.centroid + [3.0, -2.0], atol=1e-9)


def test_descriptors_dict_round_trip():
    d = G.describe(rounded_box([1.0, 0.6], 0.2, 0.05))
    e = G.Descriptors.from_dict(d.to_dict())
    assert e.mesh == d.mesh and e.n_corners == d.n_corners
    np.testing.assert_array_equal(e.radius_field, d.radius_field)
    assert e.roundness == d.roundness
    tab = G.descriptor_table([d, e])
    assert tab["roundness"].shape == (2,)


def test_bad_inputs_name_the_parameter():
    with pytest.raises(ValueError, match="levelset"):
        G.describe(np.zeros((4, 4)))
    with pytest.raises(ValueError, match="levelset"):
        G.describe(LevelSet(np.ones((5, 5)), [0, 0], 1.0))
    with pytest.raises(ValueError, match="n_azimuth"):
        G.RadialMesh(3, 15, 8)
    with pytest.raises(ValueError, match="n_polar"):
        G.RadialMesh(2, 16, 3)
    ls = ball(1.0, 0.1)
    with pytest.raises(ValueError, match="smoothing"):
        G.roundness(ls, smoothing=-1.0)
    with pytest.raises(ValueError, match="tolerance"):
        G.roundness(ls, tolerance=float("nan"))
    with pytest.raises(ValueError, match="min_excess"):
        G.describe(ls, min_excess=-0.1)
    with pytest.raises(ValueError, match="n_points"):
        G.roundness(ls, n_points=3)
    with pytest.raises(ValueError, match="mesh"):
        G.describe(ls, mesh=G.RadialMesh.thesis())
    with pytest.raises(ValueError, match="sphericity"):
        chart_shape(1.2, 0.5)
    with pytest.raises(ValueError, match="roundness"):
        chart_shape(0.5, 0.0)
    with pytest.raises(ValueError, match="points"):
        G.min_enclosing_ball(np.zeros((3, 4)))
