"""Standalone RVE scenes: validation messages, stage controls, end-to-end runs, restart, examples.

Tiny packings (12-40 grains) so the whole file stays within a few tens of seconds.
"""

import csv
import importlib.util
import json
import math
import shutil
from pathlib import Path

import numpy as np
import pytest

from rve.scene import SceneError, load_rve_scene, stage_controls, stage_spin

ROOT = Path(__file__).resolve().parents[2]


# ------------------------------------------------------------------------------------------------
# validation: every bad value names its field, its value and what is allowed
# ------------------------------------------------------------------------------------------------
def _ellipse(**kw):
    return {"shape": "ellipse", "a": 1.0, "b": 0.5, **kw}


BAD = [
    ({"rve": {"dim": 4}}, r"rve\.dim = 4; allowed: 2 or 3"),
    ({"rve": {"dim": True}}, r"rve\.dim = True"),
    ({"rve": {"mode": "torus"}}, r"rve\.mode = 'torus'; allowed: one of 'periodic', 'box'"),
    ({"rve": {"seed": -1}}, r"rve\.seed = -1"),
    ({"solver": {}}, r"solver: unknown section"),
    ({"grains": {"nn": 3}}, r"grains\.nn: unknown key 'nn'"),
    ({"grains": {"n": 1}}, r"grains\.n = 1; allowed: an integer >= 2"),
    ({"grains": {"density": -2.0}}, r"grains\.density = -2\.0"),
    ({"grains": {"templates": [{"shape": "blob"}]}}, r"grains\.templates\[0\]\.shape = 'blob'"),
    ({"grains": {"templates": [{"shape": "sphere"}]}}, r"grains\.templates\[0\]\.shape = 'sphere'; allowed: for dim 2"),
    ({"grains": {"templates": [{"shape": "ellipse", "a": 1.0}]}}, r"grains\.templates\[0\]\.b is missing"),
    ({"grains": {"templates": [_ellipse(b=-1.0)]}}, r"grains\.templates\[0\]\.b = -1\.0; allowed: a finite number > 0"),
    ({"grains": {"templates": [_ellipse(colour="red")]}}, r"grains\.templates\[0\]\.colour: unknown key"),
    ({"grains": {"templates": [{"shape": "polygon"}]}}, r"grains\.templates\[0\]\.vertices is missing"),
    ({"grains": {"templates": [{"shape": "polygon", "sides": 2}]}}, r"grains\.templates\[0\]\.sides = 2"),
    ({"grains": {"templates": [{"shape": "polygon", "vertices": [[0, 0], [1, 0]]}]}},
     r"grains\.templates\[0\]\.vertices = .*allowed: a list of >= 3 points"),
    ({"grains": {"templates": [{"shape": "superellipse", "a": 1, "b": 1, "n": 0.5}]}},
     r"grains\.templates\[0\]\.n = 0\.5"),
    ({"grains": {"templates": [{"shape": "image", "file": "nowhere.npy"}]}},
     r"grains\.templates\[0\]\.file = 'nowhere\.npy'; allowed: an existing file"),
    ({"grains": {"templates": [{"shape": "disc", "fraction": 0.3}, _ellipse(fraction=0.3)]},
      "contact": {"law": "volumetric"}},
     r"grains\.templates\[\*\]\.fraction = \[0\.3, 0\.3\]; allowed: fractions summing to 1"),
    ({"grains": {"templates": [{"shape": "disc", "fraction": 1.0}, _ellipse()]}, "contact": {"law": "node"}},
     r"grains\.templates = .*a fraction on every template or on none"),
    ({"grains": {"sizes": {"kind": "uniform", "low": 2e-3, "high": 1e-3}}}, r"grains\.sizes\.high = 0\.001"),
    ({"grains": {"sizes": {"kind": "weibull"}}}, r"grains\.sizes\.kind = 'weibull'"),
    ({"grains": {"sizes": {"kind": "lognormal", "mean": 1e-3}}}, r"grains\.sizes\.std is missing"),
    ({"grains": {"sizes": {"kind": "grading", "sizes": [1e-3, 2e-3], "passing": [0.2, 0.9]}}},
     r"grains\.sizes\.passing = \[0\.2, 0\.9\]"),
    ({"grains": {"templates": [_ellipse()]}, "contact": {"law": "linear"}},
     r"contact\.law = 'linear'; allowed: 'volumetric' or 'node' for level-set grains"),
    ({"contact": {"law": "hertz"}}, r"contact\.law = 'hertz'"),
    ({"contact": {"mu": -1}}, r"contact\.mu = -1; allowed: a finite number >= 0"),
    ({"contact": {"restitution": 0}}, r"contact\.restitution = 0"),
    ({"engine": {"local_damping": 1.5}}, r"engine\.local_damping = 1\.5"),
    ({"engine": {"dt_safety": 2}}, r"engine\.dt_safety = 2"),
    # above the packing stability limit (rve.integrate.stable_timestep): refused before any grain is built
    ({"engine": {"dt_safety": 0.4}}, r"engine\.dt_safety = 0\.4; allowed: 0 < value <= 0\.31, the packing "
     r"stability limit .* 2D grains at local_damping 0\.3 and restitution 0\.5"),
    ({"rve": {"dim": 3}, "engine": {"dt_safety": 0.3}}, r"engine\.dt_safety = 0\.3; allowed: 0 < value <= 0\.259"),
    ({"contact": {"restitution": 0.1}}, r"engine\.dt_safety \(the default\) = 0\.2; allowed: 0 < value <= 0\.121"),
    ({"engine": {"dt_safety": 0.25, "local_damping": 0.7}, "contact": {"restitution": 0.3}},
     r"engine\.dt_safety = 0\.25; allowed: 0 < value <= 0\.206, .* local_damping 0\.7 and restitution 0\.3"),
    ({"packing": {"pressure": 0}}, r"packing\.pressure = 0; allowed: a finite number > 0"),
    ({"packing": {"compaction_mu": "low"}}, r"packing\.compaction_mu = 'low'"),
    ({"packing": {"initial_solid_fraction": 0.9}}, r"packing\.initial_solid_fraction = 0\.9"),
    ({"packing": {"aspect": [1, 2, 3]}}, r"packing\.aspect = \[1, 2, 3\]; allowed: a list of 2 positive"),
    ({"rve": {"mode": "box"}, "packing": {"shear_free": True}}, r"packing\.shear_free = True"),
    ({"cell": {"tangent": "secant"}}, r"cell\.tangent = 'secant'"),
    ({"cell": {"steps_per_increment": 0}}, r"cell\.steps_per_increment = 0; allowed: an integer >= 1"),
    ({"cell": {"servo_gain": 1.5}}, r"cell\.servo_gain = 1\.5"),
    ({"cell": {"max_servo_strain": 0}}, r"cell\.max_servo_strain = 0; allowed: a finite number > 0 and < 0\.5"),
    ({"cell": {"max_servo_strain": 0.5}}, r"cell\.max_servo_strain = 0\.5; allowed: a finite number > 0 and < 0\.5"),
    ({"cell": {"max_servo_strain": "small"}}, r"cell\.max_servo_strain = 'small'; allowed: a finite number"),
    ({"cell": {"max_servo_strain_rate": 0}}, r"cell\.max_servo_strain_rate = 0; allowed: a finite number > 0"),
    ({"cell": {"relax": 1}}, r"cell\.relax = 1; allowed: true or false"),
    ({"cell": {"bogus": 1}}, r"cell\.bogus: unknown key"),
    ({"path": [{"kind": "oedometer", "strain": 0.01}]}, r"path\[0\]\.kind = 'oedometer'"),
    ({"path": [{"kind": "triaxial", "strain": 0.01}]}, r"path\[0\]\.kind = 'triaxial'; allowed: 'biaxial' in 2D"),
    ({"path": [{"kind": "biaxial"}]}, r"path\[0\]\.strain is missing"),
    ({"path": [{"kind": "biaxial", "strain": 0.01}, {"kind": "biaxial", "strain": 0.01, "confining": -5}]},
     r"path\[1\]\.confining = -5"),
    ({"path": [{"kind": "biaxial", "strain": 0.01, "increments": 0}]}, r"path\[0\]\.increments = 0"),
    ({"path": [{"kind": "biaxial", "strain": 0.01, "axis": "z"}]}, r"path\[0\]\.axis = 'z'; allowed: one of 'x', 'y'"),
    ({"path": [{"kind": "isotropic", "pressure": 1e5, "strain": 0.01}]},
     r"path\[0\]: kind 'isotropic' needs exactly one"),
    ({"path": [{"kind": "custom", "strain": {"zz": 0.01}}]}, r"path\[0\]\.strain\.zz = 0\.01"),
    ({"path": [{"kind": "custom", "stress": [1.0, 2.0]}]}, r"path\[0\]\.stress = \[1\.0, 2\.0\]"),
    ({"rve": {"mode": "box"}, "packing": {"shear_free": False}, "path": [{"kind": "simple_shear", "strain": 0.01}]},
     r"path\[0\]\.kind = 'simple_shear'; allowed: a normal-strain path in rve\.mode = 'box'"),
    ({"path": [{"kind": "biaxial", "strain": 0.01, "name": "a"}, {"kind": "biaxial", "strain": 0.01, "name": "a"}]},
     r"path\[1\]\.name = 'a'"),
    ({"output": {"vtu_surface": "mesh"}}, r"output\.vtu_surface = 'mesh'"),
    ({"output": {"every": 0}}, r"output\.every = 0"),
    ({"output": {"diagnostics": ["no_such_diagnostic"]}}, r"output\.diagnostics(\[0\])? = "),
    ({"output": {"diagnostics": "p"}}, r"output\.diagnostics = 'p'; allowed: a list"),
    ({"rve": {"dim": 3}, "output": {"diagnostics": ["dilation_angle"]}}, r"output\.diagnostics = \['dilation_angle'\]"),
]


@pytest.mark.parametrize("scene, message", BAD, ids=[m.split(" ")[0].replace("\\", "") for _, m in BAD])
def test_bad_values_name_the_field(scene, message):
    with pytest.raises(SceneError, match=message) as e:
        load_rve_scene(scene)
    assert isinstance(e.value, ValueError)
    assert "allowed" in str(e.value) or "missing" in str(e.value)


def test_toml_file_errors(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text("[rve]\ndim = 2\n[contact]\nmu = -0.2\n")
    with pytest.raises(SceneError, match=r"contact\.mu = -0\.2"):
        load_rve_scene(bad)
    broken = tmp_path / "broken.toml"
    broken.write_text("[rve\ndim = 2\n")
    with pytest.raises(SceneError, match="not valid TOML"):
        load_rve_scene(broken)
    with pytest.raises(SceneError, match="an existing TOML file"):
        load_rve_scene(tmp_path / "missing.toml")


def test_defaults_and_automatic_stiffness():
    sc = load_rve_scene({})
    assert (sc.dim, sc.mode, sc.n, sc.name) == (2, "periodic", 100, "rve")
    assert sc.law.law == "linear" and sc.law.kn == pytest.approx(1000 * 100e3)  # ratio x p (2D)
    assert sc.law.kt == sc.law.kn and sc.law.mu == 0.5
    assert sc.packing["initial_solid_fraction"] == 0.5 and sc.packing["shear_free"]
    assert sc.engine["local_damping"] == 0.3 and sc.engine["dt"] is None
    assert sc.output.dir.endswith("rve") and sc.path == ()
    s3 = load_rve_scene({"rve": {"dim": 3},
                         "grains": {"templates": [{"shape": "ellipsoid", "a": 1, "b": 0.8, "c": 0.6}]}})
    assert s3.law.law == "volumetric"
    assert s3.law.kn == pytest.approx(1000 * 100e3 / 1e-3)  # ratio x p / d
    assert s3.packing["initial_solid_fraction"] == 0.15


def test_cell_max_servo_strain():
    assert load_rve_scene({}).knobs.max_servo_strain == 3e-2  # CellKnobs' default
    sc = load_rve_scene({"cell": {"max_servo_strain": 1e-3, "servo_gain": 0.1}})
    assert sc.knobs.max_servo_strain == 1e-3 and sc.knobs.servo_gain == 0.1


@pytest.mark.parametrize("dim, restitution, local_damping, limit", [
    (2, 0.5, 0.3, 0.31), (3, 0.5, 0.3, 0.259), (2, 0.1, 0.3, 0.121), (2, 1.0, 0.0, 0.353), (3, 0.3, 0.7, 0.172)])
def test_dt_safety_limit_is_the_engines(dim, restitution, local_damping, limit):
    """The scene accepts dt_safety up to exactly the engine's max_dt_safety (the table in
    docs/tradeoffs.md) and refuses 0.001 above it; the engine builds the limit value."""
    from rve.packing import generate
    from rve.runner import build_bank
    from rve.scene import max_dt_safety

    shape = "disc" if dim == 2 else "sphere"
    base = {"rve": {"dim": dim}, "grains": {"n": 4, "templates": [{"shape": shape}]},
            "contact": {"restitution": restitution}}
    sc = load_rve_scene({**base, "engine": {"dt_safety": limit, "local_damping": local_damping}})
    assert max_dt_safety(dim, local_damping, sc.law) == limit
    cell = generate(build_bank(sc), sc.packing_spec(), sc.law, density=sc.density, mode=sc.mode,
                    **{k: v for k, v in sc.engine.items() if v is not None})
    assert cell.sim.max_dt_safety == limit and cell.sim.dt == pytest.approx(limit * cell.sim.dt_critical)
    with pytest.raises(SceneError, match=rf"engine\.dt_safety = {limit + 0.001:g}; allowed: 0 < value <= {limit:g}"):
        load_rve_scene({**base, "engine": {"dt_safety": round(limit + 0.001, 3), "local_damping": local_damping}})


def test_dt_safety_is_not_checked_when_dt_is_given():
    """The engine uses dt_safety only without dt (an explicit dt is checked by the engine against dt_stable)."""
    sc = load_rve_scene({"engine": {"dt": 1e-7, "dt_safety": 0.9}})
    assert sc.engine["dt"] == 1e-7


def test_presets_fit_the_time_step_limit():
    """Every preset's dt_safety is accepted in 2D and 3D at the default damping."""
    for preset in ("fast", "balanced", "accurate"):
        for dim in (2, 3):
            load_rve_scene({"rve": {"dim": dim, "preset": preset}})


@pytest.mark.parametrize("dim", [2, 3])
def test_stage_controls(dim):
    a = dim - 1
    sc = load_rve_scene({"rve": {"dim": dim}, "path": [
        {"kind": "isotropic", "pressure": 2e5},
        {"kind": "biaxial", "strain": 0.02, "confining": 5e4},
        {"kind": "pure_shear", "strain": 0.01},
        {"kind": "undrained", "strain": 0.01},
        {"kind": "simple_shear", "strain": 0.03},
        {"kind": "custom", "strain": {"xx": 0.001, "yy": -0.002}, "stress": {"xx": -3e4}},
    ] + ([{"kind": "triaxial", "strain": 0.02}] if dim == 3 else [])})
    c = [stage_controls(s, dim) for s in sc.path]
    de, t = c[0]
    assert np.all(de == 0) and np.all(t[:dim] == -2e5) and np.all(np.isnan(t[dim:]))
    de, t = c[1]
    assert de[a] == -0.02 and t[0] == -5e4 and np.isnan(t[a])
    if dim == 3:  # plane strain: zero strain on the fixed axis (y)
        assert np.isnan(t[1]) and de[1] == 0
    for de, _ in c[2:4]:  # isochoric
        assert np.sum(de[:dim]) == pytest.approx(0.0, abs=1e-15) and de[a] == -0.01
    de, t = c[4]
    xy = 2 if dim == 2 else 5
    assert de[xy] == 0.03 and t[1] == -100e3 and np.count_nonzero(np.isfinite(t)) == 1
    de, t = c[5]
    assert de[0] == 0.0 and de[1] == -0.002 and t[0] == -3e4 and np.count_nonzero(np.isfinite(t)) == 1
    if dim == 3:
        de, t = c[6]
        assert de[2] == -0.02 and t[0] == t[1] == -100e3
    # only simple shear spins: u_x = gamma y has W_xy = gamma / 2
    spins = [stage_spin(st, dim) for st in sc.path]
    assert spins[4].tolist() == ([0.015] if dim == 2 else [0.0, 0.0, 0.015])
    assert all(not np.any(w) for k, w in enumerate(spins) if k != 4)


# ------------------------------------------------------------------------------------------------
# level-set templates from every 2D source
# ------------------------------------------------------------------------------------------------
def test_template_bank_from_every_2d_source(tmp_path):
    from rve import shapes
    from rve.runner import build_bank

    yy, xx = np.mgrid[0:40, 0:40]
    np.save(tmp_path / "grain.npy", ((xx - 20) / 14.0) ** 2 + ((yy - 20) / 9.0) ** 2 <= 1)
    from rve import clonelib
    lib = clonelib.save_library(tmp_path / "lib.npz", [shapes.ellipse(1.0, 0.7, cells_across=16),
                                                      shapes.superellipse(1.0, 0.8, 4.0, cells_across=16)])
    kw = {"cells_across": 16}
    sc = load_rve_scene({"grains": {"templates": [
        {"shape": "disc"}, {"shape": "disc", "levelset": True, **kw}, _ellipse(**kw),
        {"shape": "polygon", "sides": 5, "corner_radius": 0.1, **kw},
        {"shape": "polygon", "vertices": [[0, 0], [2, 0], [1.5, 1], [0.2, 0.8]], **kw},
        {"shape": "superellipse", "a": 1, "b": 0.6, "n": 3, **kw},
        {"shape": "image", "file": "grain.npy", "smooth": 1.0},
        {"shape": "library", "file": str(lib)},
    ]}}, base_dir=tmp_path)
    assert len(sc.templates) == 9 and sc.law.law == "volumetric"
    bank = build_bank(sc)
    assert bank.n_templates == 9
    assert bank.is_disc.tolist() == [True] + [False] * 8
    assert np.all(bank.node_count[1:] > 10)
    # the image grain keeps the mask's aspect ratio (9/14) up to the smoothing
    d = bank.templates[6].levelset
    ext = np.ptp(np.argwhere(d.phi < 0), axis=0)
    assert ext.min() / ext.max() == pytest.approx(9 / 14, abs=0.08)


def test_three_d_polyhedron_template():
    from rve.runner import build_bank

    cube = [[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)]
    sc = load_rve_scene({"rve": {"dim": 3}, "grains": {"templates": [
        {"shape": "polyhedron", "vertices": cube, "corner_radius": 0.2, "cells_across": 12}]}})
    bank = build_bank(sc)
    assert bank.n_templates == 1 and not bank.is_disc[0]
    assert bank.volume[0] == pytest.approx(8 + 6 * 4 * 0.2 + 3 * np.pi * 0.2**2 * 2 + 4 / 3 * np.pi * 0.2**3, rel=0.03)


# ------------------------------------------------------------------------------------------------
# end to end
# ------------------------------------------------------------------------------------------------
DIAGNOSTICS = ["void_ratio", "fabric", "peak", "dilation_angle"]

TINY = {
    "rve": {"dim": 2, "seed": 3, "name": "tiny", "units": "SI"},
    "grains": {"n": 30, "sizes": {"kind": "uniform", "low": 0.8e-3, "high": 1.2e-3}},
    "cell": {"steps_per_increment": 150},
    "path": [
        {"name": "iso", "kind": "isotropic", "pressure": 150e3, "increments": 3},
        {"name": "shear", "kind": "biaxial", "strain": 0.01, "increments": 4, "confining": 150e3},
        {"name": "probe", "kind": "custom", "strain": {"xy": 0.002}, "stress": {"xx": -150e3, "yy": -150e3},
         "increments": 2},
    ],
    "output": {"vtu_every": 2, "diagnostics": DIAGNOSTICS},
}


@pytest.fixture(scope="module")
def tiny_run(tmp_path_factory):
    from rve.runner import run_rve_scene

    out = tmp_path_factory.mktemp("tiny")
    return run_rve_scene(TINY, out_dir=out, progress=False)


def test_tiny_scene_runs_end_to_end(tiny_run):
    res = tiny_run
    out = Path(res.out_dir)
    # CSV: one row after packing, then one per increment
    with open(out / "rve.csv") as fh:
        rows = list(csv.DictReader(fh))
    assert len(rows) == 1 + 3 + 4 + 2 == len(res["p"])
    for col in ("e_xx", "e_yy", "e_xy", "s_xx", "s_yy", "s_xy", "p", "q", "friction_angle", "void_ratio",
                "coordination", "sliding_fraction", "unbalanced_force", "kinetic_energy", "axial_strain",
                "volumetric_strain"):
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
    pr = res.stage_rows("probe")
    assert res["e_xy"][pr][-1] - res["e_xy"][sh][-1] == pytest.approx(0.002, rel=1e-9)
    # tracker outputs as columns; a key that repeats a base column is prefixed
    for col in ("diag_void_ratio", "porosity", "fabric_anisotropy", "friction_angle_peak",
                "dilation_angle_macro", "dilation_angle_micro"):
        assert col in rows[0], col
    assert np.allclose(res["diag_void_ratio"], res["void_ratio"], rtol=1e-9)
    assert np.isnan(res["dilation_angle_macro"][0]) and np.all(np.isfinite(res["dilation_angle_macro"][1:]))
    # plots
    assert sorted(Path(p).name for p in res.plots) == ["friction_angle.png", "stress_strain.png",
                                                       "volumetric_strain.png"]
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
    from rve.runner import run_rve_scene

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
    from rve.runner import run_rve_scene

    out = tmp_path / "copy"
    shutil.copytree(tiny_run.out_dir, out)
    other = dict(TINY, rve=dict(TINY["rve"], name="other"))
    with pytest.raises(SceneError, match="belong to scene 'tiny'"):
        run_rve_scene(other, out_dir=out, progress=False, restart=True)


def test_box_mode(tmp_path):
    """Wall-bounded box: consolidation by force-controlled walls, then a drained biaxial stage."""
    from rve.runner import run_rve_scene

    sc = {"rve": {"mode": "box", "seed": 2, "name": "box"},
          "grains": {"n": 30, "sizes": {"kind": "uniform", "low": 0.8e-3, "high": 1.2e-3}},
          # the walls servo their forces; the contact stress then differs from the target by 1-2 %
          "packing": {"tol": 0.03, "max_steps": 40000},
          "path": [{"kind": "biaxial", "strain": 0.006, "increments": 3, "steps_per_increment": 150}],
          "output": {"plots": False, "vtu": False, "checkpoint": False}}
    res = run_rve_scene(sc, out_dir=tmp_path, progress=False)
    assert res.cell.mode == "box" and len(res.cell.sim.walls) == 4
    assert res["p"][0] == pytest.approx(100e3, rel=0.03)
    assert res["axial_strain"][-1] == pytest.approx(0.006, rel=1e-9)
    assert res["s_yy"][-1] < 1.1 * res["s_xx"][-1]  # compressed harder along y
    assert res.vtu == [] and res.pvd is None


def test_level_set_grains_run(tmp_path):
    """A few ellipses and pentagons (volumetric law) through packing and two increments."""
    from rve.runner import run_rve_scene

    sc = {"rve": {"seed": 1, "name": "ls"},
          "grains": {"n": 12, "templates": [_ellipse(b=0.6, cells_across=20, fraction=0.5),
                                            {"shape": "polygon", "sides": 5, "corner_radius": 0.1,
                                             "cells_across": 20, "fraction": 0.5}]},
          "path": [{"kind": "biaxial", "strain": 0.004, "increments": 2, "steps_per_increment": 100}],
          "output": {"plots": False, "checkpoint": False}}
    res = run_rve_scene(sc, out_dir=tmp_path, progress=False)
    assert res.cell.sim.uses_levelsets and res.scene.law.law == "volumetric"
    assert res["p"][0] == pytest.approx(100e3, rel=0.02)
    assert np.all(res["n_contacts"] > 0) and res["q"][-1] > res["q"][0]
    assert not (tmp_path / "checkpoints").exists() and res.plots == []
    import meshio

    m = meshio.read(res.vtu[-1])  # polygons through the surface nodes
    poly = [c for c in m.cells if c.type == "polygon"]
    assert sum(len(c.data) for c in poly) == 12


# ------------------------------------------------------------------------------------------------
# the examples at their smoke size (documented numbers)
# ------------------------------------------------------------------------------------------------
def _example(name):
    spec = importlib.util.spec_from_file_location(f"example_{name}", ROOT / "examples" / f"{name}.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_example_biaxial_2d(tmp_path):
    ex = _example("rve_biaxial_2d")
    out = ex.run(ex.setup(smoke=True, out_dir=str(tmp_path)))
    assert 20.0 < out["peak_friction_angle"] < 40.0
    assert out["lateral_stress_error"] < 0.15
    assert out["result"].packing["n"] == 40
    fig = ex.plot(out, show=False, path=str(tmp_path / "summary.png"))
    assert (tmp_path / "summary.png").stat().st_size > 0
    assert fig.axes[2].lines[1].get_ydata()[0] == out["peak_friction_angle"]  # the shear stage's peak


def test_example_triaxial_3d(tmp_path):
    import meshio

    ex = _example("rve_triaxial_3d")
    out = ex.run(ex.setup(smoke=True, out_dir=str(tmp_path)))
    assert 20.0 < out["peak_friction_angle"] < 40.0
    assert out["lateral_stress_error"] < 0.15
    res = out["result"]
    assert math.isclose(res["axial_strain"][-1], 0.03, rel_tol=1e-9)
    m = meshio.read(res.vtu[-1])  # spheres as triangulated hulls
    assert {c.type for c in m.cells} == {"triangle", "line"}
    assert set(np.unique(m.point_data["grain_id"])) == set(range(40)) | {-1}


def test_packing_servo_gain_reaches_consolidate(tmp_path, monkeypatch):
    """[packing] servo_gain is the gain the consolidation uses (it used to be dropped)."""
    import rve.packing
    from rve.runner import run_rve_scene

    seen = {}

    class Stop(Exception):
        pass

    def spy(cell, pressure, **kw):
        seen.update(kw)
        raise Stop

    monkeypatch.setattr(rve.packing, "consolidate", spy)
    scene = {"rve": {"dim": 2}, "grains": {"n": 8}, "packing": {"servo_gain": 0.037},
             "path": [{"kind": "isotropic", "pressure": 1e5, "increments": 1}],
             "output": {"dir": str(tmp_path)}}
    with pytest.raises(Stop):
        run_rve_scene(scene, progress=False)
    assert seen["servo_gain"] == 0.037
