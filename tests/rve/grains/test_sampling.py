"""The cloning's random draws (rve.grains.sampling)."""

from __future__ import annotations

import numpy as np

from rve.grains.sampling import _balanced_picks


def test_balanced_picks_use_every_parent_equally():
    rng = np.random.default_rng(0)
    idx = _balanced_picks(7, 23, rng)
    counts = np.bincount(idx, minlength=7)
    assert idx.shape == (23,) and counts.min() == 3 and counts.max() == 4
