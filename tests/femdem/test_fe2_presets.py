"""FE² presets (femdem.presets): the RVE knobs of rve.presets plus the Newton tolerance."""

import pytest

from femdem.presets import NEWTON_RTOL, PRESETS, apply_preset
from rve.presets import PRESETS as RVE_PRESETS

NAMES = ("fast", "balanced", "accurate")


def test_fe2_presets_are_the_rve_ones_plus_newton_rtol():
    assert tuple(PRESETS) == NAMES
    for name in NAMES:
        assert "newton_rtol" not in RVE_PRESETS[name]  # rve knows no FE² knob
        assert PRESETS[name] == {**RVE_PRESETS[name], "newton_rtol": NEWTON_RTOL[name]}
        assert apply_preset(name) == PRESETS[name]


def test_newton_rtol_is_ordered_from_fast_to_accurate():
    f, b, a = (PRESETS[n]["newton_rtol"] for n in NAMES)
    assert f >= b >= a


@pytest.mark.parametrize("value", [1.0, 0.0, -0.1, float("nan"), "tight"])
def test_bad_newton_rtol_is_refused_naming_the_knob(value):
    with pytest.raises(ValueError, match=r"preset knob 'newton_rtol': .*allowed"):
        apply_preset("balanced", {"newton_rtol": value})


def test_overrides_reach_both_kinds_of_knob():
    k = apply_preset("fast", {"newton_rtol": 1e-3, "n_grains": 10})
    assert (k["newton_rtol"], k["n_grains"]) == (1e-3, 10)
    with pytest.raises(ValueError, match=r"preset knob 'n_grain': unknown"):
        apply_preset("fast", {"n_grain": 10})
