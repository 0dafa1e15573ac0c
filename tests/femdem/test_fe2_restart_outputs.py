"""Checkpoint/restart equals the uninterrupted run; XDMF/CSV/plot outputs."""

import csv
import json

import fe2_testmodels  # noqa: F401
import numpy as np
import pytest
from fe2_testmodels import Crashing

from femdem.checkpoint import CheckpointError
from femdem.scene import load_scene
from femdem.solver import FE2Solver, run_scene


def _scene(out, model="cubic_test", every=2, extra=None):
    params = {"E": 1.0, "nu": 0.3}
    if model == "cubic_test":
        params["c"] = -20.0
    return {
        "scene": {"name": "restart_case"},
        "mesh": {"kind": "rectangle", "min": [0, 0], "max": [1, 2], "cells": [2, 4]},
        "materials": {
            "soft": {"model": model, **params},
            "stiff": {"model": "linear_elastic", "E": 3.0, "nu": 0.2},
        },
        "regions": [
            {
                "name": "band",
                "material": "soft",
                "where": {"type": "band", "point": [0.5, 1.0], "normal": [1.0, 1.0], "width": 0.6},
            },
            {"name": "rest", "material": "stiff", "where": {"type": "all"}},
        ],
        "bcs": [
            {"type": "platen", "side": "bottom", "displacement": 0.0, "rough": True},
            {"type": "platen", "side": "top", "displacement": -0.1, "rough": True},
            {"type": "pressure", "side": "left", "value": 0.01, "schedule": "constant"},
            {"type": "pressure", "side": "right", "value": 0.01, "schedule": "constant"},
        ],
        "load": {"steps": 5},
        "solver": {"rtol": 1e-11},
        "output": {"dir": str(out), "plot": True},
        "checkpoint": {"every": every},
        **(extra or {}),
    }


def _numbers(history):
    keys = [k for k in history[0] if k.startswith(("u_", "F_"))] + ["load_factor"]
    return np.array([[h[k] for k in keys] for h in history])


def test_restart_equals_uninterrupted(tmp_path):
    full = run_scene(_scene(tmp_path / "a", model="crashing_test"), progress=False)
    Crashing.commits = 0
    Crashing.crash_after = 3  # dies while committing step 4 (checkpoint at step 2)
    try:
        with pytest.raises(RuntimeError, match="simulated crash"):
            run_scene(_scene(tmp_path / "b", model="crashing_test"), progress=False)
    finally:
        Crashing.crash_after = None
    latest = json.loads((tmp_path / "b" / "checkpoints" / "latest.json").read_text())
    assert latest["tag"] == "step0000002"
    resumed = run_scene(_scene(tmp_path / "b", model="crashing_test"), restart=True, progress=False)
    assert len(resumed.history) == len(full.history) == 6
    np.testing.assert_array_equal(_numbers(resumed.history), _numbers(full.history))


def test_restart_nonlinear_model_state_and_u(tmp_path):
    sc = _scene(tmp_path / "a")
    a = FE2Solver(load_scene(sc))
    ra = a.run(progress=False)
    # a second solver restarts from the step-4 checkpoint of the first run and does step 5
    b = FE2Solver(load_scene(sc))
    b.load_checkpoint()
    assert b.step == 4
    rb = b.run(restart=False, progress=False)
    np.testing.assert_array_equal(b.u.x.array, a.u.x.array)
    np.testing.assert_array_equal(_numbers(rb.history), _numbers(ra.history))
    for r1, r2 in zip(a.regions, b.regions):
        np.testing.assert_array_equal(r1.model.strain, r2.model.strain)
    # one time series across the restart: every step once, the restarted segment's after the first's
    from femdem.io.fieldindex import read_index

    steps = read_index(str(tmp_path / "a"))
    assert [s["step"] for s in steps] == [0, 1, 2, 3, 4, 5]
    assert [s["time"] for s in steps] == [h["load_factor"] for h in ra.history]
    assert {s["mesh"] for s in steps[:5]} == {"s001_mesh.xdmf"} and steps[5]["mesh"] == "s002_mesh.xdmf"
    assert (tmp_path / "a" / "fields.xdmf").read_text().count('GridType="Uniform"') == 6


def test_restart_without_checkpoint_is_an_error(tmp_path):
    with pytest.raises(CheckpointError, match="no checkpoint"):
        run_scene(_scene(tmp_path / "none"), restart=True, progress=False)


def test_restart_detects_other_layout(tmp_path):
    run_scene(_scene(tmp_path / "a"), progress=False)
    sc = _scene(tmp_path / "a")
    sc["mesh"]["cells"] = [2, 6]
    with pytest.raises(CheckpointError, match=r"physics changed.*mesh\.cells: \[2, 4\] -> \[2, 6\]"):
        run_scene(sc, restart=True, progress=False)


def test_outputs_written(tmp_path):
    res = run_scene(_scene(tmp_path, every=0), progress=False)
    assert res.csv_path and res.plot_path and res.xdmf_path
    with open(res.csv_path) as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == 6
    assert {"load_factor", "u_top_y", "F_top_y", "F_bottom_y", "t_material", "t_fe", "imbalance"} <= set(
        rows[0]
    )
    np.testing.assert_allclose([float(r["F_top_y"]) for r in rows], res.reaction("top", "y"))
    assert (tmp_path / "reactions.png").stat().st_size > 1000
    xdmf = (tmp_path / "fields.xdmf").read_text()
    for name in ("displacement", "stress", "strain", "mean_pressure", "von_mises", "stress_zz"):
        assert xdmf.count(f'Name="{name}"') == 6, name
    # equilibrium: top and bottom reactions balance
    np.testing.assert_allclose(res.reaction("top", "y"), -res.reaction("bottom", "y"), rtol=1e-8, atol=1e-12)
    # step 0 has the confining pressure (schedule constant) but no platen displacement
    assert res.history[0]["load_factor"] == 0.0 and res.history[0]["u_top_y"] == 0.0
    assert all(h["imbalance"] >= 1.0 for h in res.history[1:])


def test_cell_averages_of_diagnostics(tmp_path):
    """Homogeneous uniaxial strain: DG0 diagnostics equal the analytic pressure."""
    E, nu, d = 2.0, 0.25, -1e-3
    sc = {
        "mesh": {
            "kind": "rectangle",
            "min": [0, 0],
            "max": [1, 1],
            "cells": [2, 2],
            "cell_type": "quadrilateral",
        },
        "materials": {"m": {"model": "linear_elastic", "E": E, "nu": nu}},
        "bcs": [{"type": "affine", "gradient": [[0.0, 0.0], [0.0, d]]}],
        "load": {"steps": 1},
        "output": {"dir": str(tmp_path), "plot": False},
    }
    s = FE2Solver(load_scene(sc))
    s.run(progress=False)
    _, _, diags = s._cell_fields()
    lam = E * nu / ((1 + nu) * (1 - 2 * nu))
    mu = E / (2 * (1 + nu))
    sxx, syy, szz = lam * d, (lam + 2 * mu) * d, lam * d
    np.testing.assert_allclose(diags["mean_pressure"], -(sxx + syy + szz) / 3, rtol=1e-12)
    np.testing.assert_allclose(diags["stress_zz"], szz, rtol=1e-12)
