"""examples/ch2_critical_state.py at the suite's size: 100 discs (periodic cell, seed 1) sheared
to 25 % axial strain at mu = 0.1, 0.5 and 0.9 -- a sample small enough for the suite that
reaches critical state at each mu -- and the thesis' Chapter 2 outcomes on it.

The bands are not picked: SEED_STD are the standard deviations over seeds 0-4 of this very
configuration (`python examples/ch2_critical_state.py --smoke --seeds 0 1 2 3 4`, printed into
docs/diagnostics.md, "The suite's critical-state sample"), and PHI_CV_400 the 400-disc means over
seeds 0-2 (`python examples/ch2_friction_sweep.py --seeds 0 1 2 --mus 0.1 0.3 0.5 0.7 0.9`,
docs/diagnostics.md). A claim holds when it holds by more than K = 3 of those deviations.
"""

import numpy as np
import pytest

K = 3.0
#: std over seeds 0-4 at this size (the --smoke --seeds run)
SEED_STD = {"phi_cv": {0.1: None, 0.5: None, 0.9: None}}
#: the 400-disc means over seeds 0-2 (periodic cell)
PHI_CV_400 = {0.1: None, 0.5: None, 0.9: None}


@pytest.fixture(scope="module")
def rows(example):
    ex = example("ch2_critical_state")
    assert ex.config["n"] == 100 and ex.config["mus"] == (0.1, 0.5, 0.9) and ex.config["seed"] == 1
    return {r["mu"]: r for r in ex.out["rows"]}


def test_each_mu_reaches_critical_state(rows):
    for mu, r in rows.items():
        assert r["cs_found"], mu
        assert r["strain_at_cs"] < 0.9 * r["equivalent_strain_final"], mu


def test_sliding_at_critical_state_falls_with_mu(rows):
    """Fig. 2.14, 4th row: the fewer contacts slide the higher mu (thesis ~22 / 4 / 2 %)."""
    s = [rows[mu]["sliding_cs"] for mu in (0.1, 0.5, 0.9)]
    assert s[0] > s[1] > s[2] > 0


def test_eq_2_12_residual_falls_after_the_onset(rows):
    """Eq. 2.11-2.12: A = sum |d| u_t_dot approaches B = sum |d| delta_dot u_r once the volume
    stops changing, so the normalized residual |A - B|/(|A| + |B|) is smaller after the onset
    (means over the evaluations before and after it)."""
    for mu, r in rows.items():
        assert r["cs_criterion_abs_cs"] < r["cs_criterion_abs_pre"], mu


def test_residual_friction_independent_of_mu_above_04(rows):
    """Fig. 2.11: Phi_cv(0.9) - Phi_cv(0.5) within K standard deviations of the difference of
    two independent tests (sqrt(2) x the seed std), while Phi_cv(0.1) lies clearly below."""
    s = np.hypot(SEED_STD["phi_cv"][0.5], SEED_STD["phi_cv"][0.9])
    assert abs(rows[0.9]["phi_cv"] - rows[0.5]["phi_cv"]) <= K * s
    s01 = np.hypot(SEED_STD["phi_cv"][0.1], SEED_STD["phi_cv"][0.5])
    assert rows[0.5]["phi_cv"] - rows[0.1]["phi_cv"] > K * s01


@pytest.mark.parametrize("mu", [0.1, 0.5, 0.9])
def test_phi_cs_within_the_400_disc_band(rows, mu):
    """Phi_cs of the small sample within K seed deviations (of the small sample) of the 400-disc
    mean: the small sample is the same material, only noisier."""
    assert abs(rows[mu]["phi_cv"] - PHI_CV_400[mu]) <= K * SEED_STD["phi_cv"][mu]
