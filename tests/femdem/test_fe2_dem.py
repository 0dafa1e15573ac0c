"""The `dem` material-point model inside the FE² solver."""

import numpy as np
import pytest

from femdem.materials import create, validate
from femdem.materials.base import PointContext
from femdem.solver import run_scene

DEM = {
    "n_grains": 24,
    "kn": 1e6,
    "kt": 1e6,
    "mu": 0.5,
    "pressure": 1e4,
    "density": 1000.0,
    "steps_per_increment": 40,
    "d_min": 0.8,
    "d_max": 1.2,
}


def affine_scene(tmp_path, eps_xx=-2e-3, steps=3, cells=(1, 1)):
    return {
        "scene": {"name": "dem_affine"},
        "mesh": {
            "kind": "rectangle",
            "min": [0.0, 0.0],
            "max": [1.0, 1.0],
            "cells": list(cells),
            "cell_type": "quadrilateral",
        },
        "materials": {"sand": {"model": "dem", **DEM}},
        "bcs": [{"type": "affine", "gradient": [[eps_xx, 0.0], [0.0, 0.0]]}],
        "load": {"steps": steps, "final": 1.0},
        "solver": {"degree": 1, "quadrature_degree": 1, "rtol": 1e-6, "max_iterations": 8},
        "output": {"dir": str(tmp_path / "out"), "fields": False, "plot": False, "reactions": ["right"]},
    }


def test_dem_model_contract_commit_and_rollback():
    params = validate("dem", DEM, "materials.sand")
    m = create("dem", 2, 2, params, PointContext.empty())
    s0, t0 = m.update(np.zeros((2, 3)))
    assert np.all(s0[:, :2] < 0)  # consolidated: compressive
    assert s0[0, 0] == pytest.approx(-1e4, rel=0.03)
    de = np.tile([-1e-3, 0.0, 0.0], (2, 1))
    s1, t1 = m.update(de)
    m.rollback()
    s2, _ = m.update(de)
    assert np.array_equal(s1, s2)  # a trial after rollback repeats exactly
    m.commit()
    sd = m.state_dict()
    s3, _ = m.update(de)
    m.load_state_dict(sd)
    s4, _ = m.update(de)
    assert np.array_equal(s3, s4)
    assert np.all(np.linalg.eigvalsh(0.5 * (t1 + np.transpose(t1, (0, 2, 1)))) > 0)


def test_one_element_reproduces_the_standalone_rve(tmp_path):
    """Homogeneous strain: every Gauss point follows the standalone RVE's stress path."""
    steps = 3
    res = run_scene(affine_scene(tmp_path, steps=steps), progress=False)
    # the standalone cell: same packing, same increments
    params = validate("dem", DEM, "materials.sand")
    m = create("dem", 2, 1, params, PointContext.empty())
    cell = m.cells[0]
    path = []
    for _ in range(steps):
        r = cell.deform(np.array([-2e-3 / steps, 0.0, 0.0]))
        path.append(r.stress[0])
    fe = res.column("sigma_xx") if "sigma_xx" in res.columns else None
    # reactions: F_x on the right side = sigma_xx * height (unit thickness)
    F = res.reaction("right", "x")[1:]
    assert np.allclose(F, path, rtol=0.01)
    assert fe is None or np.allclose(fe[1:], path, rtol=0.01)


def test_dem_restart_equals_uninterrupted_run(tmp_path):
    import copy

    base = affine_scene(tmp_path, steps=4, cells=(1, 1))
    base["checkpoint"] = {"every": 2}
    full = run_scene(copy.deepcopy(base), progress=False)
    # crash after step 2: rerun with only 2 steps (same checkpoints), then restart to 4
    part = copy.deepcopy(base)
    part["output"]["dir"] = str(tmp_path / "restart")
    part["load"] = {"factors": [0.25, 0.5]}
    run_scene(part, progress=False)
    part["load"] = {"factors": [0.25, 0.5, 0.75, 1.0]}
    res = run_scene(part, restart=True, progress=False)
    assert np.array_equal(res.reaction("right", "x"), full.reaction("right", "x"))


def test_adaptive_option_saves_dem_updates_and_stays_close():
    """Small increments far from failure are advanced by the tangent; the strain is not lost."""
    params = validate("dem", {**DEM, "adaptive_strain": 5e-4}, "materials.sand")
    ref = validate("dem", DEM, "materials.sand")
    ma = create("dem", 2, 1, params, PointContext.empty())
    mr = create("dem", 2, 1, ref, PointContext.empty())
    de = np.array([[-1e-4, 0.0, 0.0]])
    for _ in range(8):
        sa, _ = ma.update(de)
        ma.commit()
        sr, _ = mr.update(de)
        mr.commit()
    assert ma.tangent_updates > 0 and ma.rve_updates < mr.rve_updates
    # after the cell catches up, the adaptive stress is close to the full DEM one
    assert np.allclose(sa, sr, rtol=0.1, atol=0.05 * np.abs(sr).max())


def test_rve_snapshots_at_named_points(tmp_path):
    import glob

    import meshio

    scene = affine_scene(tmp_path, steps=2, cells=(2, 1))
    snap_dir = tmp_path / "snaps"
    scene["materials"]["sand"].update({"snapshot_points": [[0.1, 0.5]], "snapshot_dir": str(snap_dir)})
    run_scene(scene, progress=False)
    files = sorted(glob.glob(str(snap_dir / "rve_p0_*.vtu")))
    assert len(files) == 2  # one per committed load step, for the one named point
    m = meshio.read(files[-1])
    assert m.points.shape[0] > 0 and len(m.cells) > 0


def test_fe2_with_rves_of_clones(tmp_path):
    """The design card end to end: clones (from synthetic parents) populate the Gauss-point RVEs."""
    from rve import clonelib, cloning, parents

    par = parents.synthetic_parents(12, dim=2, seed=3)
    # clone seed 0: with the calibrated volumetric dashpot of issue 12 the 16-clone packings of
    # seeds 2 and 5 lock into a steady oscillation (unbalanced ratio 0.04-0.12) that consolidate
    # does not accept without stall_checks; seeds 0, 1, 3, 4 and 6 settle in 1600-4000 steps
    cs = cloning.clone(par, 4, method="pca", seed=0)
    lib = clonelib.save_clones(tmp_path / "clones.npz", cs)
    scene = affine_scene(tmp_path, steps=2, cells=(1, 1))
    scene["materials"]["sand"] = {
        "model": "dem",
        **DEM,
        "grains": "library",
        "library": str(lib),
        "n_grains": 16,
        "kn": 1e8,
        "kt": 1e8,
        "steps_per_increment": 30,
    }
    res = run_scene(scene, progress=False)
    F = res.reaction("right", "x")
    assert np.all(np.isfinite(F)) and F[-1] < F[0] < 0  # compressed further along x
