"""The template bank (rve.geometry.bank): packed arrays give the templates' own values."""

import numpy as np
import pytest

from rve import geometry
from rve.geometry import (
    OUTSIDE,
    GrainTemplate,
    TemplateBank,
    disc_template,
    pack_templates,
)


def random_points(ls, n, rng):
    lo = ls.origin
    hi = ls.origin + ls.spacing * (np.array(ls.shape) - 1)
    pad = 0.3 * (hi - lo)  # some outside the grid
    pts = rng.uniform(lo - pad, hi + pad, size=(n, ls.dim))
    pts[:5] = lo  # on the lower grid corner
    return pts


def test_pack_templates_round_trip_2d(ellipse_t):
    temps = [
        disc_template(0.5, cells_across=20),
        ellipse_t,
        GrainTemplate.from_levelset(geometry.rounded_polygon((5, 1.0), 0.2, cells_across=30)),
    ]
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
        np.testing.assert_array_equal(bank.node_flat[o : o + c], t.nodes)
        np.testing.assert_array_equal(bank.node_weight_flat[o : o + c], t.node_weights)
        n = t.levelset.phi.size
        np.testing.assert_array_equal(
            bank.phi_flat[bank.phi_offset[i] : bank.phi_offset[i] + n], t.levelset.phi.ravel()
        )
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
