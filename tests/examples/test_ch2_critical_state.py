"""examples/ch2_critical_state.py at the suite's size: 100 discs (periodic cell, seed 1) sheared
to 40 % axial strain at mu = 0.1, 0.5 and 0.9 (40 increments, rate 0.05), scored with the
critical-state knobs of a 100-disc sample (``DiagnosticKnobs.for_sample(100)``: the thesis-size
tolerances times sqrt(1438 / 100), 3-point smoothing), and the thesis' Chapter 2 outcomes.

The sample reaches a detected critical state: with these knobs the onset was found in all 12
tests of the band seeds and in 15 of 15 over seeds 0-4 (with the default knobs, set for 1438
discs, in 11 of 15; at the old 25 % strain in 7 of 12). docs/diagnostics.md, "The suite's
critical-state sample".

The bands are not picked. SEEDS: means and standard deviations over seeds 0, 2, 3 and 4 of this
very configuration (not the test's seed 1; ``python examples/ch2_critical_state.py --smoke
--seeds 0 2 3 4``, printed into docs/diagnostics.md). REF_400: the full-size runs, Phi_cs of the
400-disc periodic friction sweep over seeds 0-2 scored with ``DiagnosticKnobs.for_sample(400)``
(``python examples/ch2_critical_state.py --reference OUT/p/ch2_friction_sweep_seeds.json``, the
same block of the docs). A value passes within K = 3 of the deviation that applies (a normal
draw outside it is a 1-in-370 event).
"""

import math

import pytest

K = 3.0
MUS = (0.1, 0.5, 0.9)
#: mean, std over seeds 0, 2, 3, 4 at this size (the --smoke --seeds run)
SEEDS = {
    "sliding_cs": {0.1: (44.2, 0.7), 0.5: (14.3, 0.9), 0.9: (7.1, 0.6)},
    "phi_cv": {0.1: (13.03, 0.99), 0.5: (18.22, 2.72), 0.9: (18.31, 3.08)},
    # the per-seed difference Phi_cs(0.9) - Phi_cs(0.5): mean, std over the same seeds
    "phi_cv_0.9_minus_0.5": (0.08, 4.87),
}
#: Phi_cs [deg] of the 400-disc periodic sweep, mean, std over seeds 0-2 (for_sample(400) knobs)
REF_400 = {0.1: (13.36, 0.99), 0.5: (17.43, 1.46), 0.9: (17.51, 1.17)}


@pytest.fixture(scope="module")
def rows(example):
    ex = example("ch2_critical_state")
    c = ex.config
    assert c["n"] == 100 and tuple(c["mus"]) == MUS and c["seed"] == 1 and c["size_knobs"]
    assert c["axial_strain"] == 0.40 and c["increments"] == 40 and c["strain_rate"] == 0.05
    return {r["mu"]: r for r in ex.out["rows"]}


@pytest.mark.parametrize("mu", MUS)
def test_the_sample_reaches_a_detected_critical_state(rows, mu):
    """An onset is found, and at least one full critical-state window of the criterion follows
    it before the end of the test (the state is held, not touched at the last sample)."""
    from rve.diagnostics import DiagnosticKnobs

    r = rows[mu]
    assert r["cs_found"]
    assert r["strain_at_cs"] + DiagnosticKnobs.for_sample(100).cs_window <= r["equivalent_strain_final"]


@pytest.mark.parametrize("mu", MUS)
def test_phi_cs_within_the_band_of_the_400_disc_runs(rows, mu):
    """Phi_cs of this draw within K of the 400-disc seed mean, the deviation being that of one
    100-disc draw about it: sqrt(sd_100^2 + sd_400^2) (7-10 deg wide at mu >= 0.5, where the
    100-disc seed scatter is about 3 deg; 4 deg at mu = 0.1)."""
    m4, s4 = REF_400[mu]
    s1 = SEEDS["phi_cv"][mu][1]
    assert abs(rows[mu]["phi_cv"] - m4) <= K * math.hypot(s1, s4)


def test_sliding_at_critical_state_falls_with_mu(rows):
    """Fig. 2.14, 4th row: the higher mu, the fewer contacts slide at critical state (thesis
    ~22 / 4 / 2 %); each step down is many seed deviations wide at this size."""
    s = [rows[mu]["sliding_cs"] for mu in MUS]
    assert s[0] > s[1] > s[2] > 0


@pytest.mark.parametrize("mu", MUS)
def test_sliding_at_critical_state_within_the_seed_band(rows, mu):
    m, sd = SEEDS["sliding_cs"][mu]
    assert abs(rows[mu]["sliding_cs"] - m) <= K * sd


@pytest.mark.parametrize("mu", MUS)
def test_eq_2_12_residual_falls_after_the_onset(rows, mu):
    """Eq. 2.11-2.12: A = sum |d| u_t_dot approaches B = sum |d| delta_dot u_r once the volume
    stops changing, so the mean |A - B|/(|A| + |B|) is smaller from the detected onset on than
    before it (12 of 12 band-seed tests, and seed 1's three, at this size)."""
    r = rows[mu]
    assert r["cs_criterion_abs_cs"] < r["cs_criterion_abs_pre"]


def test_phi_cs_does_not_depend_on_mu_above_0_4(rows):
    """The thesis: the residual strength no longer depends on mu above ~0.4. Phi_cs(0.9) -
    Phi_cs(0.5) of this draw within K of the seeds' standard deviation of that difference about
    zero. At 100 discs that deviation is 4.9 deg, so the band (about +/-15 deg) excludes only a
    gross dependence; the sharp check is on 400 discs (docs/diagnostics.md: over mu = 0.5-0.9 the
    400-disc Phi_cs means lie within 0.7 deg of each other, against seed deviations of 0.5-1.5)."""
    d = rows[0.9]["phi_cv"] - rows[0.5]["phi_cv"]
    assert abs(d) <= K * SEEDS["phi_cv_0.9_minus_0.5"][1]
