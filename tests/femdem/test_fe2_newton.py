"""Newton-Raphson: quadratic with the full tangent, linear with modified/initial; step cuts."""

import json
import math

import fe2_testmodels  # noqa: F401  (registers the test models)
import numpy as np
import pytest

from femdem.solver import ConvergenceError, run_scene


def _scene(tmp_path, model, steps=1, tangent="full", **solver):
    params = {"E": 1.0, "nu": 0.3}
    params.update(model[1])
    return {
        "mesh": {
            "kind": "rectangle",
            "min": [0, 0],
            "max": [1, 1],
            "cells": [3, 3],
            "cell_type": "quadrilateral",
        },
        "materials": {"m": {"model": model[0], **params}},
        "bcs": [
            {"type": "platen", "side": "bottom", "displacement": 0.0},
            {"type": "platen", "side": "top", "displacement": -0.08},
            {"type": "displacement", "side": "left", "value": {"x": 0.0}},
            {"type": "pressure", "side": "right", "value": 0.01},
        ],
        "load": {"steps": steps},
        "solver": {"tangent": tangent, "rtol": 1e-13, "atol": 0.0, "max_iterations": 40, **solver},
        "output": {"dir": str(tmp_path), "fields": False, "plot": False},
    }


SOFTENING = ("cubic_test", {"c": -50.0})


def _orders(r):
    """Estimated convergence orders log(r_{k+1}/r_k) / log(r_k/r_{k-1})."""
    return [math.log(r[k + 1] / r[k]) / math.log(r[k] / r[k - 1]) for k in range(1, len(r) - 1)]


def test_full_newton_quadratic(tmp_path):
    res = run_scene(_scene(tmp_path, SOFTENING), progress=False)
    r = res.history[1]["residuals"][0]
    assert res.history[1]["substeps"] == 1
    assert len(r) <= 6, r
    # iterates above the round-off floor (r_0 is the predictor's out-of-balance force)
    useful = [x for x in r[1:] if x > 1e-14 * r[0]]
    assert len(useful) >= 3, r
    orders = _orders(useful)
    assert max(orders) > 1.8, (r, orders)
    # r_{k+1} <= C r_k^2 with a modest constant in the quadratic regime
    assert useful[2] <= 10.0 * useful[1] ** 2, r


@pytest.mark.parametrize("tangent", ["initial", "modified"])
def test_initial_and_modified_tangent_linear(tangent, tmp_path):
    res = run_scene(_scene(tmp_path, SOFTENING, tangent=tangent), progress=False)
    full = run_scene(_scene(tmp_path, SOFTENING, tangent="full"), progress=False)
    r = res.history[1]["residuals"][0]
    assert len(r) > len(full.history[1]["residuals"][0]) + 2
    ratios = [r[k + 1] / r[k] for k in range(1, len(r) - 2)]
    # linear: a roughly constant contraction factor, far from the quadratic collapse
    assert 1e-3 < min(ratios) and max(ratios) < 0.5, ratios
    assert max(ratios) / min(ratios) < 20, ratios
    # same solution
    np.testing.assert_allclose(res.history[-1]["F_top_y"], full.history[-1]["F_top_y"], rtol=1e-10)


def test_modified_beats_initial_after_first_step(tmp_path):
    its = {}
    for tangent in ("initial", "modified"):
        res = run_scene(_scene(tmp_path, SOFTENING, steps=3, tangent=tangent), progress=False)
        its[tangent] = res.history[3]["iterations"]
    assert its["modified"] < its["initial"], its


def test_divergence_cuts_step_and_recovers(tmp_path):
    """NaN stress above a strain-increment threshold forces cuts; the answer is still exact."""
    nan = ("brittle_nan_test", {"threshold": 0.02})
    res = run_scene(_scene(tmp_path, nan, steps=1), progress=False)
    ref = run_scene(_scene(tmp_path, ("linear_elastic", {}), steps=1), progress=False)
    h = res.history[1]
    assert h["cuts"] >= 1 and h["substeps"] >= 2
    assert res.load_factors[-1] == 1.0
    np.testing.assert_allclose(h["F_top_y"], ref.history[1]["F_top_y"], rtol=1e-10)
    np.testing.assert_allclose(h["u_top_y"], -0.08, rtol=1e-14)


def test_divergence_below_min_step_raises_and_checkpoints(tmp_path):
    nan = ("brittle_nan_test", {"threshold": 1e-9})
    sc = _scene(tmp_path, nan, steps=2, min_load_increment=1e-3)
    with pytest.raises(ConvergenceError, match=r"load step 1 .*min_load_increment") as ei:
        run_scene(sc, progress=False)
    assert "non-finite stress" in str(ei.value)
    latest = json.loads((tmp_path / "checkpoints" / "latest.json").read_text())
    assert latest["tag"].endswith("_partial")


def test_iteration_limit_is_not_convergence(tmp_path):
    """With max_iterations = 1 a nonlinear step never 'converges' by accident."""
    stiff = ("cubic_test", {"c": 2000.0})
    sc = _scene(tmp_path, stiff, steps=1, max_iterations=1, min_load_increment=0.2)
    with pytest.raises(ConvergenceError, match="max_iterations = 1"):
        run_scene(sc, progress=False)


def test_stiffening_initial_tangent_detected_as_divergence(tmp_path):
    """Initial-tangent iterations blow up for a strongly stiffening model: growth is detected
    and the step is cut instead of iterating to max_iterations."""
    stiff = ("cubic_test", {"c": 1000.0})
    sc = _scene(tmp_path, stiff, steps=1, tangent="initial", min_load_increment=0.05)
    with pytest.raises(ConvergenceError, match="grew in 3 consecutive"):
        run_scene(sc, progress=False)


def test_iterative_linear_solver_via_petsc_options(tmp_path):
    lin = ("linear_elastic", {})
    direct = run_scene(_scene(tmp_path, lin), progress=False)
    sc = _scene(tmp_path, lin, rtol=1e-9)
    sc["solver"]["petsc"] = {"ksp_type": "cg", "pc_type": "jacobi", "ksp_rtol": 1e-14, "ksp_max_it": 1000}
    cg = run_scene(sc, progress=False)
    np.testing.assert_allclose(cg.history[-1]["F_top_y"], direct.history[-1]["F_top_y"], rtol=1e-9)
    # a linear solver that cannot converge is a divergence, never a converged step
    sc["solver"]["petsc"] = {
        "ksp_type": "cg",
        "pc_type": "none",
        "ksp_max_it": 1,
        "ksp_error_if_not_converged": False,
    }
    sc["solver"]["min_load_increment"] = 0.3
    with pytest.raises(ConvergenceError, match="linear solver failed"):
        run_scene(sc, progress=False)
