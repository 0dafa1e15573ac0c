"""Grain templates (rve.template): mass properties (Eq. B.3-B.5), surface nodes (B.4), bank."""

import math

import numpy as np
import pytest
from scipy.spatial import cKDTree
from skimage import measure

from rve import shapes
from rve.levelset import OUTSIDE, LevelSet
from rve.template import (
    GrainTemplate,
    TemplateBank,
    _mass_properties,
    disc_template,
    heaviside,
    pack_templates,
    sphere_template,
)


def rotation(ax, ay, az):
    rx = np.array([[1, 0, 0], [0, np.cos(ax), -np.sin(ax)], [0, np.sin(ax), np.cos(ax)]])
    ry = np.array([[np.cos(ay), 0, np.sin(ay)], [0, 1, 0], [-np.sin(ay), 0, np.cos(ay)]])
    rz = np.array([[np.cos(az), -np.sin(az), 0], [np.sin(az), np.cos(az), 0], [0, 0, 1]])
    return rz @ ry @ rx


@pytest.fixture(scope="module")
def ellipse_t():
    return GrainTemplate.from_levelset(shapes.ellipse(2.0, 1.0, cells_across=40), name="ell")


@pytest.fixture(scope="module")
def ellipsoid_ls():
    return shapes.ellipsoid(2.0, 1.5, 1.0, cells_across=40)


@pytest.fixture(scope="module")
def ellipsoid_t(ellipsoid_ls):
    return GrainTemplate.from_levelset(ellipsoid_ls)


@pytest.fixture(scope="module")
def sphere_t():
    return sphere_template(1.0, cells_across=24)


# ------------------------------------------------------------------------------------------
# mass properties
# ------------------------------------------------------------------------------------------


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
    np.testing.assert_allclose(ellipse_t.principal_moments, np.sort([area * b * b / 4,
                                                                     area * a * a / 4]),
                               rtol=5e-3)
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
    ls = shapes.disc(1.0, cells_across=40)
    vol, _, _ = _mass_properties(ls, 1.5, correct=False)
    assert (vol - math.pi) / ls.spacing**2 == pytest.approx(math.pi * k2, rel=0.03)
    ls3 = shapes.sphere(1.0, cells_across=30)
    vol3, _, _ = _mass_properties(ls3, 1.5, correct=False)
    assert (vol3 - 4 / 3 * math.pi) / ls3.spacing**2 == pytest.approx(4 * math.pi * k2, rel=0.03)
    raw = GrainTemplate.from_levelset(ellipsoid_ls, smoothing_correction=False)
    assert raw.volume / (4.0 / 3.0 * math.pi * 3.0) - 1 > 2e-3  # the bias the correction removes


def test_centroid_recentred_and_found(ellipse_t):
    """An ellipse whose level set is shifted: the template finds the shift and is centred."""
    shift = np.array([0.3, -0.2])
    ls = shapes.ellipse(2.0, 1.0, cells_across=40).translated(shift)
    t = GrainTemplate.from_levelset(ls)
    np.testing.assert_allclose(t.levelset.origin, ls.origin - shift, atol=1e-3 * ls.spacing)
    _, cen, _ = _mass_properties(t.levelset, 1.5)
    assert np.linalg.norm(cen) < 1e-10
    # an asymmetric shape (rounded triangle) gets its own centroid at 0 as well
    tri = GrainTemplate.from_levelset(shapes.rounded_polygon([[0, 0], [3, 0], [0.5, 2]], 0.2))
    _, cen, _ = _mass_properties(tri.levelset, 1.5)
    assert np.linalg.norm(cen) < 1e-10
    # the template's nodes, too, are centred: mean of nodes ~ 0 for the symmetric ellipse
    assert np.linalg.norm(np.average(ellipse_t.nodes, axis=0,
                                     weights=ellipse_t.node_weights)) < 1e-3


def test_inertia_symmetric_positive_definite(ellipsoid_t):
    box = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)])
    ls = shapes.rounded_polyhedron(box * [1.0, 0.6, 0.4] @ rotation(0.2, 0.5, -0.3).T, 0.1,
                                   cells_across=20)
    for t in (ellipsoid_t, GrainTemplate.from_levelset(ls)):
        np.testing.assert_allclose(t.inertia, t.inertia.T, atol=1e-14 * np.abs(t.inertia).max())
        assert np.all(np.linalg.eigvalsh(t.inertia) > 0)
        # triangle inequality of principal moments of a real body
        m = t.principal_moments
        assert m[0] + m[1] >= m[2] * (1 - 1e-9)


def test_rotating_vertices_rotates_principal_axes_3d():
    half = np.array([1.0, 0.7, 0.4])
    box = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)]) * half
    q = rotation(0.4, -0.7, 1.1)
    t0 = GrainTemplate.from_levelset(shapes.rounded_polyhedron(box, 0.1, cells_across=20))
    t1 = GrainTemplate.from_levelset(shapes.rounded_polyhedron(box @ q.T, 0.1, cells_across=20))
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
    t0 = GrainTemplate.from_levelset(shapes.rounded_polygon(rect, 0.1, cells_across=40))
    t1 = GrainTemplate.from_levelset(shapes.rounded_polygon(rect @ q.T, 0.1, cells_across=40))
    np.testing.assert_allclose(t1.inertia, t0.inertia, rtol=2e-3)  # Izz is invariant
    np.testing.assert_allclose(t1.principal_moments, t0.principal_moments, rtol=5e-3)
    assert t0.principal_moments.sum() == pytest.approx(t0.inertia[0, 0])
    for i in range(2):
        assert abs(np.dot(t1.principal_axes[:, i], q @ t0.principal_axes[:, i])) > 0.999


# ------------------------------------------------------------------------------------------
# nodes
# ------------------------------------------------------------------------------------------


def test_2d_nodes_spacing_on_surface_and_weights(ellipse_t):
    t = ellipse_t
    d = t.equivalent_diameter
    gaps = np.linalg.norm(np.roll(t.nodes, -1, axis=0) - t.nodes, axis=1)
    assert gaps.max() <= 0.08 * d * (1 + 1e-12)  # default knob, below the thesis' d / 10
    assert gaps.max() < d / 10
    phi, _ = t.levelset.evaluate(t.nodes)
    assert np.max(np.abs(phi)) < 1e-3 * t.levelset.spacing
    a, b = 2.0, 1.0
    h = ((a - b) / (a + b)) ** 2
    perimeter = math.pi * (a + b) * (1 + 3 * h / (10 + math.sqrt(4 - 3 * h)))  # Ramanujan
    assert t.node_weights.sum() == pytest.approx(perimeter, rel=1e-2)
    assert t.radius == pytest.approx(np.max(np.linalg.norm(t.nodes, axis=1)))
    assert t.radius == pytest.approx(2.0, rel=1e-3)
    fine = GrainTemplate.from_levelset(t.levelset, node_spacing=0.05)
    fgaps = np.linalg.norm(np.roll(fine.nodes, -1, axis=0) - fine.nodes, axis=1)
    assert fgaps.max() <= 0.05 and fine.n_nodes > t.n_nodes


def test_disc_template_exact():
    r = 0.8
    t = disc_template(r, cells_across=30)
    assert t.kind == "disc" and t.disc_radius == r and t.dim == 2
    assert t.volume == pytest.approx(math.pi * r * r, rel=1e-15)
    assert t.inertia[0, 0] == pytest.approx(math.pi * r**4 / 2, rel=1e-15)
    assert t.node_weights.sum() == pytest.approx(2 * math.pi * r, rel=1e-2)
    phi, _ = t.levelset.evaluate(t.nodes)
    assert np.max(np.abs(phi)) < 1e-3 * t.levelset.spacing
    np.testing.assert_allclose(np.linalg.norm(t.nodes, axis=1), r, atol=0.02 * t.levelset.spacing)


def test_3d_nodes_cover_surface_on_phi_zero_and_weights(sphere_t, ellipsoid_t):
    for t, area in ((sphere_t, 4 * math.pi), (ellipsoid_t, None)):
        s = 0.08 * t.equivalent_diameter
        ls = t.levelset
        verts, faces, _, _ = measure.marching_cubes(np.asarray(ls.phi), 0.0)
        verts = ls.origin + ls.spacing * verts
        d, _ = cKDTree(t.nodes).query(verts)
        # every surface point within s / 2 of a node (so neighbour spacing <= s < d / 10)
        assert d.max() <= 0.5 * s
        phi, _ = ls.evaluate(t.nodes)
        assert np.max(np.abs(phi)) < 1e-3 * ls.spacing
        if area is not None:
            assert t.node_weights.sum() == pytest.approx(area, rel=1e-2)
        assert np.all(t.node_weights > 0)
    assert sphere_t.kind == "sphere"
    assert sphere_t.volume == pytest.approx(4 / 3 * math.pi, rel=1e-15)
    np.testing.assert_allclose(sphere_t.inertia, 0.4 * sphere_t.volume * np.eye(3), rtol=1e-15)
    # ellipsoid area (Knud Thomsen's formula, 1 % accurate) vs node weights
    a, b, c, p = 2.0, 1.5, 1.0, 1.6075
    area = 4 * math.pi * (((a * b) ** p + (a * c) ** p + (b * c) ** p) / 3) ** (1 / p)
    assert ellipsoid_t.node_weights.sum() == pytest.approx(area, rel=2e-2)


def test_template_arrays_readonly_and_float32(ellipse_t):
    for arr in (ellipse_t.nodes, ellipse_t.node_weights, ellipse_t.inertia,
                ellipse_t.levelset.phi):
        with pytest.raises(ValueError):
            arr[...] = 0
    assert ellipse_t.nodes.flags.c_contiguous and ellipse_t.nodes.dtype == np.float64
    t32 = ellipse_t.with_dtype(np.float32)
    assert t32.levelset.phi.dtype == np.float32
    assert t32.volume == ellipse_t.volume and t32.nodes is ellipse_t.nodes
    assert ellipse_t.levelset.phi.dtype == np.float64


# ------------------------------------------------------------------------------------------
# validation
# ------------------------------------------------------------------------------------------


def two_discs():
    ls = shapes.disc(1.0, cells_across=20)
    x = shapes._grid_coords(ls.origin, ls.shape, ls.spacing)
    d = np.minimum(np.linalg.norm(x - [0.5, 0], axis=1), np.linalg.norm(x + [0.5, 0], axis=1))
    return LevelSet((d - 0.3).reshape(ls.shape), ls.origin, ls.spacing)


@pytest.mark.parametrize(
    "call, word",
    [
        (lambda: GrainTemplate.from_levelset(two_discs()), "separate"),
        (lambda: GrainTemplate.from_levelset(shapes.disc(1.0, cells_across=10, margin=1)),
         "border"),
        (lambda: GrainTemplate.from_levelset(np.zeros((3, 3))), "ls"),
        (lambda: GrainTemplate.from_levelset(shapes.disc(1.0, cells_across=10),
                                             node_spacing=-1.0), "node_spacing"),
        (lambda: GrainTemplate.from_levelset(shapes.disc(1.0, cells_across=10),
                                             heaviside_eps_cells=0.0), "heaviside_eps_cells"),
        (lambda: disc_template(0.0), "radius"),
        (lambda: pack_templates([]), "templates"),
        (lambda: pack_templates([disc_template(1.0, cells_across=10),
                                 sphere_template(1.0, cells_across=8)]), "dims"),
        (lambda: disc_template(1.0, cells_across=10).with_dtype(np.int64), "dtype"),
    ],
)
def test_bad_inputs_name_the_parameter(call, word):
    with pytest.raises(ValueError, match=word):
        call()


# ------------------------------------------------------------------------------------------
# bank
# ------------------------------------------------------------------------------------------


def random_points(ls, n, rng):
    lo = ls.origin
    hi = ls.origin + ls.spacing * (np.array(ls.shape) - 1)
    pad = 0.3 * (hi - lo)  # some outside the grid
    pts = rng.uniform(lo - pad, hi + pad, size=(n, ls.dim))
    pts[:5] = lo  # on the lower grid corner
    return pts


def test_pack_templates_round_trip_2d(ellipse_t):
    temps = [disc_template(0.5, cells_across=20), ellipse_t,
             GrainTemplate.from_levelset(shapes.rounded_polygon((5, 1.0), 0.2, cells_across=30))]
    bank = pack_templates(temps)
    assert isinstance(bank, TemplateBank) and bank.dim == 2 and bank.n_templates == 3
    assert bank.phi_flat.dtype == np.float64 and bank.phi_offset.dtype == np.int64
    assert bank.phi_shape.shape == (3, 3) and np.all(bank.phi_shape[:, 2] == 1)
    np.testing.assert_array_equal(bank.is_disc, [True, False, False])
    assert bank.disc_radius[0] == 0.5 and np.isnan(bank.disc_radius[1])
    rng = np.random.default_rng(1)
    for i, t in enumerate(temps):
        pts = random_points(t.levelset, 3000, rng)
        v_ref, g_ref = t.levelset.evaluate(pts)
        v, g = bank.evaluate(i, pts)
        np.testing.assert_allclose(v, v_ref, rtol=0, atol=1e-12)
        np.testing.assert_allclose(g, g_ref, rtol=0, atol=1e-12)
        assert np.any(v == OUTSIDE)
        o, c = bank.node_offset[i], bank.node_count[i]
        np.testing.assert_array_equal(bank.node_flat[o:o + c], t.nodes)
        np.testing.assert_array_equal(bank.node_weight_flat[o:o + c], t.node_weights)
        n = t.levelset.phi.size
        np.testing.assert_array_equal(bank.phi_flat[bank.phi_offset[i]:bank.phi_offset[i] + n],
                                      t.levelset.phi.ravel())
        assert bank.inertia[i, 0, 0] == t.inertia[0, 0]
        assert bank.inertia_inv[i, 0, 0] == pytest.approx(1.0 / t.inertia[0, 0])
        assert bank.volume[i] == t.volume and bank.radius[i] == t.radius
    with pytest.raises(ValueError):
        bank.phi_flat[0] = 1.0


def test_pack_templates_round_trip_3d_and_float32(sphere_t, ellipsoid_t):
    temps = [sphere_t, ellipsoid_t]
    bank = pack_templates(temps)
    rng = np.random.default_rng(2)
    for i, t in enumerate(temps):
        pts = random_points(t.levelset, 3000, rng)
        v_ref, g_ref = t.levelset.evaluate(pts)
        v, g = bank.evaluate(i, pts)
        np.testing.assert_allclose(v, v_ref, rtol=0, atol=1e-12)
        np.testing.assert_allclose(g, g_ref, rtol=0, atol=1e-12)
        np.testing.assert_allclose(bank.inertia_inv[i] @ bank.inertia[i], np.eye(3), atol=1e-12)
        np.testing.assert_array_equal(bank.phi_origin[i], t.levelset.origin)
    assert bank.phi_flat.dtype == np.float64
    mixed = pack_templates([sphere_t.with_dtype(np.float32), ellipsoid_t])
    assert mixed.phi_flat.dtype == np.float64
    b32 = pack_templates([t.with_dtype(np.float32) for t in temps])
    assert b32.phi_flat.dtype == np.float32
    pts = random_points(sphere_t.levelset, 2000, rng)
    v_ref, g_ref = sphere_t.with_dtype(np.float32).levelset.evaluate(pts)
    v, g = b32.evaluate(0, pts)
    np.testing.assert_allclose(v, v_ref, rtol=0, atol=1e-12)
    np.testing.assert_allclose(g, g_ref, rtol=0, atol=1e-12)
