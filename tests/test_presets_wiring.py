"""Presets reach scenes and the CLI: they fill what a scene leaves unset, never what it sets."""

import copy
import os
import subprocess
import sys
import tomllib

import pytest

from femdem.presets import PRESETS

ROOT = os.path.join(os.path.dirname(__file__), "..")


def _fe2_scene():
    with open(os.path.join(ROOT, "scenes", "fe2_demo.toml"), "rb") as f:
        d = tomllib.load(f)
    for m in d["materials"].values():
        for k in ("n_grains", "steps_per_increment", "relax", "unbalanced_tol"):
            m.pop(k, None)
    d["solver"].pop("rtol")
    return d


def test_fe2_scene_preset_fills_unset_dem_knobs_and_rtol():
    from femdem.scene import load_scene

    d = _fe2_scene()
    d["scene"]["preset"] = "fast"
    d["materials"]["weak"]["n_grains"] = 20  # set by hand: kept
    sc = load_scene(d)
    mats = (
        {m.name: m for m in sc.materials.values()}
        if isinstance(sc.materials, dict)
        else {m.name: m for m in sc.materials}
    )
    fast = PRESETS["fast"]
    assert mats["sand"].params["n_grains"] == fast["n_grains"]
    assert mats["sand"].params["steps_per_increment"] == fast["steps_per_increment"]
    assert mats["sand"].params["relax"] is fast["relax"]
    assert mats["weak"].params["n_grains"] == 20
    assert sc.solver.rtol == fast["newton_rtol"]


def test_fe2_cli_preset_wins_over_the_scene_and_materials_may_name_their_own():
    from femdem.scene import load_scene

    d = _fe2_scene()
    d["scene"]["preset"] = "fast"
    d["materials"]["weak"]["preset"] = "accurate"
    sc = load_scene(copy.deepcopy(d), preset="balanced")
    mats = sc.materials if isinstance(sc.materials, dict) else {m.name: m for m in sc.materials}
    assert mats["sand"].params["n_grains"] == PRESETS["balanced"]["n_grains"]
    assert mats["weak"].params["n_grains"] == PRESETS["accurate"]["n_grains"]
    assert sc.solver.rtol == PRESETS["balanced"]["newton_rtol"]


@pytest.mark.parametrize("where", ["scene", "material", "cli"])
def test_unknown_preset_is_refused_naming_the_field(where):
    from femdem.scene import SceneError, load_scene

    d = _fe2_scene()
    kw = {}
    if where == "scene":
        d["scene"]["preset"] = "quick"
        field = "scene.preset"
    elif where == "material":
        d["materials"]["sand"]["preset"] = "quick"
        field = "materials.sand.preset"
    else:
        kw["preset"] = "quick"
        field = "--preset"
    with pytest.raises((SceneError, ValueError), match=field.replace(".", r"\.")):
        load_scene(d, **kw)


def test_rve_scene_preset_fills_cell_engine_and_grain_knobs():
    from rve.scene import load_rve_scene

    with open(os.path.join(ROOT, "scenes", "rve_biaxial_2d.toml"), "rb") as f:
        d = tomllib.load(f)
    d.setdefault("cell", {}).pop("steps_per_increment", None)
    d["cell"]["relax"] = True  # set by hand: kept
    d.setdefault("grains", {}).pop("n", None)
    d.setdefault("engine", {}).pop("dt_safety", None)
    d["engine"].pop("dt", None)
    sc = load_rve_scene(d, preset="accurate")
    acc = PRESETS["accurate"]
    assert sc.knobs.steps_per_increment == acc["steps_per_increment"]
    assert sc.knobs.relax is True
    assert sc.knobs.tangent == acc["tangent"]
    assert sc.n == acc["n_grains"]
    assert sc.engine["dt_safety"] == acc["dt_safety"]


def test_cli_rejects_an_unknown_preset():
    r = subprocess.run(
        [
            sys.executable,
            "-m",
            "femdem.cli",
            "run",
            os.path.join(ROOT, "scenes", "fe2_demo.toml"),
            "--preset",
            "quick",
        ],
        capture_output=True,
        text=True,
        cwd=ROOT,
    )
    assert r.returncode == 2 and "--preset" in r.stderr


def test_cli_offers_exactly_the_presets_that_exist():
    from femdem.cli import PRESET_NAMES

    assert PRESET_NAMES == tuple(PRESETS)
