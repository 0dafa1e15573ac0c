"""Time-series criteria of a test: peak, critical-state onset, rates, smoothed dilation, summary.

Pure functions of the series a tracker or :func:`rve.diagnostics.studies.run_biaxial` records
(equivalent strain, volumetric strain, friction angle, ...); the definitions are in
docs/diagnostics.md.
"""

from __future__ import annotations

import math

import numpy as np

from .knobs import DiagnosticKnobs

__all__ = [
    "detect_peak",
    "detect_critical_state",
    "rates",
    "dilation_series",
    "moving_average",
    "summarize_test",
]


def detect_peak(values, drop) -> int:
    """Index of the series' maximum if a later value lies at least ``drop`` below it, else -1."""
    v = np.asarray(values, float)
    if v.size < 2:
        return -1
    k = int(np.nanargmax(v))
    return k if np.nanmin(v[k:]) <= v[k] - drop else -1


def _slope(x, y) -> float:
    x = np.asarray(x, float) - np.mean(x)
    den = float(np.sum(x * x))
    return float(np.sum(x * (np.asarray(y, float) - np.mean(y))) / den) if den > 0 else float("nan")


def _cs_window_ok(eps_s, phi, eps_v, end, knobs: DiagnosticKnobs, after=0) -> int:
    """Start index of the window ending at ``end`` if it satisfies the critical-state criterion."""
    w = knobs.cs_window
    if end < 0 or eps_s[end] - eps_s[0] < w:
        return -1
    s = int(np.searchsorted(eps_s, eps_s[end] - w, side="right")) - 1
    s = max(s, 0)
    if s < after or end - s + 1 < knobs.cs_min_points:
        return -1
    x = eps_s[s : end + 1]
    if abs(_slope(x, phi[s : end + 1])) * w > knobs.cs_friction_tol_deg:
        return -1
    if abs(_slope(x, eps_v[s : end + 1])) > knobs.cs_dilatancy_tol:
        return -1
    return s


def detect_critical_state(eps_s, phi, eps_v, knobs: DiagnosticKnobs | None = None, after_peak=True) -> int:
    """Onset (index) of critical state in a test's time series, or -1.

    Criterion: the first window of equivalent strain ``cs_window`` (ending at a sample, starting
    at or after the friction peak when ``after_peak`` and a peak exists) over which both the
    least-squares drift of the friction angle (|dPhi/deps_s| x window) is at most
    ``cs_friction_tol_deg`` and the dilatancy |d eps_v / d eps_s| is at most
    ``cs_dilatancy_tol``. The onset is the window's start. eps_s must be non-decreasing. With
    ``cs_smoothing`` > 1 the peak and the windows are those of the centred moving averages of
    phi and eps_v over that many samples.
    """
    kn = knobs or DiagnosticKnobs()
    e = np.asarray(eps_s, float)
    p = np.asarray(phi, float)
    v = np.asarray(eps_v, float)
    if kn.cs_smoothing > 1:
        p = moving_average(p, kn.cs_smoothing)
        v = moving_average(v, kn.cs_smoothing)
    after = max(detect_peak(p, kn.peak_drop_deg), 0) if after_peak else 0
    for end in range(e.shape[0]):
        s = _cs_window_ok(e, p, v, end, kn, after)
        if s >= 0:
            return s
    return -1


def rates(t, values) -> np.ndarray:
    """Backward-difference rates of a series (NaN first), as the tracker computes them."""
    t = np.asarray(t, float)
    v = np.asarray(values, float)
    out = np.full(v.shape, np.nan)
    out[1:] = np.diff(v) / np.diff(t)
    return out


def dilation_series(eps_s, eps_v, window=0.01) -> np.ndarray:
    """Macro dilation angle [deg] from the least-squares slope d eps_v / d eps_s = 2 sin(psi)
    over a centred strain window (Eq. 2.9 smoothed)."""
    e = np.asarray(eps_s, float)
    v = np.asarray(eps_v, float)
    out = np.full(e.shape, np.nan)
    for k in range(e.shape[0]):
        m = np.abs(e - e[k]) <= 0.5 * window
        if m.sum() >= 3:
            out[k] = np.degrees(np.arcsin(np.clip(0.5 * _slope(e[m], v[m]), -1, 1)))
    return out


def moving_average(x, k=3) -> np.ndarray:
    """Centred moving average over k samples (NaNs ignored; ends use what is there)."""
    x = np.asarray(x, float)
    out = np.full(x.shape, np.nan)
    h = k // 2
    for i in range(x.shape[0]):
        seg = x[max(0, i - h) : i + h + 1]
        seg = seg[np.isfinite(seg)]
        if seg.size:
            out[i] = seg.mean()
    return out


def summarize_test(
    series: dict,
    knobs: DiagnosticKnobs | None = None,
    psi_key="dilation_angle_micro",
    smooth=3,
    residual_fraction=0.25,
) -> dict:
    """Peak friction, residual (critical-state) friction, maximum dilation of one test.

    series: arrays by output name (as ``run_biaxial`` returns), with equivalent_strain,
    volumetric_strain and friction_angle. Phi_cv is the mean friction angle from the
    critical-state onset on (``detect_critical_state``), or over the last ``residual_fraction`` of
    the test when no onset is found (``cs_found`` False). psi_max is the maximum of the
    ``smooth``-point moving average of ``psi_key`` (falling back to the windowed macro dilation).
    """
    kn = knobs or DiagnosticKnobs()
    es = np.asarray(series["equivalent_strain"], float)
    ev = np.asarray(series["volumetric_strain"], float)
    ph = np.asarray(series["friction_angle"], float)
    kp = int(np.nanargmax(ph))
    cs = detect_critical_state(es, ph, ev, kn)
    if cs >= 0:
        sl = slice(cs, None)
    else:
        sl = slice(int(math.floor((1 - residual_fraction) * es.shape[0])), None)
    psi = np.asarray(series[psi_key], float) if psi_key in series else dilation_series(es, ev)
    psi_s = moving_average(psi, smooth)
    out = {
        "phi_peak": float(ph[kp]),
        "strain_at_peak": float(es[kp]),
        "phi_cv": float(np.nanmean(ph[sl])),
        "psi_max": float(np.nanmax(psi_s)) if np.any(np.isfinite(psi_s)) else float("nan"),
        "cs_found": cs >= 0,
        "strain_at_cs": float(es[cs]) if cs >= 0 else float("nan"),
        "e_cs": float(np.nanmean(series["void_ratio"][sl])) if "void_ratio" in series else float("nan"),
        "p_cs": float(np.nanmean(series["p"][sl])) if "p" in series else float("nan"),
    }
    if "sliding_percentage" in series:
        out["sliding_cs"] = float(np.nanmean(np.asarray(series["sliding_percentage"], float)[sl]))
        out["sliding_max"] = float(np.nanmax(series["sliding_percentage"]))
    return out
