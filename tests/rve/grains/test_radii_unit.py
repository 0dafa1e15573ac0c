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


def _grid(g, lo, hi):
    ax = g * np.arange(lo, hi)
    return ax, np.stack(np.meshgrid(ax, ax, indexing="ij"), axis=-1)


def _largest_empty_circle(ls):
    """Naive reference of the refined inscribed radius: the largest circle centred inside the grain
    that holds no surface vertex. Its centre is a Voronoi vertex of the surface vertices (the
    distance to the nearest vertex has its maxima there), so the exact value is the largest
    nearest-vertex distance over the Voronoi vertices inside the grain."""
    from scipy.spatial import Voronoi, cKDTree

    from rve.grains.surface import surface

    v = surface(ls).vertices
    p = Voronoi(v).vertices
    p = p[ls.evaluate(p)[0] < 0]
    d = cKDTree(v).query(p)[0]
    return d.max(), p[np.argmax(d)]


def test_inscribed_radius_is_the_largest_empty_circle_to_the_refinement_tolerance():
    """The refinement maximises the distance to the surface vertices; it stops when the simplex's
    values agree to fatol = 1e-6 g, and at a cone-shaped maximum (slope 1) its best point is then
    within about that of the exact maximum: 2e-6 g is asserted (measured: 1e-6 g for the disc, 1.4e-6 g
    for the ellipse). The grid's own deepest point is 0.1 g short for this disc."""
    from rve.grains.radii import _inscribed
    from rve.grains.surface import surface

    g = 0.05
    c = np.array([0.37 * g, 0.61 * g])
    _, x = _grid(g, -14, 15)
    disc = geometry.LevelSet(np.linalg.norm(x - c, axis=-1) - 0.5, np.array([-14 * g, -14 * g]), g)
    for ls in (disc, geometry.ellipse(A, B, spacing=g)):
        ref, _ = _largest_empty_circle(ls)
        assert abs(inscribed_radius(ls) - ref) < 2e-6 * g
    ref, centre = _largest_empty_circle(disc)
    ci, r = _inscribed(disc, surface(disc))
    assert r == pytest.approx(ref, abs=2e-6 * g)
    np.testing.assert_allclose(ci, centre, atol=1e-3 * g)  # the centre the descriptors report
    np.testing.assert_allclose(ci, c, atol=0.02 * g)


def test_inscribed_radius_of_two_lobes_is_the_larger_lobe():
    """Two overlapping discs (radii 0.5 and 0.3, the small one nearer the grid's origin corner):
    the inscribed circle is the large disc, centred on it (a start anywhere but the grid's deepest
    point, e.g. the corner, climbs into the small lobe and reads 0.3)."""
    from rve.grains.radii import _inscribed
    from rve.grains.surface import surface

    g = 0.05
    c1, c2 = np.array([0.25, 0.2]), np.array([-0.3, -0.25])
    ax, x = _grid(g, -14, 19)
    phi = np.minimum(np.linalg.norm(x - c1, axis=-1) - 0.5, np.linalg.norm(x - c2, axis=-1) - 0.3)
    ls = geometry.LevelSet(phi, np.array([ax[0], ax[0]]), g)
    ci, r = _inscribed(ls, surface(ls))
    assert r == pytest.approx(0.5, abs=0.02 * g)
    np.testing.assert_allclose(ci, c1, atol=0.02 * g)
    assert inscribed_radius(ls) == r


def test_radius_field_of_a_small_disc():
    """A disc of radius 0.5 (below 1, and with 5 % of its radius under two cells): R = 0.5 on every
    ray, to the chords of the surface (a thousandth of a cell on the axes)."""
    d = geometry.disc(0.5, spacing=0.05)
    np.testing.assert_allclose(radius_field(d, G.RadialMesh(2, 8)), 0.5, atol=2e-4)


def test_radius_field_takes_the_outermost_crossing_of_a_thin_arc():
    """A disc of radius 0.5 with a thin arc outside it (0.785 < r < 0.815 on the grid line y = 0,
    |theta| < 30 deg: 0.6 of a cell thick), joined to the disc by a bridge at 20 deg. The ray at
    theta = 0 leaves the disc, crosses the gap and the arc: its outermost crossing is where the
    bilinear interpolant along the grid line vanishes, between the nodes x = 0.80 (phi = -0.015)
    and 0.85 (phi = 0.035): 0.80 + 0.05 x 0.015 / 0.05 = 0.815 (on paper). Samples coarser than the
    arc's thickness step over it and read the disc, 0.5. The other rays of the mesh miss arc and
    bridge: 0.5."""
    g = 0.05
    ax, x = _grid(g, -14, 22)
    r = np.linalg.norm(x, axis=-1)
    t = np.arctan2(x[..., 1], x[..., 0])
    arc = np.maximum(np.abs(r - 0.80) - 0.015, (np.abs(t) - np.radians(30)) * r)
    e = np.array([np.cos(np.radians(20)), np.sin(np.radians(20))])
    s, n = x @ e, np.abs(x @ np.array([-e[1], e[0]]))
    bridge = np.maximum(n - 0.075, np.maximum(0.45 - s, s - 0.79))
    ls = geometry.LevelSet(np.minimum(r - 0.5, np.minimum(arc, bridge)), np.array([ax[0], ax[0]]), g)
    rf = radius_field(ls, G.RadialMesh(2, 8), center=[0, 0], axes=np.eye(2))
    assert rf[0] == pytest.approx(0.815, abs=1e-6)
    np.testing.assert_allclose(rf[1:], 0.5, atol=2e-4)


def test_radius_field_3d_default_mesh():
    """Without a mesh, a 3D grain gets the thesis' 16 x (8 + poles) mesh, in the principal frame
    (longest axis at Phi = 0, Theta = pi / 2, shortest at the poles): R along each unit direction u
    is the ellipsoid's 1 / sqrt(sum (u_i / a_i)^2)."""
    axes = np.array([1.0, 0.8, 0.6])
    ell = geometry.ellipsoid(*axes, spacing=0.06)
    rf = radius_field(ell)
    u = G.RadialMesh.thesis().directions()
    assert rf.shape == (len(u),) == (16 * 8 + 2,)
    np.testing.assert_allclose(rf, 1 / np.sqrt(((u / axes) ** 2).sum(axis=1)), atol=0.01)
