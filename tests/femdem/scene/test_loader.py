"""Scene validation: every bad field is reported by name, value and what is allowed."""

import copy
import glob
import os

import pytest

from femdem.scene import load_scene
from femdem.validate import SceneError

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__)))))

BASE = {
    "scene": {"name": "v"},
    "mesh": {"kind": "rectangle", "min": [0, 0], "max": [1, 1], "cells": [2, 2]},
    "materials": {"soil": {"model": "linear_elastic", "E": 1.0, "nu": 0.3}},
    "bcs": [
        {"type": "platen", "side": "bottom", "displacement": 0.0},
        {"type": "platen", "side": "top", "displacement": -0.01},
    ],
    "load": {"steps": 4},
    "solver": {"tangent": "full"},
    "output": {"dir": "out"},
}


def _with(path, value):
    d = copy.deepcopy(BASE)
    node = d
    keys = path.split(".")
    for k in keys[:-1]:
        node = node[int(k)] if isinstance(node, list) else node[k]
    last = keys[-1]
    if value is _DELETE:
        del node[last]
    elif isinstance(node, list):
        node[int(last)] = value
    else:
        node[last] = value
    return d


_DELETE = object()

CASES = [
    # (path, bad value, regex the message must match)
    ("mesh.kind", "sphere", r"mesh\.kind = 'sphere'; allowed: one of 'rectangle', 'box'"),
    ("mesh.cells", [2, 0], r"mesh\.cells = \[2, 0\]; allowed: a list of 2 integers >= 1"),
    ("mesh.max", [1, -1], r"mesh\.max = \[1\.0, -1\.0\]; allowed: componentwise >"),
    ("mesh.cell_type", "hexahedron", r"mesh\.cell_type = 'hexahedron'; allowed: one of"),
    ("mesh.colour", "red", r"mesh\.colour: unknown key 'colour'"),
    ("materials.soil.nu", 0.7, r"materials\.soil\.nu = 0\.7; allowed: a Poisson ratio"),
    ("materials.soil.model", "granite", r"materials\.soil\.model = 'granite'; allowed: one of"),
    ("materials.soil.E", _DELETE, r"materials\.soil\.E is missing"),
    ("bcs.0.side", "up", r"bcs\[0\]\.side = 'up'; allowed: one of 'left', 'right', 'bottom'"),
    ("bcs.0.side", "front", r"bcs\[0\]\.side = 'front'"),
    ("bcs.0.type", "spring", r"bcs\[0\]\.type = 'spring'; allowed: one of 'displacement'"),
    ("bcs.1.displacement", "a lot", r"bcs\[1\]\.displacement = 'a lot'; allowed: a finite num"),
    ("bcs.1.schedule", [[1, 0], [0, 1]], r"bcs\[1\]\.schedule = .*increasing load factors"),
    ("bcs.1.rough", 1, r"bcs\[1\]\.rough = 1; allowed: true or false"),
    ("bcs.1.tangential", [0.0], r"bcs\[1\]\.tangential = \[0\.0\]; allowed: nothing for a smoo"),
    ("bcs.1.component", "x", r"bcs\[1\]\.component = 'x'; allowed: 'y' \(the normal of side"),
    ("load.steps", 0, r"load\.steps = 0; allowed: an integer >= 1"),
    ("load.final", 0.0, r"load\.final = 0\.0; allowed: a non-zero"),
    ("solver.tangent", "secant", r"solver\.tangent = 'secant'; allowed: one of 'full', 'modif"),
    ("solver.cut_factor", 1.5, r"solver\.cut_factor = 1\.5; allowed: a finite number > 0"),
    ("solver.degree", 3, r"solver\.degree = 3; allowed: an integer >= 1 <= 2"),
    ("solver.max_iter", 3, r"solver\.max_iter: unknown key 'max_iter'.*max_iterations"),
    ("output.reactions", ["top", "top"], r"output\.reactions = .*distinct"),
    ("output.reactions", ["boundary"], r"output\.reactions\[0\] = 'boundary'"),
    ("output.plot_y", "F_left_q", r"output\.plot_y = 'F_left_q'; allowed: one of the CSV"),
    ("checkpoint", {"every": -1}, r"checkpoint\.every = -1; allowed: an integer >= 0"),
    ("extra", {}, r"extra: unknown key 'extra'"),
    (
        "bcs",
        [{"type": "pressure", "side": "left", "value": 1.0}],
        r"bcs = .*at least one displacement, platen or affine BC",
    ),
    (
        "regions",
        [{"name": "a", "material": "clay"}],
        r"regions\[0\]\.material = 'clay'; allowed: one of 'soil'",
    ),
    (
        "regions",
        [
            {
                "name": "a",
                "material": "soil",
                "where": {"type": "band", "point": [0, 0], "normal": [0, 0], "width": 1},
            }
        ],
        r"regions\[0\]\.where\.normal = \[0\.0, 0\.0\]; allowed: a non-zero vector",
    ),
    (
        "regions",
        [{"name": "a", "material": "soil", "where": {"type": "ball", "center": [0, 0, 0], "radius": 1}}],
        r"regions\[0\]\.where\.center = \[0, 0, 0\]; allowed: a list of numbers of length 2",
    ),
]


@pytest.mark.parametrize("path,value,pattern", CASES, ids=[c[0] for c in CASES])
def test_bad_field_is_named(path, value, pattern):
    with pytest.raises(SceneError, match=pattern):
        load_scene(_with(path, value))


def test_base_scene_is_valid():
    sc = load_scene(BASE)
    assert sc.dim == 2 and sc.regions[0].name == "all"
    assert sc.output.reactions == ("bottom", "top")
    assert sc.load.factors == (0.25, 0.5, 0.75, 1.0)
    assert sc.bcs[1].values == ((1, -0.01),)


def test_missing_mesh_file_named(tmp_path):
    with pytest.raises(SceneError, match=r"mesh\.path = 'nope\.msh'; allowed: an existing"):
        load_scene(_with("mesh", {"kind": "file", "path": "nope.msh", "dim": 2}))


def test_schedules_and_factors():
    d = _with("load", {"factors": [0.5, 1.0, 0.5]})
    d["bcs"][1]["schedule"] = [[0.0, 0.0], [0.5, 1.0]]
    sc = load_scene(d)
    s = sc.bcs[1].schedule
    assert s(0.25) == 0.5 and s(2.0) == 1.0
    assert sc.load.factors == (0.5, 1.0, 0.5)
    with pytest.raises(SceneError, match=r"load\.steps = 3; allowed: nothing when `factors`"):
        load_scene(_with("load", {"factors": [1.0], "steps": 3}))


def test_toml_errors(tmp_path):
    p = tmp_path / "bad.toml"
    p.write_text("[mesh\nkind = 1")
    with pytest.raises(SceneError, match="not valid TOML"):
        load_scene(p)
    with pytest.raises(SceneError, match="does not exist"):
        load_scene(tmp_path / "missing.toml")


@pytest.mark.parametrize("path", sorted(glob.glob(os.path.join(ROOT, "scenes", "fe2_*.toml"))))
def test_shipped_scenes_validate(path):
    sc = load_scene(path)
    assert sc.regions and sc.bcs
