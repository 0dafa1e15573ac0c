"""examples/ch2_friction_sweep.py --from-json with several saved runs: merged by mu, checked."""

import json

import pytest

from example_runs import load_example


def _saved(path, mus, mode="box", steps=100):
    runs = []
    for sd in (0, 1):
        rows = [{"mu": mu, "phi_peak": 10.0 + 20 * mu + sd, "phi_cv": 15.0 + mu + sd} for mu in mus]
        runs.append({"seed": sd, "rows": rows, "consolidation": {"steps": steps + sd}})
    cfg = {"n": 400, "axial_strain": 0.25, "increments": 50, "strain_rate": 0.02, "pressure": 100.0}
    cfg.update(mode=mode, hold_steps=2000, aspect=[25.3, 22.15], mus=list(mus))
    res = {"seeds": [0, 1], "runs": runs, "config": cfg, "seconds": {"consolidation": 1.0, "tests": 2.0}}
    res["loadavg"] = [3.0, 0, 0]
    path.write_text(json.dumps(res))
    return str(path)


def test_merge_sorts_by_mu_and_recomputes_the_per_seed_numbers(tmp_path):
    mod = load_example("ch2_friction_sweep")
    a = _saved(tmp_path / "a.json", (0.1, 0.5))
    b = _saved(tmp_path / "b.json", (0.3, 0.9))
    res = mod.merge_runs([a, b])
    assert res["config"]["mus"] == [0.1, 0.3, 0.5, 0.9] and res["merged_from"] == 2
    for run in res["runs"]:
        assert [r["mu"] for r in run["rows"]] == [0.1, 0.3, 0.5, 0.9]
        # Phi_peak(0.9) - Phi_peak(0.1) = 20 x 0.8; Phi_cv spread over mu >= 0.4: 0.9 - 0.5
        assert run["number"] == pytest.approx(16.0)
        assert run["phi_cv_spread_mu_ge_0.4"] == pytest.approx(0.4)
    assert res["seconds"] == {"consolidation": 2.0, "tests": 4.0}


@pytest.mark.parametrize(
    "other, message",
    [
        ({"mus": (0.1, 0.9)}, "repeated"),
        ({"mus": (0.3,), "mode": "periodic"}, "config mode"),
        ({"mus": (0.3,), "steps": 7}, "consolidated differently"),
    ],
)
def test_merge_refuses_runs_of_another_setting(tmp_path, other, message):
    mod = load_example("ch2_friction_sweep")
    a = _saved(tmp_path / "a.json", (0.1, 0.5))
    b = _saved(tmp_path / "b.json", other.pop("mus"), **other)
    with pytest.raises(ValueError, match=message):
        mod.merge_runs([a, b])
