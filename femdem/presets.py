"""FE² presets: the RVE knobs of :mod:`rve.presets` plus the FE² solver's own, ``newton_rtol``.

``newton_rtol`` is the Newton relative tolerance a preset gives ``[solver] rtol``
(:func:`femdem.scene.expand_presets`); the values come from the FE² table of
``benchmarks/bench_tradeoffs.py`` (docs/tradeoffs.md, "Presets").

    >>> from femdem.presets import apply_preset
    >>> apply_preset("balanced")["newton_rtol"]
    0.02
"""

from __future__ import annotations

from rve.presets import KNOBS as RVE_KNOBS
from rve.presets import PRESET_NOTES, SAFE_DT_SAFETY, _real_in  # noqa: F401
from rve.presets import PRESETS as RVE_PRESETS
from rve.presets import apply_preset as _apply_rve
from rve.presets import check_knob as _check_rve

__all__ = ["NEWTON_RTOL", "PRESETS", "KNOBS", "apply_preset", "check_knob"]

#: preset -> the FE² Newton relative tolerance ([solver] rtol)
NEWTON_RTOL = {"fast": 5e-2, "balanced": 2e-2, "accurate": 2e-2}

#: knob name -> validator (None if the value is allowed, else what is allowed)
KNOBS = {**RVE_KNOBS, "newton_rtol": _real_in(0.0, 1.0, hi_open=True)}

#: every preset's RVE knobs and its newton_rtol
PRESETS = {name: {**knobs, "newton_rtol": NEWTON_RTOL[name]} for name, knobs in RVE_PRESETS.items()}


def check_knob(name, value):
    """Raise ValueError naming the knob if it is unknown or its value is not allowed."""
    if name != "newton_rtol":
        if name not in KNOBS:
            raise ValueError(f"preset knob {name!r}: unknown; allowed: {sorted(KNOBS)}")
        return _check_rve(name, value)
    why = KNOBS[name](value)
    if why is not None:
        raise ValueError(f"preset knob {name!r}: {value!r}; allowed: {why}")


def apply_preset(name: str, overrides: dict | None = None) -> dict:
    """The knobs of preset ``name`` (RVE knobs and newton_rtol) with ``overrides`` applied."""
    if isinstance(overrides, dict):
        for k, v in overrides.items():
            check_knob(k, v)
        rtol = overrides.get("newton_rtol")
        overrides = {k: v for k, v in overrides.items() if k != "newton_rtol"}
    else:
        rtol = None
    knobs = _apply_rve(name, overrides)
    knobs["newton_rtol"] = NEWTON_RTOL[name] if rtol is None else rtol
    return knobs
