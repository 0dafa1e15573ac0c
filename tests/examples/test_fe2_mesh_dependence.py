"""The measures of examples/fe2_mesh_dependence.py against values derived on paper (the runs
themselves are the example's; their numbers are in docs/localization.md)."""

import math

import numpy as np
import pytest

from example_runs import load_example

md = load_example("fe2_mesh_dependence")


def _diagonal_band(n=10, h=0.01, e=1e-3):
    """n x n square cells of side h; the cells on the diagonal strain by (-e, +e, 0), the others by
    1 % of it (so the median is finite)."""
    i, j = np.meshgrid(np.arange(n), np.arange(n), indexing="ij")
    centroids = np.column_stack([(i.ravel() + 0.5) * h, (j.ravel() + 0.5) * h])
    volume = np.full(n * n, h * h)
    eps = np.tile([-0.01 * e, 0.01 * e, 0.0], (n * n, 1))
    on = (i == j).ravel()
    eps[on] = [-e, e, 0.0]
    return centroids, volume, eps, n * h, int(on.sum())


def test_band_width_of_a_diagonal_row_of_cells():
    # the band's area over its length across the specimen: n h^2 cos(45 deg) / (n h) = h / sqrt 2;
    # the zero-extension lines of (-e, +e, 0) are at +-45 deg, the one along the row is +45
    h = 0.01
    c, v, eps, lx, n_on = _diagonal_band(h=h)
    out = md.band_width(c, v, eps, lx, threshold=2.0)
    assert out["n_band"] == n_on
    assert out["angle"] == pytest.approx(45.0, abs=1e-9)
    assert out["width_mm"] == pytest.approx(1e3 * h / math.sqrt(2), rel=1e-12)


def test_no_band_gives_no_width():
    c, v, eps, lx, _ = _diagonal_band()
    eps[:] = [-1e-3, 1e-3, 0.0]  # uniform: nothing above twice the median
    assert math.isnan(md.band_width(c, v, eps, lx, threshold=2.0)["width_mm"])


def test_curve_distances_by_hand():
    coarse = {"q": [0.0, 2.0, 4.0, 3.0, 2.0], "peak": 2}
    fine = {"q": [0.0, 2.0, 5.0, 2.0, 1.0, 7.0]}  # one step longer: only the common steps count
    # from the coarse peak on: |5-4|, |2-3|, |1-2| -> 1, over the peak 4 -> 25 %
    assert md.curve_distance(coarse, fine) == pytest.approx(25.0)
    # after the first step: differences 0, 1, -1, -1 -> RMS sqrt(3/4), over the peak 4
    assert md.curve_rms(coarse, fine) == pytest.approx(100 * math.sqrt(0.75) / 4)
