"""Radius fields -> signed-distance level sets (rve.grains.radial_levelset)."""

from __future__ import annotations

import numpy as np
import pytest

from rve import grains as G


@pytest.mark.parametrize("mesh", [G.RadialMesh(2, 64), G.RadialMesh.thesis()], ids=lambda m: m.name)
def test_radial_levelset_is_a_signed_distance(mesh):
    ls = G.radial_levelset(np.full(mesh.size, 1.0), mesh, cells_across=20)
    x = np.stack(np.meshgrid(*ls.grid_points(), indexing="ij"), axis=-1)
    exact = np.linalg.norm(x, axis=-1) - 1.0
    band = np.abs(exact) < 2 * ls.spacing
    err = np.abs(np.asarray(ls.phi) - exact) / ls.spacing
    assert err[band].max() < 0.06
    assert err.max() < 0.1


def test_radial_levelset_reproduces_a_parent(parents2d, dna2d):
    i = 3
    ls = G.radial_levelset(dna2d.radius[i], dna2d.mesh, cells_across=24)
    d = G.describe(ls, mesh=dna2d.mesh)
    ref = dna2d.descriptors[i]
    assert d.volume == pytest.approx(ref.volume, rel=0.02)
    assert d.aspect_ratio == pytest.approx(ref.aspect_ratio, rel=0.03)
    np.testing.assert_allclose(d.radius_field, ref.radius_field, rtol=0.03)


def test_one_body_keeps_the_largest_region_and_fills_cavities():
    from rve.grains.radial_levelset import _one_body

    sign = np.ones((9, 9))
    sign[1:6, 1:6] = -1.0  # the body, 25 cells ...
    sign[3, 3] = 1.0  # ... with a one-cell cavity
    sign[7, 7] = -1.0  # a detached one-cell piece
    expected = np.ones((9, 9))
    expected[1:6, 1:6] = -1.0
    np.testing.assert_array_equal(_one_body(sign), expected)


@pytest.mark.parametrize("seed", [0, 3])
def test_a_rough_radius_field_leaves_one_body(seed):
    """Log-normal radii (sigma 0.3) on the thesis mesh: where a spike is thinner than a cell its
    grid samples fall apart (2 regions at 12 cells across for both seeds before the fix)."""
    from scipy import ndimage

    mesh = G.RadialMesh.thesis()
    r = np.exp(np.random.default_rng(0).normal(0.0, 0.3, (seed + 1, mesh.size))[seed])
    ls = G.radial_levelset(r, mesh, cells_across=12)
    inside = np.asarray(ls.phi) < 0
    assert ndimage.label(inside)[1] == 1
    # the body kept is the grain: it holds the inscribed ball, nothing beyond the largest radius
    x = np.stack(np.meshgrid(*ls.grid_points(), indexing="ij"), axis=-1)
    dist = np.linalg.norm(x, axis=-1)
    assert inside[dist < 0.95 * r.min()].all()
    assert not inside[dist > r.max()].any()
