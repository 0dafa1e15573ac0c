"""Stress-dilatancy relations (rve.diagnostics.dilatancy) against the thesis' Table 2.1."""

import math

import pytest

from rve import diagnostics as D


def test_stress_dilatancy_relations_reproduce_the_thesis_row():
    """Table 2.1, mu = 0.7: Phi_peak 42.3, Phi_cv 21.98, psi_max 24.41 -> sawtooth 9.67 %,
    Taylor 5.77 % (the thesis measures Taylor's error on tangents), Bolton 1.87 %."""
    sd = D.stress_dilatancy(42.3, 21.98, 24.41)
    assert sd["sawtooth"]["error_percent"] == pytest.approx(9.67, abs=0.01)
    assert sd["bolton"]["error_percent"] == pytest.approx(1.87, abs=0.01)
    assert sd["taylor"]["error_percent_tan"] == pytest.approx(5.77, abs=0.01)
    recs, text = D.stress_dilatancy_table([{"mu": 0.7, "phi_peak": 42.3, "phi_cv": 21.98, "psi_max": 24.41}])
    assert "best: bolton" in text


@pytest.mark.parametrize("mu", [0.3, 0.7])
def test_thesis_table_rows_reproduce_their_printed_error_columns(mu):
    """Each attributed row of THESIS_TABLE_2_1 gives its printed column of errors (sawtooth in
    angle, Taylor on tangents, Bolton in angle) to the printed digits."""
    row = D.THESIS_TABLE_2_1[mu]
    sd = D.stress_dilatancy(*row["angles"])
    got = (sd["sawtooth"]["error_percent"], sd["taylor"]["error_percent_tan"], sd["bolton"]["error_percent"])
    assert got == pytest.approx(row["errors"], abs=0.015)


def test_mu_03_column_fixes_psi_and_phi_cv_on_paper():
    """Sawtooth 14.9 % and Bolton 4.11 % (both over-predicting Phi_peak = 25.64) are two linear
    equations: 0.2 psi = (1.149 - 1.0411) Phi_peak, Phi_cv = 1.149 Phi_peak - psi. Their solution
    must then give Taylor's printed 9.58 % (on tangents) -- the independent check -- and the
    solution is the tabulated row."""
    pk = 25.64
    psi = (1.149 - 1.0411) * pk / 0.2
    cv = 1.149 * pk - psi
    assert (pk, cv, psi) == pytest.approx(D.THESIS_TABLE_2_1[0.3]["angles"], abs=0.02)
    t = math.tan(math.radians(psi)) + math.tan(math.radians(cv))
    tp = math.tan(math.radians(pk))
    assert 100 * (t - tp) / tp == pytest.approx(9.58, abs=0.02)
    # the printed psi_max 12.92 cannot be the row's: its sawtooth error is 11.3 %, not 14.9 %
    assert 100 * (12.92 + 15.62 - pk) / pk == pytest.approx(11.31, abs=0.01)
