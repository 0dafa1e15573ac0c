"""The literate example runs at smoke size and gives its documented number."""

import importlib.util
import os

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))


def _load():
    path = os.path.join(ROOT, "examples", "fe2_biaxial_elastic.py")
    spec = importlib.util.spec_from_file_location("fe2_biaxial_elastic", path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_example_biaxial_modulus(tmp_path):
    ex = _load()
    out = ex.run(ex.setup(smoke=True, out_dir=str(tmp_path)))
    assert abs(out["modulus_ratio"] - 1.0) < 1e-9
    res = out["result"]
    # the confinement acts from step 0: the lateral stress is -p everywhere
    assert abs(res.history[0]["F_top_y"]) < 1e-6 * ex.P_CONF * ex.W
    assert (tmp_path / "reactions.csv").exists()
