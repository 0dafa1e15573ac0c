"""Study drivers (rve.diagnostics.studies): a CSL sweep on tiny cells, saved runs, the Chapter 2 examples' smoke numbers."""

import importlib.util
import os

import numpy as np
import pytest

from rve import diagnostics as D


def _small_box(p):
    from rve.packing import chapter2_recipe

    return chapter2_recipe(n=40, mode="box", seed=2, pressure=p)[0]


def test_critical_state_line_sweep_runs_and_fits():
    """Two pressures, tiny cells: the sweep returns one critical state per pressure and the line
    through them (two points: an exact fit)."""
    res = D.critical_state_line(_small_box, (50.0, 200.0), axial_strain=0.03, increments=4, steps_per_increment=300,
                                p_ref=100.0)
    assert res["p_cs"].shape == (2,) and np.all(np.isfinite(res["e_cs"]))
    assert res["p_cs"][1] > res["p_cs"][0] > 0
    assert res["r2"] == pytest.approx(1.0)
    line = res["Gamma"] - res["lambda"] * np.log10(res["p_cs"] / 100.0)
    assert np.allclose(line, res["e_cs"])
    assert 0 < res["Phi_cs"] < 60


ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__)))))


def _load(name):
    path = os.path.join(ROOT, "examples", name)
    spec = importlib.util.spec_from_file_location(name[:-3], path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


@pytest.mark.parametrize("name", ["ch2_peak_strength.py", "ch2_friction_sweep.py", "ch2_critical_state.py"])
def test_example_smoke_number(name):
    ex = _load(name)
    out = ex.run(ex.setup(smoke=True))
    lo, hi = ex.SMOKE_RANGE
    assert lo <= out["number"] <= hi, (name, out["number"])


def test_save_run_writes_the_numbers_and_every_series(tmp_path):
    import json

    series = [{"axial_strain": np.linspace(0, 0.1, 5), "label": "not an array"}, {"axial_strain": np.arange(3.0)}]
    out = {"number": np.float64(31.5), "rows": [{"mu": 0.5, "ok": np.bool_(True)}], "series": series,
           "config": {"n": np.int64(64), "tracker": object()}, "when": object}
    D.save_run(out, str(tmp_path / "new"), "study")
    tmp_path = tmp_path / "new"
    data = json.loads((tmp_path / "study.json").read_text())
    assert data["number"] == 31.5 and data["rows"] == [{"mu": 0.5, "ok": True}]
    assert data["config"] == {"n": 64} and "series" not in data and isinstance(data["when"], str)
    with np.load(tmp_path / "study.npz") as z:
        assert sorted(z.files) == ["axial_strain_0", "axial_strain_1"]
        assert np.array_equal(z["axial_strain_1"], np.arange(3.0))
