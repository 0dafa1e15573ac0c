"""Surface nodes of templates (rve.geometry.nodes, App. B.4): on phi = 0, spacing, weights."""

import math

import numpy as np
import pytest
from scipy.spatial import cKDTree
from skimage import measure

from rve.geometry import (
    GrainTemplate,
)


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
