"""Scene runs (rve.scene.runner) end to end on tiny packings: the CSV, VTU snapshots, restarts, box
mode, level-set grains."""

import csv
import json
import shutil
from pathlib import Path

import numpy as np
import pytest

from rve.scene import SceneError

from scene_tables import _ellipse

DIAGNOSTICS = ["void_ratio", "fabric", "peak", "dilation_angle"]


TINY = {
    "rve": {"dim": 2, "seed": 3, "name": "tiny", "units": "SI"},
    "grains": {"n": 30, "sizes": {"kind": "uniform", "low": 0.8e-3, "high": 1.2e-3}},
    "cell": {"steps_per_increment": 150},
    "path": [
        {"name": "iso", "kind": "isotropic", "pressure": 150e3, "increments": 3},
        {"name": "shear", "kind": "biaxial", "strain": 0.01, "increments": 4, "confining": 150e3},
        {
            "name": "probe",
            "kind": "custom",
            "strain": {"xy": 0.002},
            "stress": {"xx": -150e3, "yy": -150e3},
            "increments": 2,
        },
    ],
    "output": {"vtu_every": 2, "diagnostics": DIAGNOSTICS},
}


@pytest.fixture(scope="module")
def tiny_run(tmp_path_factory):
    from rve.scene import run_rve_scene

    out = tmp_path_factory.mktemp("tiny")
    return run_rve_scene(TINY, out_dir=out, progress=False)


def test_tiny_scene_runs_end_to_end(tiny_run):
    res = tiny_run
    out = Path(res.out_dir)
    # CSV: one row after packing, then one per increment
    with open(out / "rve.csv") as fh:
        rows = list(csv.DictReader(fh))
    assert len(rows) == 1 + 3 + 4 + 2 == len(res["p"])
    for col in (
        "e_xx",
        "e_yy",
        "e_xy",
        "s_xx",
        "s_yy",
        "s_xy",
        "p",
        "q",
        "friction_angle",
        "void_ratio",
        "coordination",
        "sliding_fraction",
        "unbalanced_force",
        "kinetic_energy",
        "axial_strain",
        "volumetric_strain",
    ):
        assert col in rows[0], col
    assert [int(r["stage"]) for r in rows] == [-1, 0, 0, 0, 1, 1, 1, 1, 2, 2]
    # physics: the packing is at the consolidation pressure with no shear stress (shear_free),
    # the isotropic stage reaches its target, the biaxial stage holds the lateral stress
    assert res["p"][0] == pytest.approx(100e3, rel=0.02) and abs(res["s_xy"][0]) < 0.02 * 100e3
    iso = res.stage_rows("iso")
    assert res["p"][iso][-1] == pytest.approx(150e3, rel=0.05)
    sh = res.stage_rows("shear")
    # strains accumulate from the consolidated state: the stage adds exactly its 1 % (strain-controlled)
    assert res["axial_strain"][sh][-1] - res["axial_strain"][iso][-1] == pytest.approx(0.01, rel=1e-9)
    assert np.all(np.abs(res["s_xx"][sh] / -150e3 - 1) < 0.2)
    assert res["q"][sh].max() > 0.2 * 150e3
    assert np.all(res["void_ratio"] > 0) and np.all(res["coordination"] > 0)
    # the last row's void ratio and coordination from the final cell by their definitions: discs of
    # area pi r^2 in a cell of area |det h|, and two grain ends per contact over the 30 grains
    sim = res.cell.sim
    solid = float(np.sum(np.pi * sim.radius**2))
    assert res["void_ratio"][-1] == pytest.approx((abs(np.linalg.det(sim.cell.h)) - solid) / solid, rel=1e-9)
    assert res["coordination"][-1] == pytest.approx(2 * res["n_contacts"][-1] / 30, rel=1e-12)
    pr = res.stage_rows("probe")
    assert res["e_xy"][pr][-1] - res["e_xy"][sh][-1] == pytest.approx(0.002, rel=1e-9)
    # tracker outputs as columns; a key that repeats a base column is prefixed
    for col in (
        "diag_void_ratio",
        "porosity",
        "fabric_anisotropy",
        "friction_angle_peak",
        "dilation_angle_macro",
        "dilation_angle_micro",
    ):
        assert col in rows[0], col
    assert np.allclose(res["diag_void_ratio"], res["void_ratio"], rtol=1e-9)
    assert np.isnan(res["dilation_angle_macro"][0]) and np.all(np.isfinite(res["dilation_angle_macro"][1:]))
    # plots
    assert sorted(Path(p).name for p in res.plots) == [
        "friction_angle.png",
        "stress_strain.png",
        "volumetric_strain.png",
    ]
    for p in res.plots:
        assert Path(p).read_bytes()[:4] == b"\x89PNG"
    # the echo of the validated scene has every default filled in
    echo = json.loads((out / "scene.json").read_text())
    assert echo["law"]["kn"] == pytest.approx(1e8) and echo["dim"] == 2


def test_vtu_snapshots(tiny_run):
    import meshio

    res = tiny_run
    # after packing, every 2 increments, and at each stage end (3, 7, 9)
    names = sorted(Path(v).name for v in res.vtu)
    assert names == [f"grains_{k:06d}.vtu" for k in (0, 2, 3, 4, 6, 7, 8, 9)]
    pvd = Path(res.pvd).read_text()
    assert pvd.count("<DataSet") == len(names) and "grains_000009.vtu" in pvd
    m = meshio.read(res.vtu[-1])
    gid = m.point_data["grain_id"]
    assert set(np.unique(gid)) == set(range(30)) | {-1}
    assert {c.type for c in m.cells} == {"polygon", "line"}
    assert m.point_data["velocity"].shape == (len(gid), 3)
    # the circles are drawn at the grains' radii around their centres
    st = res.cell.sim.state
    g = 7
    pts = m.points[gid == g, :2]
    r = np.linalg.norm(pts - st.pos[g], axis=1)
    assert np.allclose(r, res.cell.sim.radius[g], rtol=1e-9)
    assert np.allclose(m.point_data["rotation"][gid == g, 2], st.orient[g, 0])


def test_restart_from_a_stage_checkpoint(tiny_run, tmp_path):
    """Go back to the checkpoint after stage 'iso' and rerun: the same results, bit for bit."""
    from rve.scene import run_rve_scene

    res = tiny_run
    out = tmp_path / "copy"
    shutil.copytree(res.out_dir, out)
    ck = out / "checkpoints"
    assert (ck / "packed.npz").exists() and (ck / "stage_02_probe.npz").exists()
    shutil.copy(ck / "stage_00_iso.progress.json", ck / "progress.json")
    (out / "rve.csv").write_text("garbage\n")  # the CSV is rebuilt from the kept rows ... of a bad file
    with pytest.warns(RuntimeWarning, match="does not hold the 4 rows"):
        again = run_rve_scene(TINY, out_dir=out, progress=False, restart=True)
    assert again.restarted_from.endswith("stage_00_iso.npz")
    # the rows kept from the old CSV were unreadable, so only the rerun stages are there
    assert len(again["p"]) == 6 and again["stage"].tolist() == [1, 1, 1, 1, 2, 2]
    assert np.array_equal(again["s_xx"], res["s_xx"][4:])
    assert np.array_equal(again["friction_angle"], res["friction_angle"][4:])
    assert np.array_equal(again.cell.sim.state.pos, res.cell.sim.state.pos)
    # the tracker's state travels with the checkpoint
    for col in ("dilation_angle_macro", "fabric_anisotropy", "friction_angle_peak"):
        assert np.array_equal(again[col], res[col][4:], equal_nan=True), col
    # a clean restart keeps the earlier rows
    shutil.copy(ck / "stage_00_iso.progress.json", ck / "progress.json")
    shutil.copy(Path(res.out_dir) / "rve.csv", out / "rve.csv")
    third = run_rve_scene(TINY, out_dir=out, progress=False, restart=True)
    assert third["stage"].tolist() == res["stage"].tolist()
    assert np.array_equal(third["q"], res["q"])
    # nothing left to do: the outputs are rebuilt from the last checkpoint
    done = run_rve_scene(TINY, out_dir=out, progress=False, restart=True)
    assert done.restarted_from.endswith("stage_02_probe.npz") and np.array_equal(done["q"], res["q"])


def test_restart_rejects_another_scene(tiny_run, tmp_path):
    from rve.scene import run_rve_scene

    out = tmp_path / "copy"
    shutil.copytree(tiny_run.out_dir, out)
    other = dict(TINY, rve=dict(TINY["rve"], name="other"))
    with pytest.raises(SceneError, match="belong to scene 'tiny'"):
        run_rve_scene(other, out_dir=out, progress=False, restart=True)


def test_box_mode(tmp_path):
    """Wall-bounded box: consolidation by force-controlled walls, then a drained biaxial stage."""
    from rve.scene import run_rve_scene

    sc = {
        "rve": {"mode": "box", "seed": 2, "name": "box"},
        "grains": {"n": 30, "sizes": {"kind": "uniform", "low": 0.8e-3, "high": 1.2e-3}},
        # the walls servo their forces; the contact stress then differs from the target by 1-2 %
        "packing": {"tol": 0.03, "max_steps": 40000},
        "path": [{"kind": "biaxial", "strain": 0.006, "increments": 3, "steps_per_increment": 150}],
        "output": {"plots": False, "vtu": False, "checkpoint": False},
    }
    res = run_rve_scene(sc, out_dir=tmp_path, progress=False)
    assert res.cell.mode == "box" and len(res.cell.sim.walls) == 4
    assert res["p"][0] == pytest.approx(100e3, rel=0.03)
    assert res["axial_strain"][-1] == pytest.approx(0.006, rel=1e-9)
    assert res["s_yy"][-1] < 1.1 * res["s_xx"][-1]  # compressed harder along y
    assert res.vtu == [] and res.pvd is None


def test_level_set_grains_run(tmp_path):
    """A few ellipses and pentagons (volumetric law) through packing and two increments."""
    from rve.scene import run_rve_scene

    sc = {
        "rve": {"seed": 1, "name": "ls"},
        "grains": {
            "n": 12,
            "templates": [
                _ellipse(b=0.6, cells_across=20, fraction=0.5),
                {"shape": "polygon", "sides": 5, "corner_radius": 0.1, "cells_across": 20, "fraction": 0.5},
            ],
        },
        "path": [{"kind": "biaxial", "strain": 0.004, "increments": 2, "steps_per_increment": 100}],
        "output": {"plots": False, "checkpoint": False},
    }
    res = run_rve_scene(sc, out_dir=tmp_path, progress=False)
    assert res.cell.sim.uses_levelsets and res.scene.law.law == "volumetric"
    assert res["p"][0] == pytest.approx(100e3, rel=0.02)
    assert np.all(res["n_contacts"] > 0) and res["q"][-1] > res["q"][0]
    assert not (tmp_path / "checkpoints").exists() and res.plots == []
    import meshio

    m = meshio.read(res.vtu[-1])  # polygons through the surface nodes
    poly = [c for c in m.cells if c.type == "polygon"]
    assert sum(len(c.data) for c in poly) == 12


def test_packing_servo_gain_reaches_consolidate(tmp_path, monkeypatch):
    """[packing] servo_gain is the gain the consolidation uses (it used to be dropped)."""
    import rve.packing
    from rve.scene import run_rve_scene

    seen = {}

    class Stop(Exception):
        pass

    def spy(cell, pressure, **kw):
        seen.update(kw)
        raise Stop

    monkeypatch.setattr(rve.packing, "consolidate", spy)
    scene = {
        "rve": {"dim": 2},
        "grains": {"n": 8},
        "packing": {"servo_gain": 0.037},
        "path": [{"kind": "isotropic", "pressure": 1e5, "increments": 1}],
        "output": {"dir": str(tmp_path)},
    }
    with pytest.raises(Stop):
        run_rve_scene(scene, progress=False)
    assert seen["servo_gain"] == 0.037
