"""docs/scenes.md is generated from the validators (tools/scene_reference.py): the committed file
must equal a fresh one, and it must name every key of the example scenes."""

from __future__ import annotations

import importlib.util
import re
import tomllib
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _generator():
    spec = importlib.util.spec_from_file_location("scene_reference", ROOT / "tools" / "scene_reference.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_scene_reference_is_fresh():
    fresh = _generator().render()
    committed = (ROOT / "docs" / "scenes.md").read_text()
    assert committed == fresh, "docs/scenes.md is stale: run `python tools/scene_reference.py --write`"


def _keys(d, prefix=""):
    for k, v in d.items():
        key = f"{prefix}.{k}" if prefix else k
        if isinstance(v, dict) and not re.match(
            r"^(materials\.[^.]+|.*where|.*value|.*sizes|solver\.petsc)$", key
        ):
            yield from _keys(v, key)
        elif isinstance(v, list) and v and all(isinstance(x, dict) for x in v):
            for x in v:
                yield from _keys(x, f"{key}[]")
        else:
            yield key


def test_every_key_of_the_example_scenes_is_documented():
    doc = (ROOT / "docs" / "scenes.md").read_text()
    for path in sorted((ROOT / "scenes").glob("*.toml")):
        data = tomllib.loads(path.read_text())
        for key in _keys(data):
            key = re.sub(r"^materials\.[^.]+\.", "materials.NAME.", key)
            if key.startswith("materials.") and key.count(".") == 1:
                continue
            assert f"`{key}`" in doc, (path.name, key)
