"""scenes/fe2_band_softening.toml is the full-size scene of docs/localization.md's band past the
peak: the band scene as examples/fe2_band_study.py builds it with ``--cells 8 16 --grains 64
--strain 0.1 --steps 50 --relaxation-steps 10 --relaxation-predictor extrapolate``. The file is
what a user runs with ``femdem run``; the study is what printed the documented numbers. This test
keeps the two from drifting apart."""

import os
import tomllib

from example_runs import load_example

study = load_example("fe2_band_study")
ROOT = os.path.join(os.path.dirname(__file__), "..", "..")
SCENE = os.path.join(ROOT, "scenes", "fe2_band_softening.toml")


def _scene():
    with open(SCENE, "rb") as f:
        return tomllib.load(f)


def test_the_scene_is_the_studys_full_size(tmp_path):
    sc = _scene()
    ref = study.setup([8, 16], 64, 0.1, 50, str(tmp_path), "dynamic_relaxation", 10)
    ref["solver"]["relaxation_predictor"] = "extrapolate"  # the study's --relaxation-predictor
    for key in ("mesh", "materials", "regions", "bcs", "load", "solver"):
        assert sc[key] == ref[key], key  # exactly: a last-bit change moves the curve (docs)
    assert sc["output"]["reactions"] == ref["output"]["reactions"]


def test_the_scene_validates_with_dynamic_relaxation_and_checkpoints():
    from femdem.scene import load_scene

    spec = load_scene(_scene())
    assert spec.solver.method == "dynamic_relaxation"
    assert spec.checkpoint.every > 0  # a stop or a kill leaves a checkpoint to restart from
