"""Presets: named sets of numerical knobs that trade speed for accuracy.

Every value comes from the measurements of ``benchmarks/bench_tradeoffs.py`` (tables in
docs/tradeoffs.md): one knob at a time around a resolution-converged reference, a drained biaxial
test of level-set ellipses (aspect 0.7) and the FE² demo scene. ``PRESET_NOTES`` states, for each
preset, the error and the cost measured there, formatted from rve/preset_notes.json, which
``benchmarks/bench_tradeoffs.py --write`` generates; the stability limits come from
tests/rve/test_extremes.py (the "Safe envelope" of docs/tradeoffs.md).

    >>> from rve.presets import apply_preset
    >>> knobs = apply_preset("balanced", {"n_grains": 100})

Knobs (names follow the ``dem`` material-point model's parameters where it has them):

``n_grains``                   grains per RVE                                  (int >= 4)
``cells_across``               level-set grid cells across a grain             (int >= 4)
``max_node_spacing_fraction``  surface-node spacing / equivalent diameter      (0 < f <= 0.5)
``levelset_dtype``             "float64" or "float32" (half the grid memory)
``dt_safety``                  time step / critical step                       (0 < f <= 1;
                               > 0.25 warns: the engine refuses 0.31 in 2D, 0.26 in 3D)
``steps_per_increment``        DEM steps per strain increment                  (int >= 1)
``relax``                      relax to equilibrium after each increment       (bool)
``unbalanced_tol``             relaxation tolerance (unbalanced-force ratio)   (> 0)
``tangent``                    "contact", "contact_all" or "perturbation"

These are the RVE's knobs; the FE² solver's own (``newton_rtol``) is added by
:mod:`femdem.presets` (``rve`` never imports ``femdem``). This module only computes
dictionaries. :func:`expand_rve_table` is the one preset expander: it maps the knobs onto the
tables of an RVE (:data:`TABLE_KEYS`), for an RVE scene (:func:`rve.scene.expand_rve_preset`,
which reads the preset's name from ``rve.preset`` or ``--preset``) and for an FE² ``dem``
material (``femdem.scene.expand_presets``: its ``rve`` table, or its flat keys through the same
tables, ``femdem.materials.dem.rve_table.flat_preset_keys``).
"""

from __future__ import annotations

import copy
import numbers
import warnings

__all__ = [
    "PRESETS",
    "PRESET_NOTES",
    "KNOBS",
    "SAFE_DT_SAFETY",
    "TABLE_KEYS",
    "apply_preset",
    "check_knob",
    "expand_rve_table",
]

#: largest dt_safety accepted in 2D and 3D at the default damping (local 0.3, restitution 0.5):
#: rve.engine.integrate.stable_timestep gives 0.310 (2D) and 0.259 (3D) of the single-contact step for the
#: densest packings, and the engine refuses more (docs/tradeoffs.md, "Safe envelope")
SAFE_DT_SAFETY = 0.25


def _int_at_least(lo):
    def check(v):
        if isinstance(v, bool) or not isinstance(v, numbers.Integral) or v < lo:
            return f"an integer >= {lo}"
        return None

    return check


def _real_in(lo, hi, lo_open=True, hi_open=False):
    def check(v):
        if isinstance(v, bool) or not isinstance(v, numbers.Real) or v != v:
            return f"a number in {'(' if lo_open else '['}{lo:g}, {hi:g}{')' if hi_open else ']'}"
        ok_lo = v > lo if lo_open else v >= lo
        ok_hi = v < hi if hi_open else v <= hi
        if not (ok_lo and ok_hi):
            return f"a number in {'(' if lo_open else '['}{lo:g}, {hi:g}{')' if hi_open else ']'}"
        return None

    return check


def _choice(*allowed):
    def check(v):
        return None if isinstance(v, str) and v in allowed else f"one of {allowed}"

    return check


def _bool(v):
    return None if isinstance(v, bool) else "True or False"


#: knob name -> validator (returns None if the value is allowed, else what is allowed)
KNOBS = {
    "n_grains": _int_at_least(4),
    "cells_across": _int_at_least(4),
    "max_node_spacing_fraction": _real_in(0.0, 0.5),
    "levelset_dtype": _choice("float64", "float32"),
    "dt_safety": _real_in(0.0, 1.0),
    "steps_per_increment": _int_at_least(1),
    "relax": _bool,
    "unbalanced_tol": _real_in(0.0, 1.0),
    "tangent": _choice("contact", "contact_all", "perturbation"),
}

PRESETS = {
    # a quick look: the reference's grains and time step; it trades the loading rate (50 steps per
    # 0.2 % increment) and float32 grids (docs/tradeoffs.md, "Presets", says why)
    "fast": {
        "n_grains": 64,
        "cells_across": 24,
        "max_node_spacing_fraction": 0.04,
        "levelset_dtype": "float32",
        "dt_safety": 0.2,
        "steps_per_increment": 50,
        "relax": False,
        "unbalanced_tol": 0.1,
        "tangent": "contact",
    },
    # the default for production runs: the reference's loading rate in time (dt 0.2 dt_crit,
    # 200 steps per increment) and a coarser grid; errors near the RVE's sample-to-sample scatter
    "balanced": {
        "n_grains": 64,
        "cells_across": 24,
        "max_node_spacing_fraction": 0.04,
        "levelset_dtype": "float64",
        "dt_safety": 0.2,
        "steps_per_increment": 200,
        "relax": False,
        "unbalanced_tol": 0.02,
        "tangent": "contact",
    },
    # the benchmark's reference (grains x2): for convergence checks and published numbers
    "accurate": {
        "n_grains": 128,
        "cells_across": 40,
        "max_node_spacing_fraction": 0.04,
        "levelset_dtype": "float64",
        "dt_safety": 0.1,
        "steps_per_increment": 400,
        "relax": False,
        "unbalanced_tol": 0.01,
        "tangent": "contact",
    },
}


def _preset_notes() -> dict:
    """The measured error and cost of each preset, formatted from the numbers that
    ``benchmarks/bench_tradeoffs.py --write`` stores in rve/preset_notes.json (nothing measured
    is written by hand here); {} when that file is absent."""
    import json
    import os

    path = os.path.join(os.path.dirname(os.path.abspath(__file__)), "preset_notes.json")
    if not os.path.exists(path):
        return {}
    with open(path) as f:
        d = json.load(f)
    ref, out = d["reference"], {}
    for name, r in d["presets"].items():
        if "failed" in r:
            out[name] = {"error": f"failed in the benchmark: {r['failed']}", "cost": "-"}
            continue
        out[name] = {
            "error": (
                f"peak friction angle {r['phi_peak']:.1f} +- {r['phi_peak_sd']:.1f} deg against the "
                f"reference's {ref['phi_peak']:.1f} +- {ref['phi_peak_sd']:.1f} deg over the same "
                f"{d['n_seeds']} packings (d peak {r['d_peak']:.1f} deg), residual {r['d_res']:.1f} deg, "
                f"q/p curve {r['curve']:.1f} %"
            ),
            "cost": (
                f"CPU {r['cpu']:.2f} s loading + {r['setup_cpu']:.2f} s set-up per 6 % biaxial strain "
                f"(reference {ref['cpu']:.2f} + {ref['setup_cpu']:.2f} s), {int(r['steps'])} DEM steps, "
                f"{r['mem_kb']:.0f} KB per RVE"
            ),
            "measured": f"{d['generated_by']}, {d['date']}",
        }
    return out


#: measured error and cost of each preset (docs/tradeoffs.md; CPU seconds on the benchmark machine)
PRESET_NOTES = _preset_notes()


def check_knob(name, value):
    """Raise ValueError naming the knob if it is unknown or its value is not allowed."""
    if name not in KNOBS:
        raise ValueError(f"preset knob {name!r}: unknown; allowed: {sorted(KNOBS)}")
    why = KNOBS[name](value)
    if why is not None:
        raise ValueError(f"preset knob {name!r}: {value!r}; allowed: {why}")
    if name == "dt_safety" and value > SAFE_DT_SAFETY:
        warnings.warn(
            f"dt_safety = {value!r} is above {SAFE_DT_SAFETY}, outside the measured safe envelope "
            "(docs/tradeoffs.md): the energy can grow without an error",
            UserWarning,
            stacklevel=3,
        )


def apply_preset(name: str, overrides: dict | None = None) -> dict:
    """The knobs of preset ``name`` with ``overrides`` applied (a new dict; nothing is shared).

    Unknown preset, unknown knob or a value outside its range: ValueError naming it.
    """
    if not isinstance(name, str) or name not in PRESETS:
        raise ValueError(f"preset {name!r}: unknown; allowed: {sorted(PRESETS)}")
    if overrides is None:
        overrides = {}
    if not isinstance(overrides, dict):
        raise ValueError(f"preset overrides: {type(overrides).__name__}; allowed: a dict of knob -> value")
    knobs = copy.deepcopy(PRESETS[name])
    for k, v in overrides.items():
        check_knob(k, v)
        knobs[k] = v
    if knobs["tangent"] == "perturbation" and knobs["steps_per_increment"] < 50:
        warnings.warn(
            "tangent = 'perturbation' with fewer than 50 steps per probe: the probes are far from "
            "quasi-static (docs/tradeoffs.md, the tangent table)",
            UserWarning,
            stacklevel=2,
        )
    return knobs


#: the key of an RVE's tables (an RVE scene's, or a ``dem`` material's ``rve`` table) each preset knob
#: fills; ``grains.templates[*]``: every level-set template (shape other than disc, sphere, image and
#: library, or ``levelset = true``). ``levelset_dtype`` has none: float32 grids are an option of the
#: library and the benchmarks (``rve.scene.builder.build_bank(levelset_dtype=...)``), not a scene key
TABLE_KEYS = {
    "n_grains": "grains.n",
    "cells_across": "grains.templates[*].cells_across",
    "max_node_spacing_fraction": "grains.templates[*].node_spacing_fraction",
    "dt_safety": "engine.dt_safety",
    "steps_per_increment": "cell.steps_per_increment",
    "relax": "cell.relax",
    "unbalanced_tol": "cell.unbalanced_tol",
    "tangent": "cell.tangent",
}


def _levelset_template(tpl) -> bool:
    return isinstance(tpl, dict) and (
        tpl.get("shape") not in ("disc", "sphere", "library", "image", None) or bool(tpl.get("levelset"))
    )


def expand_rve_table(tables: dict, preset) -> dict:
    """The one preset expander: ``tables`` (a dict with an RVE's tables grains, engine, cell, ...;
    other keys are left alone) with every key of :data:`TABLE_KEYS` that it leaves unset filled
    from ``preset``: a preset's name, or a dict of knobs (as :func:`apply_preset` returns; a knob
    it lacks is not filled, keys that are no knob of TABLE_KEYS are ignored). ``engine.dt_safety``
    is not filled when ``engine.dt`` is given. A table that is not a dict is left as it is (the
    RVE reader reports it). Unknown preset: ValueError naming it; a dict's values are used as given
    (the caller checks them, or the RVE reader does)."""
    k = apply_preset(preset) if isinstance(preset, str) or not isinstance(preset, dict) else preset
    out = copy.deepcopy(tables)

    def fill(table, key, knob):
        if knob in k:
            table.setdefault(key, k[knob])

    grains = out.setdefault("grains", {})
    if isinstance(grains, dict):
        fill(grains, "n", "n_grains")
        templates = grains.get("templates", [])
        for tpl in templates if isinstance(templates, list) else ():
            if _levelset_template(tpl):
                fill(tpl, "cells_across", "cells_across")
                fill(tpl, "node_spacing_fraction", "max_node_spacing_fraction")
    eng = out.setdefault("engine", {})
    if isinstance(eng, dict) and "dt" not in eng:
        fill(eng, "dt_safety", "dt_safety")
    cell = out.setdefault("cell", {})
    if isinstance(cell, dict):
        for key in ("steps_per_increment", "relax", "unbalanced_tol", "tangent"):
            fill(cell, key, key)
    return out
