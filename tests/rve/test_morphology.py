"""Grain morphology (thesis Eq. 3.1-3.2, Cho et al. 2006) on shapes with known values."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial import cKDTree

from rve import morphology as M
from rve.levelset import LevelSet
from rve.parents import chart_shape, convex_levelset

# ----------------------------------------------------------------------------------------------
# local level sets (built here with numpy, independent of rve.shapes)
# ----------------------------------------------------------------------------------------------


def _grid(dim, half, g):
    n = int(np.ceil(2 * half / g)) + 1
    ax = -half + g * np.arange(n)
    return np.stack(np.meshgrid(*([ax] * dim), indexing="ij"), axis=-1), np.full(dim, -half)


def ball(radius, g, dim=2, center=None):
    x, o = _grid(dim, radius + 4 * g, g)
    c = np.zeros(dim) if center is None else np.asarray(center)
    return LevelSet(np.linalg.norm(x - c, axis=-1) - radius, o, g)


def rounded_box(half, r, g):
    """Exact SDF of a box of half-sizes ``half`` with every edge/corner rounded by r."""
    half = np.asarray(half, dtype=float)
    x, o = _grid(len(half), half.max() + 4 * g, g)
    q = np.abs(x) - (half - r)
    phi = np.linalg.norm(np.maximum(q, 0), axis=-1) + np.minimum(q.max(-1), 0) - r
    return LevelSet(phi, o, g)


def ellipse(a, b, g, angle=0.0):
    """Signed distance to an ellipse (dense boundary samples), rotated by ``angle``."""
    x, o = _grid(2, a + 4 * g, g)
    t = np.linspace(0, 2 * np.pi, 20000, endpoint=False)
    rot = np.array([[np.cos(angle), -np.sin(angle)], [np.sin(angle), np.cos(angle)]])
    bd = np.column_stack([a * np.cos(t), b * np.sin(t)]) @ rot.T
    d, _ = cKDTree(bd).query(x.reshape(-1, 2))
    xl = x.reshape(-1, 2) @ rot  # body frame
    s = np.sign((xl[:, 0] / a) ** 2 + (xl[:, 1] / b) ** 2 - 1)
    return LevelSet((s * d).reshape(x.shape[:-1]), o, g)


def ellipsoid_implicit(a, b, c, g):
    """Not a distance, but its zero set is the exact ellipsoid (the descriptors use the zero set
    and curvature from the normalised Hessian)."""
    x, o = _grid(3, a + 4 * g, g)
    phi = (np.sqrt((x[..., 0] / a) ** 2 + (x[..., 1] / b) ** 2 + (x[..., 2] / c) ** 2) - 1.0) * c
    return LevelSet(phi, o, g)


# ----------------------------------------------------------------------------------------------
# known values
# ----------------------------------------------------------------------------------------------


def test_disc_known_values():
    ls = ball(1.0, 0.05)
    d = M.describe(ls)
    assert d.sphericity == pytest.approx(1.0, abs=2e-3)
    # measured: the local radius of curvature is r_in everywhere on the contour (a disc is one
    # "corner" of radius r_in, Wadell's reading), so no stretch is sharper and R = 1
    c = M.corners(ls)
    assert c.min_radius / c.r_in == pytest.approx(1.0, abs=2e-3)
    assert d.n_corners == 0 and d.roundness == 1.0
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
    d = M.describe(ls)
    assert d.sphericity == pytest.approx(1.0, abs=5e-3)
    c = M.corners(ls)  # measured: the largest principal curvature is 1 / r_in everywhere
    assert c.min_radius / c.r_in == pytest.approx(1.0, abs=5e-3)
    assert d.n_corners == 0 and d.roundness == 1.0
    assert d.volume == pytest.approx(4 / 3 * np.pi, rel=1e-2)
    assert d.surface_area == pytest.approx(4 * np.pi, rel=1e-2)
    assert d.radius_field.shape == (M.RadialMesh.thesis().size,) == (130,)
    np.testing.assert_allclose(d.radius_field, 1.0, atol=5e-3)


@pytest.mark.parametrize("b", [0.4, 0.7])
def test_ellipse_sphericity_is_b_over_a(b):
    d = M.describe(ellipse(1.0, b, 0.025))
    assert d.sphericity == pytest.approx(b, abs=4e-3)  # r_in = b, r_cir = a
    assert d.aspect_ratio == pytest.approx(b, abs=4e-3)
    np.testing.assert_allclose(d.principal_dimensions, [2.0, 2 * b], atol=5e-3)
    assert d.volume == pytest.approx(np.pi * b, rel=3e-3)
    # radius field in the principal frame: R(0) = a, R(pi/2) = b
    n = d.mesh.n_azimuth
    assert d.radius_field[0] == pytest.approx(1.0, abs=3e-3)
    assert d.radius_field[n // 4] == pytest.approx(b, abs=3e-3)


def test_ellipsoid_3d():
    d = M.describe(ellipsoid_implicit(1.0, 0.7, 0.5, 0.05))
    assert d.sphericity == pytest.approx(0.5, abs=5e-3)
    assert d.aspect_ratio == pytest.approx(0.5, abs=5e-3)
    np.testing.assert_allclose(d.principal_dimensions, [2.0, 1.4, 1.0], atol=1e-2)
    assert d.volume == pytest.approx(4 / 3 * np.pi * 0.35, rel=1e-2)
    # longest axis at (Phi=0, Theta=pi/2), shortest at the poles: R = ellipsoid radius per direction
    dirs = d.mesh.directions()
    expected = 1.0 / np.sqrt(np.sum((dirs / [1.0, 0.7, 0.5]) ** 2, axis=1))
    np.testing.assert_allclose(d.radius_field, expected, atol=1e-2)


@pytest.mark.parametrize("r,smoothing", [(0.15, 0.0), (0.3, None), (0.5, None)])
def test_rounded_square_roundness_is_r_over_rin(r, smoothing):
    """Exact level set, 40 cells across r_in. The default smoothing (0.15 r_in) resolves corners
    of radius >= 2 sigma; a sharper corner needs a smaller one (smoothing 0: one grid spacing)."""
    ls = rounded_box([1.0, 1.0], r, 0.025)
    c = M.corners(ls, smoothing=smoothing)
    assert c.count == 4
    np.testing.assert_allclose(c.radii, r, rtol=0.05)
    assert M.inscribed_radius(ls) == pytest.approx(1.0, abs=3e-3)
    assert M.roundness(ls, smoothing=smoothing) == pytest.approx(r, rel=0.05)


def test_sharp_corners_read_about_sigma():
    """The resolution limit of the default: a corner of radius 0.1 r_in, sharper than sigma =
    0.15 r_in, reads larger (between r and 2 sigma), and the reading falls with the smoothing."""
    ls = rounded_box([1.0, 1.0], 0.1, 0.0125)
    r_default = M.roundness(ls)
    r_fine = M.roundness(ls, smoothing=0.0)
    assert 0.1 < r_default < 0.3
    assert r_fine == pytest.approx(0.1, rel=0.05)


@pytest.mark.parametrize("r", [0.8, 0.9])
def test_blunt_corners_are_still_corners(r):
    """Near the disc (r -> r_in) the corners are still found and measured: a square corner of
    radius r turns pi/2 (1 - r / r_in) beyond the inscribed circle, 0.16 rad at r = 0.9, above
    min_excess (0.05); from r = 0.97 (0.047 rad) the square reads as round (R = 1)."""
    ls = rounded_box([1.0, 1.0], r, 0.025)
    c = M.corners(ls)
    assert c.count == 4
    assert M.roundness(ls) == pytest.approx(r, abs=0.01)
    assert M.roundness(rounded_box([1.0, 1.0], 0.98, 0.025)) == 1.0
    # sphericity = 1 / (sqrt(2)(1 - r) + r)
    assert M.sphericity(ls) == pytest.approx(1.0 / (np.sqrt(2) * (1 - r) + r), abs=3e-3)


def test_rounded_rectangle_roundness():
    ls = rounded_box([1.0, 0.5], 0.2, 0.0125)  # r_in = 0.5: 40 cells; corner radius 0.4 r_in
    assert M.roundness(ls) == pytest.approx(0.4, rel=0.05)
    assert M.aspect_ratio(ls) == pytest.approx(0.5, abs=3e-3)


@pytest.mark.parametrize("half,r,expected", [([1.0, 1.0, 1.0], 0.3, 0.3), ([1.0, 0.7, 0.5], 0.2, 0.4)])
def test_rounded_box_3d_roundness(half, r, expected):
    """Exact level sets with 4 cells across the corner radius: no smoothing (the default, 0.15
    r_in, is for images and blurs corners of 0.3 r_in, see docs/morphology.md)."""
    ls = rounded_box(half, r, 0.075 if half[2] == 1.0 else 0.05)
    assert M.roundness(ls, smoothing=0.0) == pytest.approx(expected, rel=0.08)
    assert M.inscribed_radius(ls) == pytest.approx(half[2], rel=0.01)


def test_corner_detection_on_rounded_polygon():
    verts = np.array([[0.0, 0.0], [2.0, 0.1], [2.3, 1.2], [0.9, 2.0], [-0.4, 1.1]])
    rc = 0.2
    ls = convex_levelset(verts, rc, spacing=0.02)
    c = M.corners(ls, smoothing=0.0)  # exact level set, corner radius 0.2 of r_in ~ 1
    assert c.count == len(verts)
    np.testing.assert_allclose(c.radii, rc, rtol=0.08)
    # each corner lies on the arc of radius rc around one polygon vertex
    dist = np.linalg.norm(c.points[:, None, :] - verts[None, :, :], axis=-1)
    assert sorted(np.argmin(dist, axis=1).tolist()) == list(range(len(verts)))
    np.testing.assert_allclose(dist.min(axis=1), rc, atol=0.03)


def test_rotation_and_translation_objectivity():
    a = M.describe(ellipse(1.0, 0.6, 0.025))
    b = M.describe(ellipse(1.0, 0.6, 0.025, angle=0.7))
    for k in ("sphericity", "aspect_ratio", "volume", "surface_area", "roundness"):
        assert getattr(b, k) == pytest.approx(getattr(a, k), rel=1e-2), k
    np.testing.assert_allclose(b.radius_field, a.radius_field, atol=5e-3)
    ls = rounded_box([1.0, 0.6], 0.2, 0.025)
    sh = ls.translated([3.0, -2.0])
    d0, d1 = M.describe(ls), M.describe(sh)
    assert d1.roundness == pytest.approx(d0.roundness, abs=1e-9)
    np.testing.assert_allclose(d1.centroid, d0.centroid + [3.0, -2.0], atol=1e-9)


def test_min_enclosing_ball_exact():
    rng = np.random.default_rng(3)
    for dim in (2, 3):
        p = rng.normal(size=(200, dim))
        c, r = M.min_enclosing_ball(p)
        assert np.all(np.linalg.norm(p - c, axis=1) <= r * (1 + 1e-9))
        # optimality: no other centre does better (convex problem; local search from c)
        from scipy.optimize import minimize

        res = minimize(lambda x: np.max(np.linalg.norm(p - x, axis=1)), c + 0.05, method="Nelder-Mead",
                       options=dict(xatol=1e-10, fatol=1e-12, maxiter=5000))
        assert r <= res.fun + 1e-7
    # points on a circle: the circle itself
    t = rng.uniform(0, 2 * np.pi, 50)
    c, r = M.min_enclosing_ball(np.column_stack([np.cos(t), np.sin(t)]) + [2.0, 1.0])
    assert r == pytest.approx(1.0, abs=1e-3)


def test_radial_mesh_conventions():
    m = M.RadialMesh.thesis()
    assert m.name == "sphere-16x(8+poles)" and m.size == 16 * 8 + 2
    d = m.directions()
    np.testing.assert_allclose(np.linalg.norm(d, axis=1), 1.0)
    np.testing.assert_allclose(d[0], [0, 0, 1], atol=1e-12)
    np.testing.assert_allclose(d[-1], [0, 0, -1], atol=1e-12)
    grid = m.to_grid(np.arange(m.size))
    assert grid.shape == (10, 16) and np.all(grid[0] == 0) and np.all(grid[-1] == m.size - 1)
    m2 = M.RadialMesh(2, 32)
    assert m2.size == 32 and m2.name == "polar-32"


@pytest.mark.parametrize("s,r", [(0.5, 0.3), (0.7, 0.6), (0.9, 0.4), (0.6, 1.0), (0.8, 0.2)])
def test_chart_shape_hits_targets(s, r):
    ls = chart_shape(s, r)
    d = M.describe(ls, smoothing=0.0)  # exact level sets: the corners are resolved at one cell
    assert d.sphericity == pytest.approx(s, abs=0.01)
    assert d.roundness == pytest.approx(r, abs=0.035)
    assert d.regularity == pytest.approx(0.5 * (s + r), abs=0.025)


def test_descriptors_dict_round_trip():
    d = M.describe(rounded_box([1.0, 0.6], 0.2, 0.05))
    e = M.Descriptors.from_dict(d.to_dict())
    assert e.mesh == d.mesh and e.n_corners == d.n_corners
    np.testing.assert_array_equal(e.radius_field, d.radius_field)
    assert e.roundness == d.roundness
    tab = M.descriptor_table([d, e])
    assert tab["roundness"].shape == (2,)


def test_bad_inputs_name_the_parameter():
    with pytest.raises(ValueError, match="levelset"):
        M.describe(np.zeros((4, 4)))
    with pytest.raises(ValueError, match="levelset"):
        M.describe(LevelSet(np.ones((5, 5)), [0, 0], 1.0))
    with pytest.raises(ValueError, match="n_azimuth"):
        M.RadialMesh(3, 15, 8)
    with pytest.raises(ValueError, match="n_polar"):
        M.RadialMesh(2, 16, 3)
    ls = ball(1.0, 0.1)
    with pytest.raises(ValueError, match="smoothing"):
        M.roundness(ls, smoothing=-1.0)
    with pytest.raises(ValueError, match="tolerance"):
        M.roundness(ls, tolerance=float("nan"))
    with pytest.raises(ValueError, match="min_excess"):
        M.describe(ls, min_excess=-0.1)
    with pytest.raises(ValueError, match="n_points"):
        M.roundness(ls, n_points=3)
    with pytest.raises(ValueError, match="mesh"):
        M.describe(ls, mesh=M.RadialMesh.thesis())
    with pytest.raises(ValueError, match="sphericity"):
        chart_shape(1.2, 0.5)
    with pytest.raises(ValueError, match="roundness"):
        chart_shape(0.5, 0.0)
    with pytest.raises(ValueError, match="points"):
        M.min_enclosing_ball(np.zeros((3, 4)))
