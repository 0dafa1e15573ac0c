"""Outputs a crash cannot destroy: a run killed (SIGKILL) at several points leaves fields.xdmf
whose every listed step reads back; a full disk ends with one message and no temporary files;
a new run keeps the old results until its first load step."""

from __future__ import annotations

import errno
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
pytestmark = pytest.mark.serial
TOP = -1.0e-3


def scene_text(out: Path, steps: int, cells=(4, 8)) -> str:
    return f"""
[scene]
name = "kill_me"
[mesh]
kind = "rectangle"
min = [0.0, 0.0]
max = [0.05, 0.1]
cells = [{cells[0]}, {cells[1]}]
[materials.m]
model = "linear_elastic"
E = 50.0e6
nu = 0.3
[[bcs]]
type = "platen"
side = "bottom"
displacement = 0.0
rough = true
[[bcs]]
type = "platen"
side = "top"
displacement = {TOP}
rough = true
[load]
steps = {steps}
[output]
dir = "{out}"
plot = false
"""


def env():
    e = dict(os.environ, PYTHONPATH=str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", ""))
    e.setdefault("NUMBA_CACHE_DIR", str(ROOT / ".numba_cache"))
    return e


READ = """
import json, sys
import numpy as np
from femdem.io.fieldindex import read_fields
grids = read_fields(sys.argv[1])
print(json.dumps([[g["time"], float(np.max(np.abs(g["displacement"][:, 1]))),
                   float(np.abs(g["stress"]).max())] for g in grids]))
"""


def read_back(out: Path) -> list:
    """(load factor, max |u_y|, max |stress|) of every grid the index lists, read in a process
    without DOLFINx (h5py and the wheel's HDF5 cannot share one)."""
    r = subprocess.run(
        [sys.executable, "-c", READ, str(out)], capture_output=True, text=True, env=env(), timeout=120
    )
    assert r.returncode == 0, r.stderr
    return json.loads(r.stdout)


def listed(out: Path) -> int:
    try:
        return len(json.loads((out / "fields" / "index.json").read_text())["steps"])
    except (OSError, ValueError, KeyError):
        return 0


@pytest.mark.parametrize("after", [1, 6, 25])
def test_fields_read_back_after_sigkill(tmp_path, after):
    """Kill the run as soon as the index lists `after` steps (the next step is then being
    written): every listed step reads back, and its top displacement is lambda x the platen's."""
    out = tmp_path / "out"
    scene = tmp_path / "kill.toml"
    scene.write_text(scene_text(out, steps=400))
    p = subprocess.Popen(
        [sys.executable, "-m", "femdem.cli", "run", str(scene), "--no-progress"],
        cwd=tmp_path,
        env=env(),
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
    )
    t0 = time.time()
    while listed(out) < after and p.poll() is None and time.time() - t0 < 180:
        time.sleep(0.002)
    p.send_signal(signal.SIGKILL)
    p.wait(timeout=60)
    assert p.returncode == -signal.SIGKILL, p.stderr.read().decode()[-2000:]
    grids = read_back(out)
    assert len(grids) >= after
    for lam, uy, _ in grids:
        assert uy == pytest.approx(abs(lam * TOP), rel=1e-9, abs=1e-15)
    lams = [g[0] for g in grids]
    assert lams == sorted(lams) and lams[0] == 0.0
    # a write interrupted by the kill may leave a hidden temporary file; the next run removes it
    from femdem.io.fields import remove_temporaries

    remove_temporaries(str(out))
    assert not [f for f in os.listdir(out) if f.endswith(".tmp")]


def _run(scene: dict, **kw):
    from femdem.solver import run_scene

    return run_scene(scene, progress=False, **kw)


def _dict_scene(out: Path, steps=3, fields=True) -> dict:
    return {
        "scene": {"name": "disk"},
        "mesh": {"kind": "rectangle", "min": [0, 0], "max": [0.05, 0.1], "cells": [2, 4]},
        "materials": {"m": {"model": "linear_elastic", "E": 5e7, "nu": 0.3}},
        "bcs": [
            {"type": "platen", "side": "bottom", "displacement": 0.0, "rough": True},
            {"type": "platen", "side": "top", "displacement": TOP},
        ],
        "load": {"steps": steps},
        "output": {"dir": str(out), "plot": False, "fields": fields},
        "checkpoint": {"every": 1},
    }


def test_disk_full_while_writing_fields(tmp_path, monkeypatch):
    """ENOSPC in the third field write: one DiskFullError naming the file and what to do, the
    partial step file removed, the steps already listed kept."""
    from femdem._fenics import io
    from rve.util.files import DiskFullError

    calls = {"n": 0}
    real = io.XDMFFile.write_function

    def full(self, *a, **k):
        calls["n"] += 1
        if (
            calls["n"] > 2 * 6
        ):  # steps 0 and 1 are written (6 functions each: u, stress, strain, 3 diagnostics)
            raise OSError(errno.ENOSPC, "No space left on device")
        return real(self, *a, **k)

    monkeypatch.setattr(io.XDMFFile, "write_function", full)
    with pytest.raises(
        DiskFullError,
        match=r"disk full while writing the fields .*s001_step0000002\.xdmf.*Free "
        r"space.*--restart",
    ):
        _run(_dict_scene(tmp_path))
    files = sorted(os.listdir(tmp_path / "fields"))
    assert not [f for f in files if "step0000002" in f], files
    assert [s["step"] for s in json.loads((tmp_path / "fields" / "index.json").read_text())["steps"]] == [
        0,
        1,
    ]


@pytest.mark.parametrize("what", ["csv", "checkpoint"])
def test_disk_full_csv_and_checkpoint_leave_no_temporary_file(tmp_path, monkeypatch, what):
    import femdem.io.checkpoint as ck
    import femdem.io.output as outmod
    from rve.util.files import DiskFullError

    def full(*a, **k):
        raise OSError(errno.ENOSPC, "No space left on device")

    if what == "csv":
        monkeypatch.setattr(outmod.csv, "writer", full)
    else:
        monkeypatch.setattr(ck.np, "savez", full)
    with pytest.raises(DiskFullError, match="disk full"):
        _run(_dict_scene(tmp_path, fields=False))
    left = [str(p) for p in tmp_path.rglob("*") if ".tmp" in p.name]
    assert not left


def test_disk_full_through_the_cli(tmp_path, monkeypatch, capsys):
    import femdem.io.output as outmod
    from femdem.cli import main

    monkeypatch.setattr(
        outmod.csv, "writer", lambda *a, **k: (_ for _ in ()).throw(OSError(errno.ENOSPC, "full"))
    )
    scene = tmp_path / "s.toml"
    scene.write_text(scene_text(tmp_path / "out", steps=2))
    monkeypatch.chdir(tmp_path)
    assert main(["run", str(scene), "--no-progress"]) == 1
    err = capsys.readouterr().err
    assert err.count("femdem: error:") == 1 and "disk full while writing the reaction CSV" in err
    assert "Traceback" not in err


def test_a_new_run_keeps_old_results_until_its_first_step(tmp_path, monkeypatch):
    """A rerun that fails before its first load step leaves the previous fields and CSV as they were."""
    _run(_dict_scene(tmp_path, steps=2))
    before = {p: (tmp_path / p).read_bytes() for p in ("fields.xdmf", "reactions.csv", "fields/index.json")}
    import femdem.solver as solver

    def fails(self, *a, **k):
        raise solver.ConvergenceError("simulated: the first load step does not converge")

    monkeypatch.setattr(solver.FE2Solver, "_load_step", fails)
    with pytest.raises(solver.ConvergenceError):
        _run(_dict_scene(tmp_path, steps=2))
    for p, data in before.items():
        assert (tmp_path / p).read_bytes() == data, p
    monkeypatch.undo()
    res = _run(_dict_scene(tmp_path, steps=3))  # a successful rerun replaces them
    steps = json.loads((tmp_path / "fields" / "index.json").read_text())["steps"]
    assert [s["step"] for s in steps] == [0, 1, 2, 3] and {s["mesh"] for s in steps} == {"s003_mesh.xdmf"}
    assert not [f for f in os.listdir(tmp_path / "fields") if f.startswith(("s001", "s002"))]
    assert len(res.history) == 4


def test_outputs_are_world_readable(tmp_path):
    old = os.umask(0o022)
    try:
        _run(_dict_scene(tmp_path, steps=1))
    finally:
        os.umask(old)
    for p in [
        tmp_path / "reactions.csv",
        tmp_path / "fields.xdmf",
        *(tmp_path / "fields").iterdir(),
        *(tmp_path / "checkpoints").iterdir(),
    ]:
        assert (p.stat().st_mode & 0o777) == 0o644, p
