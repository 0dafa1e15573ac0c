"""rve.grains.descriptors and rve.grains.radii on exact level sets of known shapes, at a coarse
resolution (fast: the mutation tests of these modules): an ellipse (area pi a b, perimeter by
Ramanujan's second formula, r_in = b, r_cir = a, the polar radius ab / sqrt((b cos)^2 + (a sin)^2)
in the principal frame), a rounded square (roundness r / r_in), an ellipsoid (volume 4/3 pi abc,
r_in = c, r_cir = a), the round trip through a dict and the messages for bad input."""

from __future__ import annotations

import numpy as np
import pytest

from rve import geometry
from rve import grains as G
from rve.grains.descriptors import SCALARS, Descriptors, describe, describe_many, descriptor_table
from rve.grains.radii import circumscribed_radius, inscribed_radius, radius_field, sphericity

A, B = 1.0, 0.6


@pytest.fixture(scope="module")
def ell():
    return geometry.ellipse(A, B, spacing=0.02)


def polar(a, b, t):
    return a * b / np.sqrt((b * np.cos(t)) ** 2 + (a * np.sin(t)) ** 2)


def test_ellipse_descriptors(ell):
    d = describe(ell)
    h = (A - B) ** 2 / (A + B) ** 2
    perimeter = np.pi * (A + B) * (1 + 3 * h / (10 + np.sqrt(4 - 3 * h)))
    assert d.dim == 2 and d.mesh == G.RadialMesh.default(2)
    assert d.volume == pytest.approx(np.pi * A * B, rel=1e-3)
    assert d.surface_area == pytest.approx(perimeter, rel=1e-3)
    assert d.volume_surface_ratio == pytest.approx(d.volume / d.surface_area, rel=1e-15)
    assert d.equivalent_diameter == pytest.approx(2 * np.sqrt(A * B), rel=1e-3)
    np.testing.assert_allclose(d.principal_dimensions, [2 * A, 2 * B], rtol=3e-3)
    assert d.aspect_ratio == pytest.approx(B / A, rel=3e-3)
    assert abs(d.principal_axes[:, 0] @ [1.0, 0.0]) == pytest.approx(1.0, abs=1e-6)  # the long axis is x
    assert d.inscribed_radius == pytest.approx(B, rel=2e-3) and d.circumscribed_radius == pytest.approx(
        A, rel=2e-3
    )
    np.testing.assert_allclose(d.inscribed_center, 0.0, atol=0.02)
    np.testing.assert_allclose(d.circumscribed_center, 0.0, atol=2e-3)
    np.testing.assert_allclose(d.centroid, 0.0, atol=1e-9)
    assert d.sphericity == pytest.approx(d.inscribed_radius / d.circumscribed_radius, rel=1e-15)
    # the tips of the long axis are the corners: curvature radius b^2 / a = 0.36 < r_in there; the
    # circles fitted over the stretches sharper than r_in lie between the two
    assert d.n_corners == 2 and d.corner_radii.shape == (2,)
    assert np.all(d.corner_radii > 0.95 * B * B / A) and np.all(d.corner_radii < d.inscribed_radius)
    assert d.roundness == pytest.approx(np.mean(d.corner_radii) / d.inscribed_radius, rel=1e-12)
    assert d.regularity == pytest.approx(0.5 * (d.sphericity + d.roundness), rel=1e-15)
    th = 2 * np.pi * np.arange(d.mesh.size) / d.mesh.size
    np.testing.assert_allclose(d.radius_field, polar(A, B, th), atol=2e-3)
    assert d.min_dimension == d.principal_dimensions[-1]


def test_radii_functions(ell):
    assert inscribed_radius(ell) == pytest.approx(B, rel=2e-3)
    assert circumscribed_radius(ell) == pytest.approx(A, rel=2e-3)
    assert sphericity(ell) == pytest.approx(B / A, rel=3e-3)
    mesh = G.RadialMesh(2, 8)
    th = 2 * np.pi * np.arange(8) / 8
    np.testing.assert_allclose(radius_field(ell, mesh), polar(A, B, th), atol=2e-3)
    # axes given: the field in that frame (x and y swapped: the polar radius a quarter turn on)
    swapped = radius_field(ell, mesh, center=[0.0, 0.0], axes=np.array([[0.0, 1.0], [1.0, 0.0]]))
    np.testing.assert_allclose(swapped, polar(A, B, np.pi / 2 - th), atol=2e-3)
    # a centre off the centroid: the distance to the outermost crossing along each ray
    c = np.array([0.3, 0.0])
    rf = radius_field(ell, mesh, center=c, axes=np.eye(2))
    for t, r in zip(th, rf):
        p = c + r * np.array([np.cos(t), np.sin(t)])
        assert (p[0] / A) ** 2 + (p[1] / B) ** 2 == pytest.approx(1.0, abs=5e-3)
    # a centre outside the grain: rays that never enter it read 0
    far = radius_field(ell, mesh, center=[2.5, 0.0], axes=np.eye(2))
    assert far[0] == 0.0 and far[4] > 0.0
    with pytest.raises(ValueError, match=r"mesh: .*; allowed: a RadialMesh with dim=2"):
        radius_field(ell, G.RadialMesh.thesis())
    with pytest.raises(ValueError, match=r"mesh: 5; allowed: a RadialMesh with dim=2"):
        radius_field(ell, 5)


def test_inscribed_radius_is_refined_off_the_grid():
    """A disc whose centre sits off the grid points: the grid's max of -phi is short of r by up to
    g / sqrt(2); the refinement reaches r."""
    g = 0.05
    c = np.array([0.37 * g, 0.61 * g])
    x = np.stack(np.meshgrid(*(g * np.arange(-14, 15),) * 2, indexing="ij"), axis=-1)
    ls = geometry.LevelSet(np.linalg.norm(x - c, axis=-1) - 0.5, np.array([-14 * g, -14 * g]), g)
    phi_max = -float(np.min(ls.phi))
    assert 0.5 - phi_max > 0.005
    assert inscribed_radius(ls) == pytest.approx(0.5, abs=1e-3)


def test_rounded_square_and_corner_keywords():
    """The square [-1, 1]^2 dilated by 0.4: r_in = 1.4, corners of radius 0.4, R = 0.4 / 1.4."""
    ls = geometry.rounded_polygon([[-1, -1], [1, -1], [1, 1], [-1, 1]], corner_radius=0.4, spacing=0.025)
    d = describe(ls)
    assert d.n_corners == 4 and d.corner_radii.shape == (4,) and d.corner_weights.shape == (4,)
    np.testing.assert_allclose(d.corner_radii, 0.4, rtol=0.05)
    assert d.roundness == pytest.approx(0.4 / 1.4, rel=0.05)
    assert d.inscribed_radius == pytest.approx(1.4, rel=2e-3)
    assert d.regularity == pytest.approx(0.5 * (d.sphericity + d.roundness), rel=1e-15)
    # the corner keywords reach the corner detector: a threshold no corner reaches finds none
    assert describe(ls, min_excess=10.0).n_corners == 0
    assert describe(ls, tolerance=10.0).roundness == 1.0
    assert describe(ls, smoothing=0.0).roundness == pytest.approx(0.4 / 1.4, rel=0.05)
    n = describe(ls, n_points=64)
    assert n.n_corners == 4


def test_ellipsoid_descriptors():
    a, b, c = 1.0, 0.7, 0.5
    ls = geometry.ellipsoid(a, b, c, spacing=0.07)
    mesh = G.RadialMesh(3, 8, 4)
    d = describe(ls, mesh=mesh)
    assert d.dim == 3 and d.radius_field.shape == (mesh.size,)
    assert d.volume == pytest.approx(4 / 3 * np.pi * a * b * c, rel=1e-2)
    assert d.equivalent_diameter == pytest.approx(2 * (a * b * c) ** (1 / 3), rel=5e-3)
    np.testing.assert_allclose(d.principal_dimensions, [2 * a, 2 * b, 2 * c], rtol=2e-2)
    assert d.aspect_ratio == pytest.approx(c / a, rel=3e-2)
    assert d.inscribed_radius == pytest.approx(c, rel=2e-2) and d.circumscribed_radius == pytest.approx(
        a, rel=2e-2
    )
    # the radius field in the principal frame (longest axis first): the ellipsoid's polar radius
    u = mesh.directions()
    np.testing.assert_allclose(
        d.radius_field, 1 / np.sqrt((u[:, 0] / a) ** 2 + (u[:, 1] / b) ** 2 + (u[:, 2] / c) ** 2), rtol=3e-2
    )
    with pytest.raises(ValueError, match=r"mesh: .*; allowed: a RadialMesh with dim=3"):
        describe(ls, mesh=G.RadialMesh.default(2))
    # the 3D corner detector is the one used (the public roundness takes the same path by dimension)
    c3 = G.corners(ls)
    assert d.n_corners == c3.count and d.roundness == pytest.approx(G.roundness(ls), rel=1e-12)
    back = Descriptors.from_dict(d.to_dict())
    assert back.mesh == mesh and back.mesh.n_polar == 4
    assert describe(ls).mesh == G.RadialMesh.default(3)  # no mesh given: the 3D default


def test_round_trip_table_and_many(ell):
    d = describe(ell)
    back = Descriptors.from_dict(d.to_dict())
    for k, v in d.to_dict().items():
        w = back.to_dict()[k]
        np.testing.assert_array_equal(np.asarray(w), np.asarray(v), err_msg=k)
    assert back.mesh == d.mesh and isinstance(back.n_corners, int) and isinstance(back.volume, float)
    assert isinstance(back.dim, int) and back.radius_field.dtype == np.float64
    dd = d.to_dict()
    del dd["roundness"]
    with pytest.raises(ValueError, match=r"Descriptors: missing field 'roundness'"):
        Descriptors.from_dict(dd)
    assert [x.radius_field.shape for x in describe_many([ell], mesh=G.RadialMesh(2, 8))] == [(8,)]
    two = describe_many([ell, geometry.disc(0.5, spacing=0.02)])
    assert len(two) == 2 and two[1].sphericity == pytest.approx(1.0, abs=5e-3)
    t = descriptor_table(two)
    assert list(t) == list(SCALARS)
    np.testing.assert_array_equal(t["volume"], [two[0].volume, two[1].volume])
    np.testing.assert_array_equal(t["min_dimension"], [two[0].min_dimension, two[1].min_dimension])
