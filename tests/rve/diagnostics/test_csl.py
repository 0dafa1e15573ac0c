"""The critical state line fit and pressures (rve.diagnostics.csl) on an exact line."""

import numpy as np
import pytest

from rve import diagnostics as D


def test_csl_fit_and_pressures():
    p = np.array(D.csl_pressures(100.0))
    assert p[3] == pytest.approx(100.0) and p[0] == pytest.approx(10.0)
    e = 0.3 - 0.05 * np.log10(p / 100.0)
    fit = D.fit_csl(p, e, 100.0)
    assert (
        fit["lambda"] == pytest.approx(0.05)
        and fit["Gamma"] == pytest.approx(0.3)
        and fit["r2"] == pytest.approx(1)
    )


def test_csl_fit_of_scattered_points_by_hand():
    """Three points off any line, at log10(p / p_ref) = -1, 0, 1 with e = 0.36, 0.28, 0.26. On
    paper: mean x = 0, S_xx = 2, S_xy = -0.36 + 0.26 = -0.10, so lambda = 0.10 / 2 = 0.05 and
    Gamma = mean e = 0.30; the line gives 0.35, 0.30, 0.25, residuals 0.01, -0.02, 0.01, so
    SS_res = 6e-4, SS_tot = 0.06^2 + 0.02^2 + 0.04^2 = 5.6e-3 and r^2 = 1 - 3 / 28 = 25 / 28."""
    fit = D.fit_csl([20.0, 200.0, 2000.0], [0.36, 0.28, 0.26], 200.0)
    assert fit["lambda"] == pytest.approx(0.05, rel=1e-12)
    assert fit["Gamma"] == pytest.approx(0.30, rel=1e-12)
    assert fit["r2"] == pytest.approx(25 / 28, rel=1e-12)
    assert fit["p_ref"] == 200.0
