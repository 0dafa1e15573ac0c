"""rve.grains.radii on small exact level sets (fast: the mutation tests of the module): the
inscribed and circumscribed radii and their ratio (Eq. 3.1) of an ellipse at a scale other than 1,
the inscribed centre refined off the grid, and the radius field with its centre and axes given,
taken from the grain, or mixed."""

from __future__ import annotations

import numpy as np
import pytest

from rve import geometry
from rve import grains as G
from rve.grains.radii import circumscribed_radius, inscribed_radius, radius_field, sphericity

A, B = 2.0, 1.2


@pytest.fixture(scope="module")
def ell():
    return geometry.ellipse(A, B, spacing=0.05)


def polar(a, b, t):
    return a * b / np.sqrt((b * np.cos(t)) ** 2 + (a * np.sin(t)) ** 2)


def test_radii_and_sphericity_at_a_scale_other_than_one(ell):
    assert inscribed_radius(ell) == pytest.approx(B, rel=2e-3)
    assert circumscribed_radius(ell) == pytest.approx(A, rel=2e-3)
    assert sphericity(ell) == pytest.approx(B / A, rel=3e-3)  # a ratio: 0.6, not 2.4


def test_inscribed_centre_off_the_grid():
    """A disc centred between grid points: the grid's largest -phi falls short of r by about a
    cell; the refinement reaches r to a fiftieth of a cell."""
    g = 0.05
    c = np.array([0.37 * g, 0.61 * g])
    x = np.stack(np.meshgrid(*(g * np.arange(-14, 15),) * 2, indexing="ij"), axis=-1)
    ls = geometry.LevelSet(np.linalg.norm(x - c, axis=-1) - 0.5, np.array([-14 * g, -14 * g]), g)
    assert 0.5 - (-float(np.min(ls.phi))) > 0.005
    assert inscribed_radius(ls) == pytest.approx(0.5, abs=0.02 * g)  # measured: 0.4996 (the surface's chords)


def test_radius_field_centre_and_axes(ell):
    mesh = G.RadialMesh(2, 8)
    th = 2 * np.pi * np.arange(8) / 8
    ref = polar(A, B, th)
    np.testing.assert_allclose(radius_field(ell, mesh), ref, atol=3e-3)
    assert radius_field(ell).shape == (G.RadialMesh.default(2).size,)  # the default mesh
    np.testing.assert_allclose(radius_field(ell)[:: G.RadialMesh.default(2).size // 8], ref, atol=3e-3)
    # axes given, centre from the grain (the centroid, 0): the field in the swapped frame
    sw = np.array([[0.0, 1.0], [1.0, 0.0]])
    np.testing.assert_allclose(radius_field(ell, mesh, axes=sw), polar(A, B, np.pi / 2 - th), atol=3e-3)
    np.testing.assert_allclose(
        radius_field(ell, mesh, axes=sw.tolist()), polar(A, B, np.pi / 2 - th), atol=3e-3
    )
    # centre given, axes from the grain (the principal axes: x long): rays from the centre given
    c = [0.6, 0.0]
    for rf in (
        radius_field(ell, mesh, center=c),
        radius_field(ell, mesh, center=np.array(c), axes=np.eye(2)),
    ):
        for t, r in zip(th, rf):
            p = np.array(c) + r * np.array([np.cos(t), np.sin(t)])
            assert (p[0] / A) ** 2 + (p[1] / B) ** 2 == pytest.approx(1.0, abs=5e-3)
    assert radius_field(ell, mesh, center=c)[0] == pytest.approx(A - 0.6, abs=3e-3)
    # a centre outside the grain: the rays that never enter it read 0
    far = radius_field(ell, mesh, center=[4.0, 0.0], axes=np.eye(2))
    assert far[0] == 0.0 and far[4] == pytest.approx(4.0 + A, abs=3e-3)
    with pytest.raises(ValueError, match=r"mesh: .*; allowed: a RadialMesh with dim=2"):
        radius_field(ell, G.RadialMesh.thesis())
