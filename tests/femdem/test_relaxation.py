"""Dynamic relaxation (solver.method = "dynamic_relaxation", femdem/relaxation.py): the scheme's
stability limit derived on paper, the static answer of an elastic problem equal to Newton's, a
restart equal to the uninterrupted run, and a failing point ending in one message and a
checkpoint."""

import copy
import json

import fe2_testmodels  # noqa: F401
import numpy as np
import pytest

from femdem.relaxation import lumped_mass, step_velocity
from femdem.scene import load_scene
from femdem.solver import ConvergenceError, FE2Solver, run_scene
from femdem.validate import SceneError


def test_step_velocity_by_hand():
    # undamped: v + r / m;  damped: ((2 - c) v + 2 r / m) / (2 + c)
    assert step_velocity(np.array([0.0]), np.array([2.0]), np.array([4.0]), 0.0)[0] == 0.5
    assert step_velocity(np.array([1.0]), np.array([2.0]), np.array([4.0]), 1.0)[0] == pytest.approx(
        2.0 / 3.0
    )
    assert lumped_mass(np.array([8.0]), 1.2)[0] == pytest.approx(2.4)


@pytest.mark.parametrize("beta, stable", [(1.2, True), (1.01, True), (0.9, False)])
def test_one_dof_stability_limit(beta, stable):
    # one dof of stiffness k: M = beta k / 4 gives omega^2 = 4 / beta; central differences with
    # step 1 are stable iff omega^2 <= 4 (amplification roots of z^2 - (2 - omega^2) z + 1)
    k, u, v = 3.0, 1.0, 0.0
    m = lumped_mass(np.array([k]), beta)
    for _ in range(2000):
        v = step_velocity(np.array([v]), np.array([-k * u]), m, 0.0)[0]
        u = u + v
        if abs(u) > 1e3:
            break
    assert (abs(u) <= 1e3) == stable  # stable: |u| stays below 1 / sqrt(1 - omega^2 / 4) + |v|


def _elastic(out, **solver):
    return {
        "scene": {"name": "dr_elastic"},
        "mesh": {
            "kind": "rectangle",
            "min": [0, 0],
            "max": [0.05, 0.1],
            "cells": [4, 8],
            "cell_type": "quadrilateral",
        },
        "materials": {
            "m": {"model": "linear_elastic", "E": 50e6, "nu": 0.3},
            "w": {"model": "linear_elastic", "E": 20e6, "nu": 0.3},
        },
        "regions": [
            {
                "name": "band",
                "material": "w",
                "where": {
                    "type": "band",
                    "point": [0.025, 0.05],
                    "normal": [-0.7071, 0.7071],
                    "width": 0.012,
                },
            },
            {"name": "rest", "material": "m", "where": {"type": "all"}},
        ],
        "bcs": [
            {"type": "platen", "side": "bottom", "displacement": 0.0},
            {
                "type": "displacement",
                "where": {"type": "ball", "center": [0, 0], "radius": 1e-9},
                "nodes": True,
                "value": {"x": 0.0},
            },
            {"type": "platen", "side": "top", "displacement": -1e-3},
            {"type": "pressure", "side": "left", "value": 1e5, "schedule": "constant"},
            {"type": "pressure", "side": "right", "value": 1e5, "schedule": "constant"},
        ],
        "load": {"steps": 2},
        "solver": {"rtol": 1e-10, **solver},
        "output": {"dir": str(out), "fields": False, "plot": False},
    }


@pytest.mark.parametrize("damping", ["viscous", "kinetic", "local"])
def test_elastic_relaxation_equals_newton(tmp_path, damping):
    newton = run_scene(_elastic(tmp_path / "n"), progress=False)
    dr = run_scene(
        _elastic(
            tmp_path / "d",
            method="dynamic_relaxation",
            relaxation_damping=damping,
            relaxation_rtol=1e-7,
            relaxation_max_extra=5000,
        ),
        progress=False,
    )
    # relaxed to ||R_free|| <= 1e-7 F_ref: the reactions agree with Newton's to ~1e-7 (the
    # elastic problem has one static answer; a wrong mass, sign or damping leaves O(1) errors)
    Fn, Fd = newton.reaction("top", "y"), dr.reaction("top", "y")
    assert np.max(np.abs(Fd - Fn)) <= 1e-5 * np.max(np.abs(Fn))
    assert np.all(dr.column("residual_ratio")[1:] <= 1e-7)
    # each load step is at least its ramp (relaxation_steps = 20 macro steps)
    assert np.all(dr.column("substeps")[1:] >= 20)


@pytest.mark.parametrize("predictor", ["tangent", "extrapolate"])
def test_predictor_is_exact_on_a_linear_problem(tmp_path, predictor):
    """On paper: for a linear elastic specimen the committed tangent is the stiffness, so the
    tangent predictor of a load step is its exact displacement increment, and in the second of
    two equal load steps the last increment is that too. The ramp then stays in equilibrium at
    every macro step (the pseudo-dynamics start from rest and get no out-of-balance force): after
    the ramp alone (no extra macro steps) the residual is round-off. Without a predictor the
    ramp pulls the interior after the platen and leaves it far out of balance."""
    knobs = dict(method="dynamic_relaxation", relaxation_steps=5, relaxation_max_extra=0)

    def scene(out, **solver):  # no side pressure: the unloaded initial state is in equilibrium
        sc = _elastic(out, **solver)
        sc["bcs"] = [b for b in sc["bcs"] if b["type"] != "pressure"]
        return sc

    with_pred = run_scene(scene(tmp_path / "p", relaxation_predictor=predictor, **knobs), progress=False)
    without = run_scene(scene(tmp_path / "n", **knobs), progress=False)
    assert np.all(with_pred.column("residual_ratio")[1:] <= 1e-9)
    assert np.all(without.column("residual_ratio")[1:] >= 1e-3)
    newton = run_scene(scene(tmp_path / "newton"), progress=False)
    Fn, Fp = newton.reaction("top", "y"), with_pred.reaction("top", "y")
    assert np.max(np.abs(Fp - Fn)) <= 1e-8 * np.max(np.abs(Fn))


def _cubic(out, every=2):
    return {
        "scene": {"name": "dr_restart"},
        "mesh": {"kind": "rectangle", "min": [0, 0], "max": [1, 2], "cells": [2, 4]},
        "materials": {"soft": {"model": "cubic_test", "E": 1.0, "nu": 0.3, "c": -20.0}},
        "regions": [{"name": "all", "material": "soft", "where": {"type": "all"}}],
        "bcs": [
            {"type": "platen", "side": "bottom", "displacement": 0.0, "rough": True},
            {"type": "platen", "side": "top", "displacement": -0.1, "rough": True},
        ],
        "load": {"steps": 5},
        "solver": {"method": "dynamic_relaxation", "relaxation_steps": 5, "relaxation_max_extra": 3},
        "output": {"dir": str(out), "fields": False, "plot": False},
        "checkpoint": {"every": every},
    }


def _numbers(history):
    keys = [k for k in history[0] if k.startswith(("u_", "F_"))] + ["load_factor"]
    return np.array([[h[k] for k in keys] for h in history])


@pytest.mark.parametrize("predictor", ["none", "extrapolate"])
def test_restart_equals_uninterrupted(tmp_path, predictor):
    sc = _cubic(tmp_path / "a")
    sc["solver"]["relaxation_predictor"] = predictor  # "extrapolate": the last increment is state
    a = FE2Solver(load_scene(sc))
    ra = a.run(progress=False)
    b = FE2Solver(load_scene(copy.deepcopy(sc)))
    b.load_checkpoint()  # the step-4 checkpoint: velocities and mass come back with it
    assert b.step == 4
    rb = b.run(progress=False)
    np.testing.assert_array_equal(b.u.x.array, a.u.x.array)
    np.testing.assert_array_equal(_numbers(rb.history), _numbers(ra.history))


def test_failing_point_ends_with_one_message_and_a_checkpoint(tmp_path):
    sc = _cubic(tmp_path / "f", every=0)
    sc["materials"] = {"soft": {"model": "brittle_nan_test", "E": 1.0, "nu": 0.3, "threshold": 5e-3}}
    sc["solver"]["relaxation_steps"] = 2
    with pytest.raises(ConvergenceError) as info:
        run_scene(sc, progress=False)
    msg = str(info.value)
    assert "\n" not in msg and "dynamic relaxation stopped" in msg and "region(s) all" in msg
    latest = json.loads((tmp_path / "f" / "checkpoints" / "latest.json").read_text())
    assert latest["tag"].endswith("_partial")


def test_a_refused_macro_step_reaches_the_points_in_pieces(tmp_path):
    # the brittle model is linear elastic but refuses a strain increment above its threshold: the
    # run that stops without pieces (test above) runs to its end with relaxation_max_splits, and
    # as the elastic stress does not depend on the path, it equals the plain elastic run (same
    # macro scheme, the increments summed in pieces: round-off)
    def scene(model, out, **solver):
        sc = _cubic(tmp_path / out, every=0)
        sc["materials"] = {"soft": {"model": model, "E": 1.0, "nu": 0.3}}
        sc["solver"].update(relaxation_steps=2, **solver)
        return sc

    ref = FE2Solver(load_scene(scene("linear_elastic", "ref")))
    r_ref = ref.run(progress=False)
    sc = scene("brittle_nan_test", "cut", relaxation_max_splits=6)
    sc["materials"]["soft"]["threshold"] = 5e-3
    cut = FE2Solver(load_scene(sc))
    r_cut = cut.run(progress=False)
    assert cut.relaxation.splits > 0  # pieces were needed
    a, b = _numbers(r_cut.history), _numbers(r_ref.history)
    assert np.max(np.abs(a - b)) <= 1e-10 * np.max(np.abs(b))
    np.testing.assert_array_equal(r_cut.column("substeps"), r_ref.column("substeps"))
    # too few pieces allowed: the run stops as without them, at the load of its last committed piece
    sc = scene("brittle_nan_test", "few", relaxation_max_splits=1)
    sc["materials"]["soft"]["threshold"] = 1e-4
    with pytest.raises(ConvergenceError, match="dynamic relaxation stopped"):
        run_scene(sc, progress=False)


@pytest.mark.parametrize(
    "key, value, words",
    [
        ("method", "explicit", "'newton', 'dynamic_relaxation'"),
        ("relaxation_mass_safety", 1.0, "> 1.0"),
        ("relaxation_damping", "critical", "'viscous', 'kinetic', 'local'"),
    ],
)
def test_bad_knobs_name_the_field(tmp_path, key, value, words):
    sc = _cubic(tmp_path / "x")
    sc["solver"][key] = value
    with pytest.raises(SceneError, match=f"solver.{key}") as info:
        load_scene(sc)
    assert words in str(info.value)
