"""The `femdem` console script (femdem.cli): subcommands, exit codes, messages."""

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]

TINY_TOML = """\
[rve]
dim = 2
seed = 2
name = "cli_tiny"

[grains]
n = 30
sizes = { kind = "uniform", low = 0.8e-3, high = 1.2e-3 }

[cell]
steps_per_increment = 100

[[path]]
kind = "biaxial"
strain = 0.004
increments = 2

[output]
plots = false
"""


def femdem(*args, cwd=ROOT):
    env = dict(os.environ)
    env["PYTHONPATH"] = str(ROOT) + os.pathsep + env.get("PYTHONPATH", "")
    env.setdefault("NUMBA_CACHE_DIR", str(ROOT / ".numba_cache"))
    return subprocess.run(
        [sys.executable, "-m", "femdem.cli", *map(str, args)],
        cwd=cwd,
        env=env,
        capture_output=True,
        text=True,
        timeout=300,
    )


def test_rve_on_a_tiny_scene(tmp_path):
    scene = tmp_path / "tiny.toml"
    scene.write_text(TINY_TOML)
    out = tmp_path / "out"
    r = femdem("rve", scene, "--out", out, "--no-progress")
    assert r.returncode == 0, r.stderr
    assert "cli_tiny: 30 grains, 1 stages, 2 increments" in r.stdout
    assert (out / "rve.csv").read_text().count("\n") == 1 + 1 + 2
    assert (out / "vtu" / "grains.pvd").exists() and (out / "checkpoints" / "stage_00_stage0.npz").exists()
    # and continue from the last checkpoint: nothing left to do, the same rows
    again = femdem("rve", scene, "--out", out, "--no-progress", "--restart")
    assert again.returncode == 0, again.stderr
    assert (out / "rve.csv").read_text().count("\n") == 4


def test_bad_scene_exits_2_with_the_message(tmp_path):
    scene = tmp_path / "bad.toml"
    scene.write_text(TINY_TOML.replace('kind = "biaxial"', 'kind = "oedometer"'))
    r = femdem("rve", scene, "--no-progress")
    assert r.returncode == 2
    assert "path[0].kind = 'oedometer'; allowed: one of 'isotropic', 'biaxial'" in r.stderr
    assert "Traceback" not in r.stderr
    missing = femdem("rve", tmp_path / "nope.toml")
    assert missing.returncode == 2 and "allowed: an existing TOML file" in missing.stderr


def test_run_validates_the_fe2_scene_first(tmp_path):
    """`femdem run` rejects a bad FE² scene with its message (pure-Python validation, exit 2)."""
    from femdem.cli import main

    scene = tmp_path / "bad_fe2.toml"
    scene.write_text(
        (ROOT / "scenes" / "fe2_biaxial_elastic.toml")
        .read_text()
        .replace('kind = "rectangle"', 'kind = "blob"')
    )
    assert main(["run", str(scene), "--no-progress"]) == 2


def test_version_and_help():
    r = femdem("version")
    assert r.returncode == 0 and r.stdout.startswith("femdem 0.1.0")
    h = femdem("--help")
    for sub in ("rve", "run", "demo", "clone", "morphology", "version"):
        assert sub in h.stdout
    assert femdem("nonsense").returncode == 2


def _labels(path):
    yy, xx = np.mgrid[0:90, 0:40]
    lab = np.zeros((90, 40), np.int32)
    for k, (cy, a, b) in enumerate([(15, 11, 7), (45, 10, 8), (75, 12, 6)]):
        lab[((yy - cy) / a) ** 2 + ((xx - 20) / b) ** 2 <= 1] = k + 1
    np.save(path, lab)
    return path


def test_morphology_and_clone(tmp_path, capsys):
    from femdem.cli import main

    lab = _labels(tmp_path / "labels.npy")
    assert main(["morphology", str(lab), "--csv", str(tmp_path / "m.csv")]) == 0
    out = capsys.readouterr().out
    assert "3 grains (2D, labels)" in out and "roundness" in out
    assert (tmp_path / "m.csv").read_text().count("\n") == 4
    assert main(["morphology", str(tmp_path / "none.npy")]) == 2

    lib = tmp_path / "lib.npz"
    assert main(["clone", str(lab), "--n", "2", "--out", str(lib), "--no-progress", "--seed", "1"]) == 0
    from rve.scene import read_library

    grains = read_library(lib)
    assert len(grains) == 2 and grains[0].dim == 2
    assert main(["morphology", str(lib)]) == 0
    assert "2 grains (2D, library)" in capsys.readouterr().out


LOG_SCENE = """
[scene]
name = "log_me"
[mesh]
kind = "rectangle"
min = [0.0, 0.0]
max = [0.05, 0.1]
cells = [2, 4]
[materials.m]
model = "linear_elastic"
E = 5.0e7
nu = 0.3
[[bcs]]
type = "platen"
side = "bottom"
displacement = 0.0
rough = true
[[bcs]]
type = "platen"
side = "top"
displacement = -1.0e-3
[load]
steps = 3
[output]
dir = "out"
"""


def test_no_progress_logs_a_summary_and_one_line_per_step(tmp_path):
    (tmp_path / "s.toml").write_text(LOG_SCENE)
    r = femdem("run", "s.toml", "--no-progress", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    out = r.stdout
    assert "estimate: mesh 16 cells x 1 point(s) = 16 material points" in out
    assert "scene 'log_me': 2D" in out and "16 cells x 1 Gauss point(s) on 1 rank(s)" in out
    for k in (1, 2, 3):
        line = [ln for ln in out.splitlines() if ln.startswith(f"step {k}/3 ")]
        assert (
            len(line) == 1
            and f"lambda={k / 3:.4g}" in line[0]
            and "|R|=" in line[0]
            and "imbalance=" in line[0]
        ), out
    png = tmp_path / "out" / "reactions.png"
    assert png.stat().st_size > 5000 and (png.stat().st_mode & 0o777) == (0o666 & ~_umask())


def _umask():
    m = os.umask(0)
    os.umask(m)
    return m


def test_version_flag():
    r = femdem("--version")
    assert r.returncode == 0 and r.stdout.strip() == "femdem 0.1.0"
    assert "docs/scenes.md" in femdem("run", "--help").stdout


def test_under_mpi_only_rank_0_logs(tmp_path):
    mpiexec = Path(sys.executable).with_name("mpiexec")
    if not mpiexec.exists():
        pytest.skip("no mpiexec")
    (tmp_path / "s.toml").write_text(LOG_SCENE)
    env = dict(os.environ, PYTHONPATH=str(ROOT), NUMBA_NUM_THREADS="1")
    r = subprocess.run(
        [str(mpiexec), "-n", "2", sys.executable, "-m", "femdem.cli", "run", "s.toml", "--no-progress"],
        cwd=tmp_path,
        env=env,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert r.returncode == 0, r.stderr
    assert r.stdout.count("step 2/3 ") == 1 and r.stdout.count("estimate:") == 1
    assert "on 2 rank(s)" in r.stdout
