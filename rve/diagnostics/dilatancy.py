"""Stress-dilatancy relations of the thesis' Table 2.1: peak friction from dilation and Phi_cv."""

from __future__ import annotations

import math

import numpy as np

__all__ = ["STRESS_DILATANCY_MODELS", "THESIS_TABLE_2_1", "stress_dilatancy", "stress_dilatancy_table"]


STRESS_DILATANCY_MODELS = {
    "sawtooth": ("Phi_peak = psi_max + Phi_cv", lambda psi, cv: psi + cv),
    "taylor": (
        "tan Phi_peak = tan psi_max + tan Phi_cv",
        lambda psi, cv: math.degrees(math.atan(math.tan(math.radians(psi)) + math.tan(math.radians(cv)))),
    ),
    "bolton": ("Phi_peak = 0.8 psi_max + Phi_cv", lambda psi, cv: 0.8 * psi + cv),
}

#: The thesis' Table 2.1 as its printed errors attribute it (the reference text garbles the
#: table; see docs/diagnostics.md, "Table 2.1: which row is which mu"): mu -> (Phi_peak, Phi_cv,
#: psi_max) [deg] and the printed (sawtooth, Taylor on tangents, Bolton) errors [%]. The mu = 0.7
#: row is printed as 42.3 / 21.98 / 24.41 and reproduces the second error column; for mu = 0.3
#: Phi_peak = 25.64 and Phi_cv = 15.62 (OCR "15 (2") are printed, psi_max = 13.84 is the value
#: the first error column (14.9 / 9.58 / 4.11 %) implies (the printed 12.92 gives 11.3 % sawtooth).
THESIS_TABLE_2_1 = {
    0.3: {"angles": (25.64, 15.62, 13.84), "errors": (14.9, 9.58, 4.11)},
    0.7: {"angles": (42.3, 21.98, 24.41), "errors": (9.67, 5.77, 1.87)},
}


def stress_dilatancy(phi_peak, phi_cv, psi_max) -> dict:
    """Table 2.1: the peak friction predicted by the sawtooth, Taylor and Bolton relations (plane
    strain) from psi_max and Phi_cv, and their errors |predicted - Phi_peak| / Phi_peak [%]
    (``error_percent``) and on the tangents (``error_percent_tan``; the thesis' Table 2.1 quotes
    the Taylor relation's error this way: 5.77 % for its mu = 0.7 row)."""
    out = {}
    tp = math.tan(math.radians(phi_peak))
    for k, (_, f) in STRESS_DILATANCY_MODELS.items():
        pred = f(psi_max, phi_cv)
        out[k] = {
            "predicted": pred,
            "error_percent": 100.0 * abs(pred - phi_peak) / phi_peak,
            "error_percent_tan": 100.0 * abs(math.tan(math.radians(pred)) - tp) / tp,
        }
    return out


def stress_dilatancy_table(rows) -> tuple[list, str]:
    """rows: dicts with mu, phi_peak, phi_cv, psi_max. Returns (records, text table)."""
    recs = []
    lines = [
        f"{'mu':>5} {'Phi_peak':>9} {'Phi_cv':>7} {'psi_max':>8} "
        + " ".join(f"{k + ' err%':>13}" for k in STRESS_DILATANCY_MODELS)
    ]
    for r in rows:
        sd = stress_dilatancy(r["phi_peak"], r["phi_cv"], r["psi_max"])
        rec = dict(r)
        for k, v in sd.items():
            rec[k + "_error"] = v["error_percent"]
            rec[k + "_predicted"] = v["predicted"]
        recs.append(rec)
        lines.append(
            f"{r['mu']:5.2f} {r['phi_peak']:9.2f} {r['phi_cv']:7.2f} {r['psi_max']:8.2f} "
            + " ".join(f"{sd[k]['error_percent']:13.2f}" for k in STRESS_DILATANCY_MODELS)
        )
    means = (
        {k: float(np.mean([rec[k + "_error"] for rec in recs])) for k in STRESS_DILATANCY_MODELS}
        if recs
        else {}
    )
    if recs:
        lines.append(
            "mean errors: "
            + ", ".join(f"{k} {v:.2f} %" for k, v in means.items())
            + f"; best: {min(means, key=means.get)}"
        )
    return recs, "\n".join(lines)
