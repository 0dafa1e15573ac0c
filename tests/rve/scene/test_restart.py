"""RVE scene restarts: a changed physics parameter is refused, a corrupt progress record falls
back to an older intact checkpoint, a rerun keeps the old CSV until its first row."""

from __future__ import annotations

import copy

import numpy as np
import pytest

from rve.scene import SceneError, run_rve_scene

SCENE = {
    "rve": {"dim": 2, "seed": 3, "name": "restart_rve"},
    "grains": {"n": 16},
    "cell": {"steps_per_increment": 60},
    "path": [
        {"kind": "isotropic", "name": "iso", "strain": 0.001, "increments": 1},
        {"kind": "biaxial", "name": "shear", "strain": 0.003, "increments": 2},
    ],
    "output": {"plots": False, "vtu": False},
}


@pytest.fixture(scope="module")
def first(tmp_path_factory):
    out = tmp_path_factory.mktemp("rve_restart")
    return run_rve_scene(SCENE, out_dir=out, progress=False), out


def test_changed_physics_is_refused(first, tmp_path):
    import shutil

    _, out = first
    shutil.copytree(out, tmp_path / "o")
    sc = copy.deepcopy(SCENE)
    sc["contact"] = {"mu": 0.3}
    with pytest.raises(
        SceneError,
        match=r"physics changed since the checkpoint: law.mu: 0.5 -> 0.3; allowed.*without --restart",
    ):
        run_rve_scene(sc, out_dir=tmp_path / "o", progress=False, restart=True)


def test_corrupt_progress_falls_back(first, tmp_path):
    import shutil

    res, out = first
    o = tmp_path / "o"
    shutil.copytree(out, o)
    (o / "checkpoints" / "progress.json").write_text("{garbage")
    (o / "checkpoints" / "stage_01_shear.npz").write_bytes(b"")  # the newest checkpoint is broken too
    with pytest.warns(RuntimeWarning, match="falling back"):
        again = run_rve_scene(SCENE, out_dir=o, progress=False, restart=True)
    assert again.restarted_from.endswith("stage_00_iso.npz")
    assert np.array_equal(again["q"], res["q"])


def test_a_failing_rerun_keeps_the_old_csv(first, tmp_path, monkeypatch):
    import shutil

    import rve.scene.runner as runner

    _, out = first
    o = tmp_path / "o"
    shutil.copytree(out, o)
    before = (o / "rve.csv").read_bytes(), (o / "scene.json").read_bytes()

    def fails(*a, **k):
        raise RuntimeError("simulated: the packing does not consolidate")

    monkeypatch.setattr(runner, "build_cell", fails)
    with pytest.raises(RuntimeError, match="simulated"):
        run_rve_scene(SCENE, out_dir=o, progress=False)
    assert ((o / "rve.csv").read_bytes(), (o / "scene.json").read_bytes()) == before
    assert not list(o.glob(".rve.csv*"))
