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
