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


def _raw_levelset(r, mesh, cells_across):
    """radial_levelset without its one-body repair (the construction as it was before it)."""
    import sys

    mod = sys.modules["rve.grains.radial_levelset"]
    keep = mod.separate_zero_surfaces
    mod.separate_zero_surfaces = lambda ls: 1
    try:
        return G.radial_levelset(r, mesh, cells_across=cells_across)
    finally:
        mod.separate_zero_surfaces = keep


def test_one_body_keeps_the_largest_region_and_fills_cavities():
    from rve.grains.radial_levelset import _one_body

    sign = np.ones((9, 9))
    sign[1:6, 1:6] = -1.0  # the body, 25 cells ...
    sign[3, 3] = 1.0  # ... with a one-cell cavity
    sign[7, 7] = -1.0  # a detached one-cell piece
    expected = np.ones((9, 9))
    expected[1:6, 1:6] = -1.0
    np.testing.assert_array_equal(_one_body(sign), expected)


@pytest.mark.parametrize("seed", [4, 9])
def test_a_spike_that_falls_apart_is_cut_to_one_body(seed):
    """Log-normal radii (sigma 0.5) on the thesis mesh at 12 cells across: spikes thinner than a
    cell at their base fall apart on the grid into separate zero surfaces, which the node
    extraction refuses (as full-size examples/rve_clones_3d.py did on two clones). The repaired
    level set has one surface, extracts nodes, and its body is the grain's core."""
    from scipy import ndimage

    from rve.geometry.nodes import _nodes_3d, separate_zero_surfaces

    mesh = G.RadialMesh.thesis()
    r = np.exp(np.random.default_rng(seed).normal(0.0, 0.5, mesh.size))
    raw = _raw_levelset(r, mesh, 12)
    assert separate_zero_surfaces(raw) > 1
    with pytest.raises(ValueError, match="separate zero surfaces"):
        _nodes_3d(raw, 0.5 * raw.spacing)
    ls = G.radial_levelset(r, mesh, cells_across=12)
    assert separate_zero_surfaces(ls) == 1
    nodes, weights = _nodes_3d(ls, 0.5 * ls.spacing)
    assert len(nodes) > 0 and np.all(weights > 0)
    inside = np.asarray(ls.phi) < 0
    assert ndimage.label(inside)[1] == 1
    x = np.stack(np.meshgrid(*ls.grid_points(), indexing="ij"), axis=-1)
    dist = np.linalg.norm(x, axis=-1)
    assert inside[dist < 0.95 * r.min()].all()
    assert not inside[dist > r.max()].any()
    # only the detached pieces were cut (and grid cavities filled): the body is most of the grain
    raw_in = np.asarray(raw.phi) < 0
    assert np.sum(inside & ~raw_in) <= 0.01 * raw_in.sum()
    assert 0 < np.sum(raw_in & ~inside) < 0.05 * raw_in.sum()


@pytest.mark.parametrize("sigma,seed", [(0.3, 0), (0.3, 3)])
def test_a_grain_that_extracts_keeps_its_level_set_bit_for_bit(sigma, seed):
    """These fields give two face-connected inside regions at 12 cells across, but one zero
    surface of area >= a cell (the detached region is smaller): the node extraction takes them
    as they are, so the repair leaves them untouched (the reverted first fix, 8485ba6, cut them
    too and changed the smoke clones)."""
    from scipy import ndimage

    from rve.geometry.nodes import separate_zero_surfaces

    mesh = G.RadialMesh.thesis()
    r = np.exp(np.random.default_rng(0).normal(0.0, sigma, (seed + 1, mesh.size))[seed])
    raw = _raw_levelset(r, mesh, 12)
    assert ndimage.label(np.asarray(raw.phi) < 0)[1] == 2
    assert separate_zero_surfaces(raw) == 1
    ls = G.radial_levelset(r, mesh, cells_across=12)
    np.testing.assert_array_equal(np.asarray(ls.phi), np.asarray(raw.phi))
    np.testing.assert_array_equal(ls.origin, raw.origin)
    assert ls.spacing == raw.spacing
