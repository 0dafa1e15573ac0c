"""The morphological DNA (rve.grains.dna) of synthetic parents."""

from __future__ import annotations

import numpy as np


def test_dna_shapes(dna2d):
    n, m = dna2d.n, dna2d.mesh.size
    assert dna2d.radius.shape == dna2d.normalised.shape == (n, m)
    assert dna2d.principal_dimensions.shape == (n, 2)
    assert np.all(dna2d.aspect_ratio <= 1.0) and np.all(dna2d.normalised_std() > 0)
    np.testing.assert_allclose(dna2d.min_dimension, dna2d.principal_dimensions[:, -1])
