"""Presets (rve.presets): contents, ordering, validation, and that every preset runs."""

import json
import os
import re
import warnings

import numpy as np
import pytest

import rve.presets
from rve import shapes
from rve.cell import CellKnobs
from rve.contact import ContactLaw
from rve.packing import PackingSpec, SizeDistribution, consolidate, generate
from rve.presets import KNOBS, PRESET_NOTES, PRESETS, SAFE_DT_SAFETY, apply_preset, check_knob
from rve.template import GrainTemplate, pack_templates

NAMES = ("fast", "balanced", "accurate")


def test_three_presets_with_every_knob():
    assert tuple(PRESETS) == NAMES
    for name in NAMES:
        assert set(PRESETS[name]) == set(KNOBS), name
        for k, v in PRESETS[name].items():
            with warnings.catch_warnings():
                warnings.simplefilter("error")
                check_knob(k, v)  # valid, and inside the safe envelope (no warning)
        assert PRESETS[name]["dt_safety"] <= SAFE_DT_SAFETY


def test_presets_are_ordered_from_fast_to_accurate():
    f, b, a = (PRESETS[n] for n in NAMES)
    for k in ("n_grains", "cells_across", "steps_per_increment"):
        assert f[k] <= b[k] <= a[k], k
    for k in ("max_node_spacing_fraction", "dt_safety"):
        assert f[k] >= b[k] >= a[k], k
    assert [f["levelset_dtype"], a["levelset_dtype"]] == ["float32", "float64"]


def _numbers(text):
    return [float(x) for x in re.findall(r"-?\d+(?:\.\d+)?", text)]


def test_every_preset_states_its_measured_error_and_cost():
    """The notes are formatted from rve/preset_notes.json, which benchmarks/bench_tradeoffs.py
    --write generates: rve/presets.py itself carries no measured number. Every number a note
    states is the json's (to the digits shown), and the json's numbers are consistent with how
    the benchmark produced them: d peak = |mean peak of the preset - mean peak of the reference|
    over the same packings (bench_tradeoffs.summarize), and the DEM steps are the preset's own
    steps_per_increment times one common number of increments (no relaxation at any preset)."""
    with open(os.path.join(os.path.dirname(rve.presets.__file__), "preset_notes.json")) as f:
        notes = json.load(f)
    ref = notes["reference"]
    assert set(notes["presets"]) == set(NAMES)
    increments = set()
    for name in NAMES:
        r, note = notes["presets"][name], PRESET_NOTES[name]
        assert _numbers(note["error"]) == [
            round(r["phi_peak"], 1),
            round(r["phi_peak_sd"], 1),
            round(ref["phi_peak"], 1),
            round(ref["phi_peak_sd"], 1),
            notes["n_seeds"],
            round(r["d_peak"], 1),
            round(r["d_res"], 1),
            round(r["curve"], 1),
        ], name
        assert _numbers(note["cost"]) == [
            round(r["cpu"], 2),
            round(r["setup_cpu"], 2),
            6,
            round(ref["cpu"], 2),
            round(ref["setup_cpu"], 2),
            int(r["steps"]),
            round(r["mem_kb"]),
        ], name
        assert note["measured"] == f"{notes['generated_by']}, {notes['date']}"
        assert notes["generated_by"] == "benchmarks/bench_tradeoffs.py --write"
        assert r["d_peak"] == pytest.approx(abs(r["phi_peak"] - ref["phi_peak"]), abs=1e-12), name
        assert not PRESETS[name]["relax"]
        n_inc, rem = divmod(int(r["steps"]), PRESETS[name]["steps_per_increment"])
        assert rem == 0, name
        increments.add(n_inc)
        assert r["phi_peak_sd"] >= 0 and r["cpu"] > 0 and r["setup_cpu"] > 0
    assert len(increments) == 1  # the same loading for every preset
    # the reference (bench_tradeoffs.REF: 400 steps per increment, no relaxation) over the same increments
    assert ref["steps"] == 400 * increments.pop()


def test_apply_preset_returns_a_copy_with_overrides():
    k = apply_preset("balanced", {"n_grains": 100, "tangent": "perturbation"})
    assert k["n_grains"] == 100 and k["tangent"] == "perturbation"
    assert PRESETS["balanced"]["n_grains"] == 64 and PRESETS["balanced"]["tangent"] == "contact"
    k["dt_safety"] = 0.01
    assert PRESETS["balanced"]["dt_safety"] == 0.2
    assert apply_preset("fast") == PRESETS["fast"]
    assert apply_preset("fast", {}) is not PRESETS["fast"]


@pytest.mark.parametrize("name", ["quick", "", None, "Fast"])
def test_unknown_preset_is_named(name):
    with pytest.raises(
        ValueError, match=rf"preset {name!r}: unknown; allowed: \['accurate', 'balanced', 'fast'\]"
    ):
        apply_preset(name)


def test_unknown_knob_is_named():
    with pytest.raises(ValueError, match="preset knob 'n_grain': unknown; allowed: .*'n_grains'"):
        apply_preset("fast", {"n_grain": 10})


@pytest.mark.parametrize(
    "knob,value",
    [
        ("n_grains", 3),
        ("n_grains", 10.0),
        ("n_grains", True),
        ("cells_across", 2),
        ("dt_safety", 0.0),
        ("dt_safety", 1.5),
        ("dt_safety", float("nan")),
        ("levelset_dtype", "float16"),
        ("relax", 1),
        ("tangent", "secant"),
        ("max_node_spacing_fraction", 0.0),
        ("unbalanced_tol", -0.1),
        ("steps_per_increment", 0),
    ],
)
def test_bad_values_are_refused_naming_the_knob(knob, value):
    with pytest.raises(ValueError, match=rf"preset knob {knob!r}: .*allowed"):
        apply_preset("balanced", {knob: value})


def test_overrides_must_be_a_dict():
    with pytest.raises(ValueError, match="overrides"):
        apply_preset("fast", [("n_grains", 8)])


def test_time_step_outside_the_envelope_warns():
    with pytest.warns(UserWarning, match="safe envelope"):
        k = apply_preset("fast", {"dt_safety": 0.7})
    assert k["dt_safety"] == 0.7


def test_perturbation_tangent_with_few_steps_warns():
    with pytest.warns(UserWarning, match="perturbation"):
        apply_preset("fast", {"tangent": "perturbation", "steps_per_increment": 25})


@pytest.mark.parametrize("name", NAMES)
def test_every_preset_runs_an_rve(name):
    """The preset's knobs drive a small level-set RVE (16 grains) through consolidation and two
    strain-controlled compression increments (what an FE² Gauss point does): finite stress.

    (With 8 grains, the fast preset's packing of seed 0 locks into a limit cycle: one grain's
    contact gains and loses a surface node every 75 steps, the unbalanced-force ratio cycles
    between 0.03 and 0.2, and consolidation stops with its RuntimeError after max_steps.)"""
    k = apply_preset(name, {"n_grains": 16})
    tpl = GrainTemplate.from_levelset(
        shapes.ellipse(0.5, 0.35, cells_across=k["cells_across"]),
        max_node_spacing_fraction=k["max_node_spacing_fraction"],
    )
    if k["levelset_dtype"] == "float32":
        tpl = tpl.with_dtype(np.float32)
    law = ContactLaw("volumetric", kn=1e6, kt=1e6, mu=0.5, restitution=0.5)
    spec = PackingSpec(
        n=k["n_grains"],
        sizes=SizeDistribution("uniform", low=0.8, high=1.2),
        seed=0,
        initial_solid_fraction=0.35,
    )
    cell = generate(pack_templates([tpl]), spec, law, dt_safety=k["dt_safety"], local_damping=0.3)
    # the default servo gains at every preset's time step: the gain is per servo time
    # max(dt, 0.2 dt_crit) (Cell.servo_time), so it needs no scaling with dt_safety (scaling it by
    # dt_safety / 0.2 by hand, as before that fix, would now halve accurate's servo rate)
    assert cell.servo_time() == max(cell.sim.dt, 0.2 * cell.sim.dt_critical)
    summary = consolidate(cell, 100.0, compaction_mu=0.05)
    assert summary["p"] == pytest.approx(100.0, rel=0.02)
    cell.knobs = CellKnobs(
        steps_per_increment=k["steps_per_increment"],
        relax=k["relax"],
        unbalanced_tol=k["unbalanced_tol"],
        tangent=k["tangent"],
    )
    for _ in range(2):
        r = cell.deform(np.array([0.0, -2e-3, 0.0]))
    assert np.all(np.isfinite(r.stress)) and r.stress[1] < 0
    if k["tangent"] != "perturbation":
        assert np.all(np.isfinite(r.tangent))


def test_expand_rve_table_fills_each_knob_at_its_table_key_and_never_a_key_set_by_hand():
    from rve.presets import TABLE_KEYS, expand_rve_table

    tables = {
        "grains": {
            "templates": [{"shape": "ellipse", "a": 0.5, "b": 0.3, "cells_across": 16}, {"shape": "disc"}]
        },
        "engine": {"local_damping": 0.2},
        "cell": {"relax": True},
        "path": [{"kind": "biaxial"}],  # not an RVE table: left alone
    }
    out = expand_rve_table(tables, "accurate")
    a = PRESETS["accurate"]
    ell, disc = out["grains"]["templates"]
    assert out["grains"]["n"] == a["n_grains"]
    assert ell == {"shape": "ellipse", "a": 0.5, "b": 0.3, "cells_across": 16, "node_spacing_fraction": 0.04}
    assert disc == {"shape": "disc"}  # an analytic disc has no grid to fill
    assert out["engine"] == {"local_damping": 0.2, "dt_safety": a["dt_safety"]}
    assert out["cell"] == {
        "relax": True,
        "steps_per_increment": a["steps_per_increment"],
        "unbalanced_tol": a["unbalanced_tol"],
        "tangent": a["tangent"],
    }
    assert out["path"] == tables["path"] and tables["cell"] == {"relax": True}  # a new dict
    assert expand_rve_table({"engine": {"dt": 1e-6}}, "fast")["engine"] == {"dt": 1e-6}
    # a dict of knobs fills the knobs it has, a preset's name all of TABLE_KEYS
    assert expand_rve_table(tables, apply_preset("accurate")) == out
    part = expand_rve_table({}, {"n_grains": 9, "levelset_dtype": "float32"})
    assert part == {"grains": {"n": 9}, "engine": {}, "cell": {}}
    assert set(TABLE_KEYS) == set(KNOBS) - {"levelset_dtype"}
    with pytest.raises(ValueError, match="preset 'quick': unknown"):
        expand_rve_table({}, "quick")
