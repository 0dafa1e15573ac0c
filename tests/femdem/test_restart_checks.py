"""Restart that can be trusted: a corrupt latest checkpoint falls back to the previous intact one
(with a message); a changed physics parameter is refused with the list of changes; output options
and more load steps are allowed and give the uninterrupted run's numbers."""

from __future__ import annotations

import json
import logging
from pathlib import Path

import numpy as np
import pytest

from femdem.io.checkpoint import CheckpointError
from femdem.solver import run_scene

pytestmark = pytest.mark.serial


def scene(out: Path, steps=4, final=1.0, E=5e7, **output) -> dict:
    return {
        "scene": {"name": "restart_checks"},
        "mesh": {"kind": "rectangle", "min": [0, 0], "max": [0.05, 0.1], "cells": [2, 4]},
        "materials": {"m": {"model": "linear_elastic", "E": E, "nu": 0.3}},
        "bcs": [
            {"type": "platen", "side": "bottom", "displacement": 0.0, "rough": True},
            {"type": "platen", "side": "top", "displacement": -1e-3},
        ],
        "load": {"steps": steps, "final": final},
        "output": {"dir": str(out), "plot": False, "fields": False, **output},
        "checkpoint": {"every": 1, "keep": 3},
    }


def forces(res):
    return res.reaction("top", "y")


@pytest.fixture
def full(tmp_path):
    return run_scene(scene(tmp_path / "full"), progress=False)


def _ck(out: Path, step: int) -> Path:
    return out / "checkpoints" / f"ckpt_step{step:07d}_r0000of0001.npz"


@pytest.mark.parametrize("damage", ["truncated", "empty", "missing", "garbage_latest"])
def test_corrupt_latest_checkpoint_falls_back(tmp_path, full, damage, caplog):
    out = tmp_path / "b"
    run_scene(scene(out), progress=False)
    latest = _ck(out, 4)
    if damage == "truncated":
        latest.write_bytes(latest.read_bytes()[:200])
    elif damage == "empty":
        latest.write_bytes(b"")
    elif damage == "missing":
        latest.unlink()
    else:
        (out / "checkpoints" / "latest.json").write_text("{not json")
        _ck(out, 4).write_bytes(b"")  # and the newest file is broken too
    with caplog.at_level(logging.WARNING, logger="femdem.solver"):
        res = run_scene(scene(out), restart=True, progress=False)
    assert "falling back to the previous one (step0000003)" in caplog.text
    if damage == "garbage_latest":
        assert "latest.json' is unreadable" in caplog.text
    # step 4 was redone from the step-3 checkpoint: the same numbers as the uninterrupted run
    np.testing.assert_array_equal(forces(res), forces(full))


def test_every_checkpoint_corrupt_is_one_message(tmp_path):
    out = tmp_path / "c"
    run_scene(scene(out), progress=False)
    for p in (out / "checkpoints").glob("ckpt_*.npz"):
        p.write_bytes(b"junk")
    with pytest.raises(CheckpointError, match=r"no intact checkpoint.*run without --restart"):
        run_scene(scene(out), restart=True, progress=False)


def test_changed_physics_is_refused_with_the_list(tmp_path):
    out = tmp_path / "d"
    run_scene(scene(out), progress=False)
    changed = scene(out, E=6e7)
    changed["bcs"][1]["displacement"] = -2e-3
    with pytest.raises(CheckpointError) as e:
        run_scene(changed, restart=True, progress=False)
    msg = str(e.value)
    assert "materials.m.E: 50000000.0 -> 60000000.0" in msg
    assert "bcs[1].values[0]: [1, -0.001] -> [1, -0.002]" in msg
    assert "run without --restart" in msg
    meta = json.loads(str(np.load(_ck(out, 4))["__meta__"]))
    assert len(meta["physics_hash"]) == 64 and meta["femdem_version"]


def test_changed_completed_load_steps_are_refused(tmp_path):
    out = tmp_path / "e"
    run_scene(scene(out, steps=2, final=0.5), progress=False)
    with pytest.raises(CheckpointError, match=r"load.factors up to the checkpoint \(step 2\) changed"):
        run_scene(scene(out, steps=3, final=0.5), restart=True, progress=False)


def test_more_load_steps_and_new_output_options_are_allowed(tmp_path, full):
    """Run half of the load, then extend the run to the full load (4 steps) with other outputs:
    the same numbers as the uninterrupted run."""
    out = tmp_path / "f"
    run_scene(scene(out, steps=2, final=0.5), progress=False)
    more = scene(out, steps=4, final=1.0, fields=True, log_steps=False)
    more["solver"] = {"rtol": 1e-10, "max_iterations": 30}  # Newton knobs may change too
    res = run_scene(more, restart=True, progress=False)
    assert len(res.history) == 5
    np.testing.assert_allclose(forces(res), forces(full), rtol=1e-9)
