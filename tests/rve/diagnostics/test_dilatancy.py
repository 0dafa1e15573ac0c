"""Stress-dilatancy relations (rve.diagnostics.dilatancy) against the thesis' Table 2.1."""

import pytest

from rve import diagnostics as D


def test_stress_dilatancy_relations_reproduce_the_thesis_row():
    """Table 2.1, mu = 0.3: Phi_peak 42.3, Phi_cv 21.98, psi_max 24.41 -> sawtooth 9.67 %,
    Taylor 5.77 % (the thesis measures Taylor's error on tangents), Bolton 1.87 %."""
    sd = D.stress_dilatancy(42.3, 21.98, 24.41)
    assert sd["sawtooth"]["error_percent"] == pytest.approx(9.67, abs=0.01)
    assert sd["bolton"]["error_percent"] == pytest.approx(1.87, abs=0.01)
    assert sd["taylor"]["error_percent_tan"] == pytest.approx(5.77, abs=0.01)
    recs, text = D.stress_dilatancy_table([{"mu": 0.3, "phi_peak": 42.3, "phi_cv": 21.98, "psi_max": 24.41}])
    assert "best: bolton" in text
