"""rve.diagnostics.criteria on series built by hand, whose peak, critical-state onset, rates,
dilation angle and summary follow from the definitions on paper (docs/diagnostics.md).

The series sit on a grid of equivalent strain with step 2^-6 and a window of 2^-4 (four steps,
five samples), exact in binary, so the windows are the ones counted here. Least-squares slopes of
a window (x = step (-2 .. 2)) worked out once: a window that is flat but for one end sample
raised by dy has slope -0.2 dy / step; one with the end samples (-1, -2, -3, -3, -3) dy has
slope -0.5 dy / step.
"""

from __future__ import annotations

import numpy as np
import pytest

from rve.diagnostics import DiagnosticKnobs
from rve.diagnostics.criteria import (
    detect_critical_state,
    detect_peak,
    dilation_series,
    moving_average,
    rates,
    summarize_test,
)

STEP, W = 2.0**-6, 2.0**-4
N = 20
ES = STEP * np.arange(N)
#: friction angle: a plateau (0-4), a rise to the peak 35 at 7, a drop of 8 in one step, then flat
PHI = np.array([20.0] * 5 + [26.0, 32.0, 35.0] + [27.0] * (N - 8))
#: volumetric strain: none up to 8, then dilating by DV per step up to 10, then none
DV = 0.5 * STEP  # d eps_v / d eps_s = -0.5 over that stretch
EV = np.concatenate([np.zeros(8), -DV * np.arange(1, 4), np.full(N - 11, -3 * DV)])


def knobs(**kw):
    return DiagnosticKnobs(**{"cs_window": W, **kw})


def test_detect_peak():
    assert detect_peak([0.0, 1.0, 3.0, 2.5, 1.9], 1.0) == 2
    assert detect_peak([0.0, 1.0, 3.0, 2.5, 2.0], 1.0) == 2  # a drop of exactly `drop` counts
    assert detect_peak([0.0, 1.0, 3.0, 2.5, 1.9], 1.2) == -1  # not yet a peak
    assert detect_peak([0.0, 1.0, 3.0], 0.5) == -1  # the maximum is the last value
    assert detect_peak([np.nan, 1.0, 3.0, np.nan, 1.0], 1.0) == 2
    assert detect_peak([5.0], 0.0) == -1 and detect_peak([], 1.0) == -1
    assert detect_peak([3.0, 2.0], 1.0) == 0
    assert detect_peak(PHI, 1.0) == 7


def test_critical_state_onset_by_hand():
    """After the peak (7): [7, 11] has the friction drop (slope -0.2 x 8 / step: 6.4 deg over the
    window > 2); [8, 12] dilates at 0.25 and [9, 13] at 0.1 (> 0.05); [10, 14] is flat: onset 10."""
    assert detect_critical_state(ES, PHI, EV, knobs()) == 10
    assert detect_critical_state(ES, PHI, EV, knobs(cs_dilatancy_tol=0.11)) == 9  # 0.1 now passes
    assert detect_critical_state(ES, PHI, EV, knobs(cs_dilatancy_tol=0.3)) == 8
    assert detect_critical_state(ES, PHI, EV, knobs(cs_dilatancy_tol=0.3, cs_friction_tol_deg=6.0)) == 8
    # [7, 11]: 6.4 deg of drift, dilatancy 0.4 (end samples (0, -1, -2, -3, -3) DV: slope -0.8 DV / step)
    assert detect_critical_state(ES, PHI, EV, knobs(cs_dilatancy_tol=0.41, cs_friction_tol_deg=6.5)) == 7
    assert detect_critical_state(ES, PHI, EV, knobs(cs_dilatancy_tol=0.41, cs_friction_tol_deg=6.3)) == 8
    assert detect_critical_state(ES, PHI, EV, knobs(cs_dilatancy_tol=0.39, cs_friction_tol_deg=6.5)) == 8
    # the plateau before the peak is a window that passes: found only when not required after the peak
    assert detect_critical_state(ES, PHI, EV, knobs(), after_peak=False) == 0
    # no peak yet (the drop is below peak_drop_deg): the search starts at 0
    assert detect_critical_state(ES, PHI, EV, knobs(peak_drop_deg=9.0)) == 0
    assert detect_critical_state(ES[:8], PHI[:8], EV[:8], knobs()) == 0  # the maximum is last: no peak
    # every window holds 5 samples: a minimum of 6 finds none, of 5 the same onset
    assert detect_critical_state(ES, PHI, EV, knobs(cs_min_points=6)) == -1
    assert detect_critical_state(ES, PHI, EV, knobs(cs_min_points=5)) == 10
    # a test shorter than one window has no onset; a window of exactly the test's span is one
    assert detect_critical_state(ES[:4], PHI[:4], EV[:4], knobs(), after_peak=False) == -1
    assert detect_critical_state(ES[:5], PHI[:5], EV[:5], knobs(), after_peak=False) == 0
    assert detect_critical_state(ES[10:15], PHI[10:15], EV[10:15], knobs(), after_peak=False) == 0
    # a friction angle drifting by exactly the tolerance over the window passes, a little more fails
    drift = 2.0 / W
    assert detect_critical_state(ES[:5], 30 + drift * ES[:5], EV[:5], knobs(), after_peak=False) == 0
    assert detect_critical_state(ES[:5], 30 + 1.01 * drift * ES[:5], EV[:5], knobs(), after_peak=False) == -1
    assert detect_critical_state(ES[:5], PHI[:5], 0.05 * ES[:5], knobs(), after_peak=False) == 0
    assert detect_critical_state(ES[:5], PHI[:5], -0.0501 * ES[:5], knobs(), after_peak=False) == -1
    # the windows are spans of strain, not absolute strains: a test starting at eps_s = 0.5 is the same
    assert detect_critical_state(ES + 0.5, PHI, EV, knobs()) == 10
    assert detect_critical_state(ES[:4] + 0.5, PHI[:4], EV[:4], knobs(), after_peak=False) == -1


def test_critical_state_default_knobs_and_window_start():
    """Default knobs (window 0.05) on a grid of step 0.01: a window ending at sample e starts at the
    last sample at or before eps_s[e] - 0.05 (a flat series: onset 0, found with the first window
    spanning 0.05)."""
    es = 0.01 * np.arange(12) + 1e-9 * np.arange(12)  # strictly past each window edge
    flat = np.full(12, 30.0)
    assert detect_critical_state(es, flat, np.zeros(12)) == 0
    phi = flat.copy()
    phi[:3] = [40.0, 38.0, 34.0]  # a peak at 0, then a drop: the windows start at or after 0
    assert detect_critical_state(es, phi, np.zeros(12)) == 2 + 1


def test_rates_and_moving_average():
    np.testing.assert_array_equal(rates([0.0, 1.0, 3.0], [0.0, 2.0, 8.0]), [np.nan, 2.0, 3.0])
    np.testing.assert_array_equal(moving_average([1.0, np.nan, 3.0, 5.0]), [1.0, 2.0, 4.0, 4.0])
    np.testing.assert_array_equal(moving_average([1.0, 2.0, 6.0], k=1), [1.0, 2.0, 6.0])
    np.testing.assert_array_equal(
        moving_average([1.0, 2.0, 6.0, 7.0, 9.0], k=5), [3.0, 4.0, 5.0, 6.0, 22.0 / 3]
    )
    assert np.all(np.isnan(moving_average([np.nan, np.nan])))


def test_dilation_series_is_the_angle_of_a_linear_dilation():
    """eps_v = 2 sin(psi) eps_s gives psi everywhere a window holds 3 samples (the ends too, with
    half the window); a window narrower than a step holds one sample: NaN."""
    psi = 10.0
    ev = 2 * np.sin(np.radians(psi)) * ES
    out = dilation_series(ES, ev, window=W)
    np.testing.assert_allclose(out, psi, rtol=1e-12)
    ev2 = np.concatenate([np.zeros(10), 2 * np.sin(np.radians(-20.0)) * (ES[10:] - ES[10])])
    out2 = dilation_series(ES, ev2, window=W)
    np.testing.assert_allclose(out2[:8], 0.0, atol=1e-12)
    np.testing.assert_allclose(out2[12:], -20.0, rtol=1e-12)
    assert np.all(np.isnan(dilation_series(ES, ev, window=0.5 * STEP)))
    np.testing.assert_allclose(dilation_series(ES, 4.0 * ES, window=W), 90.0)  # clipped: sin psi = 1
    np.testing.assert_allclose(dilation_series(ES, -4.0 * ES, window=W), -90.0)  # and at -1
    # samples at one strain (a window with no strain span): no slope, NaN
    assert np.all(np.isnan(dilation_series(np.zeros(5), np.arange(5.0), window=W)))


def test_summarize_test_by_hand():
    void = np.linspace(0.3, 0.2, N)
    p = np.linspace(100.0, 120.0, N)
    psi = np.array([0.0] * 8 + [3.0, 9.0, 6.0] + [0.0] * (N - 11))
    sliding = np.linspace(0.0, 19.0, N)
    series = {
        "equivalent_strain": ES,
        "volumetric_strain": EV,
        "friction_angle": PHI,
        "void_ratio": void,
        "p": p,
        "dilation_angle_micro": psi,
        "sliding_percentage": sliding,
    }
    s = summarize_test(series, knobs())
    assert s["phi_peak"] == 35.0 and s["strain_at_peak"] == ES[7]
    assert s["cs_found"] and s["strain_at_cs"] == ES[10]
    assert s["phi_cv"] == 27.0
    assert s["e_cs"] == pytest.approx(void[10:].mean()) and s["p_cs"] == pytest.approx(p[10:].mean())
    assert s["psi_max"] == pytest.approx(6.0)  # 3-point average (3 + 9 + 6) / 3 at sample 9
    assert summarize_test(series, knobs(), smooth=1)["psi_max"] == 9.0
    assert s["sliding_cs"] == pytest.approx(sliding[10:].mean()) and s["sliding_max"] == 19.0
    # a test at critical state from its first sample (no peak): the onset is sample 0
    flat = {
        "equivalent_strain": ES,
        "volumetric_strain": np.zeros(N),
        "friction_angle": np.full(N, 30.0),
        "void_ratio": void,
    }
    s0 = summarize_test(flat, knobs())
    assert s0["cs_found"] and s0["strain_at_cs"] == 0.0 and s0["e_cs"] == pytest.approx(void.mean())
    # no critical state: the residual is the mean over the last quarter, floor(0.75 N) on
    s2 = summarize_test(series, knobs(cs_min_points=6))
    assert not s2["cs_found"] and np.isnan(s2["strain_at_cs"])
    assert s2["e_cs"] == pytest.approx(void[15:].mean())
    assert summarize_test(series, knobs(cs_min_points=6), residual_fraction=0.5)["p_cs"] == pytest.approx(
        p[10:].mean()
    )
    # without the micro dilation angle: the windowed macro one (0 outside the dilating stretch)
    bare = {k: series[k] for k in ("equivalent_strain", "volumetric_strain", "friction_angle")}
    s3 = summarize_test(bare, knobs())
    assert np.isnan(s3["psi_max"])  # its default window, 0.01, holds one sample of this grid
    es = 1e-3 * np.arange(200)
    fine = {
        "equivalent_strain": es,
        "friction_angle": np.full(200, 30.0),
        "volumetric_strain": 2 * np.sin(np.radians(-5.0)) * es
        + 2 * np.sin(np.radians(12.0)) * np.maximum(es - 0.1, 0),
    }
    assert summarize_test(fine, knobs())["psi_max"] == pytest.approx(
        7.0, abs=0.1
    )  # asin(sin 12 - sin 5) = 7.0
    assert np.isnan(s3["e_cs"]) and np.isnan(s3["p_cs"]) and "sliding_cs" not in s3
    assert np.isnan(summarize_test({**bare, "dilation_angle_micro": np.full(N, np.nan)}, knobs())["psi_max"])


def test_smoothing_one_is_the_raw_criterion_and_smoothing_sees_through_a_late_jump():
    """cs_smoothing = 1 is the raw criterion; with 3 the detector runs on the centred 3-point
    means. A late one-sample jump to 39 (above the peak 35) makes that sample the raw maximum:
    the raw detector looks for a window after it (sample 16) and finds none. The 3-point means
    are 31.33 at the peak (32 + 35 + 27) / 3 and 31.0 about the jump (27 + 39 + 27) / 3, so the
    smoothed peak stays at 7 and the window 10-14 (27 throughout, no dilation from 11 on in the
    means but the one step 10 -> 11 of DV / 3) is the onset."""
    assert detect_critical_state(ES, PHI, EV, knobs(cs_smoothing=1)) == detect_critical_state(
        ES, PHI, EV, knobs()
    )
    phi = PHI.copy()
    phi[16] = 39.0
    kw = {"cs_friction_tol_deg": 6.0}
    assert detect_critical_state(ES, phi, EV, knobs(**kw)) == -1
    assert np.argmax(moving_average(phi, 3)) == 7
    assert detect_critical_state(ES, phi, EV, knobs(cs_smoothing=3, **kw)) == 10


def test_for_sample_scales_the_tolerances_by_the_root_of_the_size_ratio():
    d = DiagnosticKnobs()
    k = DiagnosticKnobs.for_sample(100)
    assert k.cs_friction_tol_deg == pytest.approx(d.cs_friction_tol_deg * np.sqrt(14.38))
    assert k.cs_dilatancy_tol == pytest.approx(d.cs_dilatancy_tol * np.sqrt(14.38))
    assert k.cs_smoothing == 3 and k.cs_window == d.cs_window and k.peak_drop_deg == d.peak_drop_deg
    big = DiagnosticKnobs.for_sample(5000, smoothing=1)
    assert big.cs_friction_tol_deg == d.cs_friction_tol_deg and big.cs_smoothing == 1
    assert DiagnosticKnobs.for_sample(400, cs_window=0.1).cs_window == 0.1
    with pytest.raises(ValueError, match="n_grains"):
        DiagnosticKnobs.for_sample(0)
    with pytest.raises(ValueError, match="cs_smoothing"):
        DiagnosticKnobs(cs_smoothing=0)
