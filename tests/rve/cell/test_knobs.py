"""rve.cell.knobs: CellKnobs' defaults (as its docstring states them) and its checks, each
refusal naming the knob, the value and what is allowed."""

import dataclasses

import pytest

from rve.cell.knobs import SERVO_TIME_FRACTION, TANGENTS, CellKnobs


def test_defaults_are_the_documented_ones():
    k = CellKnobs()
    assert (k.steps_per_increment, k.strain_rate, k.relax, k.servo_gain) == (200, None, False, 0.2)
    assert (k.max_servo_strain, k.tangent, k.perturbation, k.unbalanced_tol) == (3e-2, "contact", 1e-5, 1e-2)
    assert TANGENTS == ("contact", "contact_all", "perturbation") and SERVO_TIME_FRACTION == 0.2


def test_knobs_are_frozen_values():
    k = CellKnobs()
    with pytest.raises(dataclasses.FrozenInstanceError):
        k.relax = True
    assert dataclasses.replace(k, relax=True) == CellKnobs(relax=True) != k


@pytest.mark.parametrize(
    "kw, message",
    [
        ({"steps_per_increment": 0}, r"steps_per_increment: 0; allowed: >= 1"),
        ({"strain_rate": 0.0}, r"strain_rate: 0\.0; allowed: > 0 or None"),
        ({"tangent": "secant"}, r"tangent: 'secant'; allowed: \('contact', 'contact_all', 'perturbation'\)"),
        ({"servo_gain": 1.0}, r"servo_gain: 1\.0; allowed: 0 < gain < 1"),
        ({"servo_gain": 0.0}, r"servo_gain: 0\.0; allowed: 0 < gain < 1"),
        ({"max_servo_strain_rate": -1.0}, r"max_servo_strain_rate: -1\.0; allowed: > 0 or None"),
        ({"max_servo_strain": 0.5}, r"max_servo_strain: 0\.5; allowed: 0 < value < 0\.5"),
        ({"unbalanced_tol": 0.0}, r"unbalanced_tol: 0\.0; allowed: > 0"),
        ({"perturbation": -1e-5}, r"perturbation: -1e-05; allowed: > 0"),
    ],
)
def test_a_bad_knob_is_refused_naming_it(kw, message):
    with pytest.raises(ValueError, match=message):
        CellKnobs(**kw)


@pytest.mark.parametrize(
    "kw",
    [
        {"steps_per_increment": 1},
        {"strain_rate": 1e-9},
        {"servo_gain": 0.999},
        {"max_servo_strain": 0.499},
        {"tangent": "perturbation", "perturbation": 1e-3},
    ],
)
def test_values_just_inside_the_bounds_are_accepted(kw):
    assert all(getattr(CellKnobs(**kw), k) == v for k, v in kw.items())
