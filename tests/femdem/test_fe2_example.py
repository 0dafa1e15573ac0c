"""The literate example runs at smoke size and gives its documented number."""

from example_runs import load_example


def test_example_biaxial_modulus(tmp_path):
    ex = load_example("fe2_biaxial_elastic")
    out = ex.run(ex.setup(smoke=True, out_dir=str(tmp_path)))
    assert abs(out["modulus_ratio"] - 1.0) < 1e-9
    res = out["result"]
    # the confinement acts from step 0: the lateral stress is -p everywhere
    assert abs(res.history[0]["F_top_y"]) < 1e-6 * ex.P_CONF * ex.W
    assert (tmp_path / "reactions.csv").exists()
