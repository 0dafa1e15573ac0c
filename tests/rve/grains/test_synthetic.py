"""Synthetic parents (rve.grains.synthetic): seeded, and as rounded as they say."""

from __future__ import annotations

import numpy as np
import pytest

from rve import geometry
from rve import grains as G


def test_synthetic_parents_seeded_and_truthful():
    a, info = G.synthetic_parents(12, dim=2, seed=5, cells_across=24, return_info=True)
    b = G.synthetic_parents(12, dim=2, seed=5, cells_across=24)
    c = G.synthetic_parents(12, dim=2, seed=6, cells_across=24)
    for x, y in zip(a, b):
        np.testing.assert_array_equal(x.phi, y.phi)
    assert any(x.shape != y.shape or not np.array_equal(x.phi, y.phi) for x, y in zip(a, c))
    # roundness measured vs the construction's truth (every corner has the rounding radius)
    meas = np.array([G.roundness(ls) for ls in a])
    true = np.array([i["rounding"] / G.inscribed_radius(ls) for ls, i in zip(a, info)])
    assert np.mean(np.abs(meas - np.minimum(true, 1.0))) < 0.05


def test_synthetic_parents_3d(parents3d):
    ds = G.describe_many(parents3d)
    assert all(0.05 < d.aspect_ratio <= 1.0 and 0 < d.roundness <= 1 for d in ds)
    assert all(d.dim == 3 for d in ds)


def test_parents_bad_inputs():
    with pytest.raises(ValueError, match="dim"):
        G.synthetic_parents(3, dim=4)
    with pytest.raises(ValueError, match="elongation"):
        G.synthetic_parents(3, elongation=(0.5, 1.5))
    with pytest.raises(ValueError, match="n_points"):
        G.synthetic_parents(3, n_points=(2, 3))
    with pytest.raises(ValueError, match="rounding"):
        geometry.convex_levelset(np.eye(3)[:, :2], -1.0, spacing=0.1)
