"""The Chapter 3 morphology study (examples/ch3_morphology_study.py) at its smoke size.

Two chart shapes, the least regular (S 0.5, R 0.1: an elongated angular hexagon) and the most
regular (a disc), each sheared at the lateral stresses 50 and 200 from its consolidated state
(80 grains, 20 % axial strain, seed 0). The thesis' trend that could fail here: the critical-state
friction angle drops as the regularity grows (Sec. 3.4: about 27 -> 16 degrees over
rho 0.2 -> 0.9 for idealized grains), and the angular grains stay looser than the discs.

The bounds are the smoke size's own seed scatter, not picked: ``SCATTER`` holds mean and sample
standard deviation over packing seeds 0-2 (``python benchmarks/smoke_seed_scatter.py ch3-json
--json RUN/ch3_morphology_study.json`` on the full run of docs/morphology.md, which contains the
smoke's configuration; its seeds 0 and 1 reproduce separate smoke runs to the last digit), and a
number must lie within ``K`` standard deviations of its mean. The seed-to-seed differences are a
sample's chaotic trajectory, the same scatter a change of the engine's arithmetic produces, so a
correct change stays inside and a broken contact law or servo leaves it. The "Phi_cs" of the
smoke size is the mean friction angle over the last quarter of the test: the critical-state window
of ``summarize_test`` is found in 1 of its 4 tests at seed 0, and one test (the angular shape at
lateral stress 200) has its largest friction angle inside that last quarter, so the smoke size's
Phi_cs is a late-test strength, not a critical state; the full run's critical states are in
docs/morphology.md.
"""

import math

import pytest

#: (mean, sample standard deviation) over packing seeds 0-2 at the smoke size (see the docstring)
SCATTER = {
    "phi_cs_drop": (11.68, 1.59),  # seeds 0-2: 11.87, 9.995, 13.16
    "Phi_cs_least": (31.86, 2.65),  # 31.2, 29.61, 34.77
    "Phi_cs_disc": (20.19, 1.24),  # 19.33, 19.61, 21.61
    "e_100_least": (0.2582, 0.0192),  # 0.2755, 0.2614, 0.2375
    "e_100_disc": (0.2273, 0.00582),  # 0.2206, 0.2315, 0.2297
}
K = 4.0  # half-width of a band in seed standard deviations (3 seeds: the sd itself is uncertain)


def _within(name, value):
    mean, sd = SCATTER[name]
    assert abs(value - mean) <= K * sd, f"{name} = {value:.4g}, seeds 0-2: {mean:.4g} +- {sd:.3g} (K = {K})"


def test_smoke_phi_cs_drops_with_regularity_within_the_seed_scatter(example):
    ex = example("ch3_morphology_study")
    out = ex.out
    least, most = out["rows"]
    _within("phi_cs_drop", out["number"])
    _within("Phi_cs_least", least["Phi_cs"])
    _within("Phi_cs_disc", most["Phi_cs"])
    # the trend itself, by a margin: the drop's band (mean - K sd = 5.3 deg) stays above zero
    assert out["number"] > 0.0 and out["decreasing"]["Phi_cs"]
    lo, hi = ex.module.SMOKE_RANGE
    assert lo <= out["number"] <= hi, out["number"]


def test_shapes_are_where_the_chart_put_them(example):
    out = example("ch3_morphology_study").out
    least, most = out["rows"]
    assert least["S"] == pytest.approx(0.5, abs=0.02) and least["R"] < 0.2
    assert most["S"] > 0.99 and most["R"] > 0.99
    assert least["rho"] < 0.35 and most["rho"] > 0.99


def test_angular_grains_stay_looser_at_critical_state(example):
    out = example("ch3_morphology_study").out
    least, most = out["rows"]
    _within("e_100_least", least["e_100"])
    _within("e_100_disc", most["e_100"])
    assert least["e_100"] > most["e_100"]  # at each of seeds 0-2 (by 0.055, 0.030, 0.008)
    for r in out["rows"]:
        assert math.isfinite(r["lambda"]) and math.isfinite(r["Gamma"])
        # lambda is not asserted: two pressures and 80 grains do not resolve it (docs/morphology.md)
