"""Chart shapes of prescribed sphericity and roundness (rve.grains.synthetic.chart_shape)."""

from __future__ import annotations

import pytest

from rve import grains as G
from rve.grains import chart_shape


@pytest.mark.parametrize("s,r", [(0.5, 0.3), (0.7, 0.6), (0.9, 0.4), (0.6, 1.0), (0.8, 0.2)])
def test_chart_shape_hits_targets(s, r):
    ls = chart_shape(s, r)
    d = G.describe(ls, smoothing=0.0)  # exact level sets: the corners are resolved at one cell
    assert d.sphericity == pytest.approx(s, abs=0.01)
    assert d.roundness == pytest.approx(r, abs=0.035)
    assert d.regularity == pytest.approx(0.5 * (s + r), abs=0.025)
