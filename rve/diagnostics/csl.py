"""The critical state line: the thesis' pressures and the least-squares fit.

e = Gamma - lambda log10(p / p_ref) through the critical states of a pressure sweep.
"""

from __future__ import annotations

import numpy as np

__all__ = ["CSL_PRESSURES_KPA", "csl_pressures", "fit_csl"]


CSL_PRESSURES_KPA = (8.7, 21.7, 43.5, 87.0, 174.0, 348.0, 696.0)


def csl_pressures(reference=100.0, at_kpa=87.0) -> tuple:
    """The thesis' CSL pressures scaled so that ``at_kpa`` maps to ``reference`` scene units."""
    return tuple(p * reference / at_kpa for p in CSL_PRESSURES_KPA)


def fit_csl(p, e, p_ref) -> dict:
    """Least-squares critical state line e = Gamma - lambda log10(p / p_ref)."""
    x = np.log10(np.asarray(p, float) / p_ref)
    y = np.asarray(e, float)
    A = np.vstack([np.ones_like(x), -x]).T
    (gamma, lam), *_ = np.linalg.lstsq(A, y, rcond=None)
    res = y - A @ np.array([gamma, lam])
    ss = float(np.sum((y - y.mean()) ** 2))
    return {
        "lambda": float(lam),
        "Gamma": float(gamma),
        "p_ref": float(p_ref),
        "r2": 1.0 - float(np.sum(res**2)) / ss if ss > 0 else 1.0,
    }
