"""Mass properties of templates (rve.geometry.mass): the smoothed Heaviside sums of Eq. B.3-B.5."""

import math

import numpy as np
import pytest

from rve import geometry
from rve.geometry import (
    GrainTemplate,
    heaviside,
)
from rve.geometry.mass import _mass_properties

from distance_references import rotation


def test_heaviside_eq_b3():
    eps = 1.5
    assert heaviside(-2.0, eps) == 0.0 and heaviside(2.0, eps) == 1.0
    assert heaviside(0.0, eps) == pytest.approx(0.5)
    x = np.linspace(-eps, eps, 7)
    ref = 0.5 * (1 + x / eps + np.sin(np.pi * x / eps) / np.pi)
    np.testing.assert_allclose(heaviside(x, eps), ref, rtol=0, atol=1e-15)
    np.testing.assert_allclose(heaviside(x, eps) + heaviside(-x, eps), 1.0)


def test_ellipse_area_and_inertia_within_half_percent(ellipse_t):
    """Acceptance: 40 cells across the long axis (b = 10 cells), error < 0.5 %."""
    a, b = 2.0, 1.0
    area = math.pi * a * b
    izz = area * (a * a + b * b) / 4.0
    assert abs(ellipse_t.volume / area - 1) < 5e-3  # measured -0.004 %
    assert abs(ellipse_t.inertia[0, 0] / izz - 1) < 5e-3  # measured +0.004 %
    assert ellipse_t.inertia.shape == (1, 1)
    np.testing.assert_allclose(
        ellipse_t.principal_moments, np.sort([area * b * b / 4, area * a * a / 4]), rtol=5e-3
    )
    assert ellipse_t.kind == "levelset" and math.isnan(ellipse_t.disc_radius)


def test_ellipsoid_volume_and_inertia_within_half_percent(ellipsoid_t):
    """Acceptance: 2:1.5:1 ellipsoid, 40 cells across the long axis (short semi-axis 10
    cells), error < 0.5 %."""
    a, b, c = 2.0, 1.5, 1.0
    vol = 4.0 / 3.0 * math.pi * a * b * c
    inertia = vol / 5.0 * np.diag([b * b + c * c, a * a + c * c, a * a + b * b])
    assert abs(ellipsoid_t.volume / vol - 1) < 5e-3  # measured +0.0003 %
    np.testing.assert_allclose(np.diag(ellipsoid_t.inertia), np.diag(inertia), rtol=5e-3)
    off = ellipsoid_t.inertia - np.diag(np.diag(ellipsoid_t.inertia))
    assert np.max(np.abs(off)) < 1e-6 * np.max(inertia)  # principal axes = grid axes


def test_thesis_sums_show_the_predicted_smoothing_bias(ellipsoid_ls):
    """Without the correction, Eq. B.3-B.4 over-estimate the area / volume by the Steiner
    term of the smoothing: pi eps^2 (1/3 - 2/pi^2) g^2 for any smooth convex 2D grain, and
    M eps^2 (1/3 - 2/pi^2) g^2 in 3D (M = 4 pi r for a sphere)."""
    k2 = 1.5**2 * (1.0 / 3.0 - 2.0 / math.pi**2)
    ls = geometry.disc(1.0, cells_across=40)
    vol, _, _ = _mass_properties(ls, 1.5, correct=False)
    assert (vol - math.pi) / ls.spacing**2 == pytest.approx(math.pi * k2, rel=0.03)
    ls3 = geometry.sphere(1.0, cells_across=30)
    vol3, _, _ = _mass_properties(ls3, 1.5, correct=False)
    assert (vol3 - 4 / 3 * math.pi) / ls3.spacing**2 == pytest.approx(4 * math.pi * k2, rel=0.03)
    raw = GrainTemplate.from_levelset(ellipsoid_ls, smoothing_correction=False)
    assert raw.volume / (4.0 / 3.0 * math.pi * 3.0) - 1 > 2e-3  # the bias the correction removes


def test_centroid_recentred_and_found(ellipse_t):
    """An ellipse whose level set is shifted: the template finds the shift and is centred."""
    shift = np.array([0.3, -0.2])
    ls = geometry.ellipse(2.0, 1.0, cells_across=40).translated(shift)
    t = GrainTemplate.from_levelset(ls)
    np.testing.assert_allclose(t.levelset.origin, ls.origin - shift, atol=1e-3 * ls.spacing)
    _, cen, _ = _mass_properties(t.levelset, 1.5)
    assert np.linalg.norm(cen) < 1e-10
    # an asymmetric shape (rounded triangle) gets its own centroid at 0 as well
    tri = GrainTemplate.from_levelset(geometry.rounded_polygon([[0, 0], [3, 0], [0.5, 2]], 0.2))
    _, cen, _ = _mass_properties(tri.levelset, 1.5)
    assert np.linalg.norm(cen) < 1e-10
    # the template's nodes, too, are centred: mean of nodes ~ 0 for the symmetric ellipse
    assert np.linalg.norm(np.average(ellipse_t.nodes, axis=0, weights=ellipse_t.node_weights)) < 1e-3


def test_inertia_symmetric_positive_definite(ellipsoid_t):
    box = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)])
    ls = geometry.rounded_polyhedron(
        box * [1.0, 0.6, 0.4] @ rotation((0.2, 0.5, -0.3)).T, 0.1, cells_across=20
    )
    for t in (ellipsoid_t, GrainTemplate.from_levelset(ls)):
        np.testing.assert_allclose(t.inertia, t.inertia.T, atol=1e-14 * np.abs(t.inertia).max())
        assert np.all(np.linalg.eigvalsh(t.inertia) > 0)
        # triangle inequality of principal moments of a real body
        m = t.principal_moments
        assert m[0] + m[1] >= m[2] * (1 - 1e-9)


def test_rotating_vertices_rotates_principal_axes_3d():
    half = np.array([1.0, 0.7, 0.4])
    box = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)]) * half
    q = rotation((0.4, -0.7, 1.1))
    t0 = GrainTemplate.from_levelset(geometry.rounded_polyhedron(box, 0.1, cells_across=20))
    t1 = GrainTemplate.from_levelset(geometry.rounded_polyhedron(box @ q.T, 0.1, cells_across=20))
    np.testing.assert_allclose(t1.principal_moments, t0.principal_moments, rtol=5e-3)
    np.testing.assert_allclose(t1.volume, t0.volume, rtol=5e-3)
    for i in range(3):  # axes turn with the shape (up to sign)
        assert abs(np.dot(t1.principal_axes[:, i], q @ t0.principal_axes[:, i])) > 0.999
    # unrotated box: axes are the grid axes, the smallest moment about the long (x) axis
    assert abs(t0.principal_axes[0, 0]) > 0.9999


def test_rotating_vertices_rotates_principal_axes_2d():
    rect = np.array([[-1.0, -0.4], [1.0, -0.4], [1.0, 0.4], [-1.0, 0.4]])
    th = 0.6
    q = np.array([[np.cos(th), -np.sin(th)], [np.sin(th), np.cos(th)]])
    t0 = GrainTemplate.from_levelset(geometry.rounded_polygon(rect, 0.1, cells_across=40))
    t1 = GrainTemplate.from_levelset(geometry.rounded_polygon(rect @ q.T, 0.1, cells_across=40))
    np.testing.assert_allclose(t1.inertia, t0.inertia, rtol=2e-3)  # Izz is invariant
    np.testing.assert_allclose(t1.principal_moments, t0.principal_moments, rtol=5e-3)
    assert t0.principal_moments.sum() == pytest.approx(t0.inertia[0, 0])
    for i in range(2):
        assert abs(np.dot(t1.principal_axes[:, i], q @ t0.principal_axes[:, i])) > 0.999
