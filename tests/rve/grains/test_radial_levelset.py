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
