"""The Chapter 3 morphology study (examples/ch3_morphology_study.py) at its smoke size.

Two chart shapes, the least regular (S 0.5, R 0.1: an elongated angular hexagon) and the most
regular (a disc), each brought to critical state at two pressures. The thesis' trend that could
fail here: the critical-state friction angle drops as the regularity grows (Sec. 3.4: about
27 -> 16 degrees over rho 0.2 -> 0.9 for idealized grains). Also: the measured descriptors sit
where the chart put them, the critical state lines are finite, and the angular grains stay looser
at critical state than the discs.
"""

import math

import numpy as np
import pytest


def test_smoke_number_phi_cs_drops_with_regularity(example):
    ex = example("ch3_morphology_study")
    out = ex.out
    lo, hi = ex.module.SMOKE_RANGE
    assert lo <= out["number"] <= hi, out["number"]
    assert out["decreasing"]["Phi_cs"]


def test_shapes_are_where_the_chart_put_them(example):
    out = example("ch3_morphology_study").out
    least, most = out["rows"]
    assert least["S"] == pytest.approx(0.5, abs=0.02) and least["R"] < 0.2
    assert most["S"] > 0.99 and most["R"] > 0.99
    assert least["rho"] < 0.35 and most["rho"] > 0.99


def test_critical_state_lines_are_finite_and_physical(example):
    out = example("ch3_morphology_study").out
    for r in out["rows"]:
        assert math.isfinite(r["lambda"]) and math.isfinite(r["Gamma"])
        # |lambda| small: two pressures and 80 grains resolve neither its sign nor the trend
        # (the sample's e_cs fluctuates by about +/- 0.01; the full size is in docs/morphology.md)
        assert abs(r["lambda"]) < 0.15
        assert 0.1 < r["e_100"] < 0.5  # void ratio of a dense 2D packing at p = 100
        assert np.all(r["p_cs"] > 0) and 5.0 < r["Phi_cs"] < 50.0
    # the angular, elongated grains stay looser at critical state than the discs
    assert out["rows"][0]["e_100"] > out["rows"][1]["e_100"]
