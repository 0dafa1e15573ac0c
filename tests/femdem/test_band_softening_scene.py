"""scenes/fe2_band_softening.toml is the full-size scene of docs/localization.md's band past the
peak: the band scene as examples/fe2_band_study.py builds it with ``--cells 8 16 --grains 64
--strain 0.1 --steps 50 --relaxation-steps 10``. The file is what a user runs with ``femdem run``;
the study is what printed the documented numbers. This test keeps the two from drifting apart."""

import math
import os
import tomllib

from example_runs import load_example

study = load_example("fe2_band_study")
ROOT = os.path.join(os.path.dirname(__file__), "..", "..")
SCENE = os.path.join(ROOT, "scenes", "fe2_band_softening.toml")


def _same(a, b) -> bool:
    """Equal, floats to the last bits (the study writes -0.1 x 0.1, the file -1.0e-2)."""
    if isinstance(a, dict) and isinstance(b, dict):
        return a.keys() == b.keys() and all(_same(a[k], b[k]) for k in a)
    if isinstance(a, list) and isinstance(b, list):
        return len(a) == len(b) and all(_same(x, y) for x, y in zip(a, b))
    if isinstance(a, float) or isinstance(b, float):
        return math.isclose(a, b, rel_tol=1e-15, abs_tol=0.0)
    return a == b


def _scene():
    with open(SCENE, "rb") as f:
        return tomllib.load(f)


def test_the_scene_is_the_studys_full_size(tmp_path):
    sc = _scene()
    ref = study.setup([8, 16], 64, 0.1, 50, str(tmp_path), "dynamic_relaxation", 10)
    for key in ("mesh", "materials", "regions", "bcs", "load", "solver"):
        assert _same(sc[key], ref[key]), key
    assert sc["output"]["reactions"] == ref["output"]["reactions"]


def test_the_scene_loads_and_drives_past_the_peak_with_dynamic_relaxation():
    from femdem.scene import load_scene

    spec = load_scene(_scene())
    assert spec.solver.method == "dynamic_relaxation"
    assert spec.checkpoint.every > 0  # a stop or a kill leaves a checkpoint to restart from
