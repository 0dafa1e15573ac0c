"""examples/ch2_critical_state.py at the suite's size: 100 discs (periodic cell, seed 1) sheared
to 25 % axial strain at mu = 0.1, 0.5 and 0.9 (25 increments, rate 0.05), and the thesis'
Chapter 2 outcomes that a sample this small resolves.

The bands are not picked: SEEDS are the means and standard deviations over seeds 0, 2, 3 and 4
of this very configuration (not the test's seed 1; `python examples/ch2_critical_state.py
--smoke --seeds 0 2 3 4`, printed into docs/diagnostics.md, "The suite's critical-state
sample"), and PHI_CV_400 the 400-disc means over seeds 0-2 of the periodic sweep (`python
examples/ch2_friction_sweep.py --seeds 0 1 2 --mus 0.1 0.3 0.5 0.7 0.9`). A value passes within
K = 3 of those deviations.

What this size does not resolve (measured on the same four seeds, so not asserted): the
critical-state detector found an onset in only 7 of the 12 tests (the volume still swings at
the end: the slope d eps_v / d eps_s over the last quarter is +/-0.02-0.36), and the seed scatter
of Phi_cv, about 4 deg for mu >= 0.5, is too wide to test that Phi_cv stops depending on mu above
0.4; both are checked on the 400-disc runs of docs/diagnostics.md instead.
"""

import pytest

K = 3.0
#: mean, std over seeds 0, 2, 3, 4 at this size (the --smoke --seeds run)
SEEDS = {
    "sliding_cs": {0.1: (44.9, 2.2), 0.5: (12.6, 1.0), 0.9: (6.8, 0.7)},
    "phi_cv": {0.1: (14.25, 2.31), 0.5: (18.17, 4.35), 0.9: (18.65, 4.40)},
}
#: Phi_cv [deg], 400-disc means over seeds 0-2 (periodic sweep)
PHI_CV_400 = {0.1: 13.41, 0.5: 16.41, 0.9: 17.35}


@pytest.fixture(scope="module")
def rows(example):
    ex = example("ch2_critical_state")
    assert ex.config["n"] == 100 and ex.config["mus"] == (0.1, 0.5, 0.9) and ex.config["seed"] == 1
    assert ex.config["axial_strain"] == 0.25 and ex.config["strain_rate"] == 0.05
    return {r["mu"]: r for r in ex.out["rows"]}


def test_sliding_at_critical_state_falls_with_mu(rows):
    """Fig. 2.14, 4th row: the higher mu, the fewer contacts slide at the end of the test
    (thesis ~22 / 4 / 2 %); each step down is many seed deviations wide at this size."""
    s = [rows[mu]["sliding_cs"] for mu in (0.1, 0.5, 0.9)]
    assert s[0] > s[1] > s[2] > 0


@pytest.mark.parametrize("mu", [0.1, 0.5, 0.9])
def test_sliding_at_critical_state_within_the_seed_band(rows, mu):
    m, sd = SEEDS["sliding_cs"][mu]
    assert abs(rows[mu]["sliding_cs"] - m) <= K * sd


@pytest.mark.parametrize("mu", [0.5, 0.9])
def test_eq_2_12_residual_falls_after_the_onset(rows, mu):
    """Eq. 2.11-2.12: A = sum |d| u_t_dot approaches B = sum |d| delta_dot u_r once the volume
    stops changing, so the mean |A - B|/(|A| + |B|) is smaller from the onset on (the last
    quarter where none is detected) than before it. It held in 8 of 8 seed tests at mu = 0.5
    and 0.9; at mu = 0.1 in 3 of 4, so mu = 0.1 is not asserted at this size."""
    r = rows[mu]
    assert r["cs_criterion_abs_cs"] < r["cs_criterion_abs_pre"]


@pytest.mark.parametrize("mu", [0.1, 0.5, 0.9])
def test_phi_cs_within_the_400_disc_band(rows, mu):
    """Phi_cs of the small sample within K of its own seed deviations of the 400-disc mean: the
    same material, only noisier (a wide band at this size: 7-13 deg)."""
    assert abs(rows[mu]["phi_cv"] - PHI_CV_400[mu]) <= K * SEEDS["phi_cv"][mu][1]
