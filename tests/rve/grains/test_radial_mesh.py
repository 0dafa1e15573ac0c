"""Radial meshes (rve.grains.radial_mesh): sizes, directions and grid layout."""

from __future__ import annotations

import numpy as np

from rve import grains as G


def test_radial_mesh_conventions():
    m = G.RadialMesh.thesis()
    assert m.name == "sphere-16x(8+poles)" and m.size == 16 * 8 + 2
    d = m.directions()
    np.testing.assert_allclose(np.linalg.norm(d, axis=1), 1.0)
    np.testing.assert_allclose(d[0], [0, 0, 1], atol=1e-12)
    np.testing.assert_allclose(d[-1], [0, 0, -1], atol=1e-12)
    grid = m.to_grid(np.arange(m.size))
    assert grid.shape == (10, 16) and np.all(grid[0] == 0) and np.all(grid[-1] == m.size - 1)
    m2 = G.RadialMesh(2, 32)
    assert m2.size == 32 and m2.name == "polar-32"
