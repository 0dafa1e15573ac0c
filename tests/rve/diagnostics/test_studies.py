"""Study drivers (rve.diagnostics.studies): a CSL sweep on tiny cells, run_stage, saved runs."""

import numpy as np
import pytest

from rve import diagnostics as D


def _small_box(p):
    from rve.packing import chapter2_recipe

    return chapter2_recipe(n=40, mode="box", seed=2, pressure=p)[0]


def test_critical_state_line_sweep_runs_and_fits():
    """Two pressures, tiny cells: the sweep returns one critical state per pressure and the line
    through them (two points: an exact fit)."""
    res = D.critical_state_line(
        _small_box, (50.0, 200.0), axial_strain=0.03, increments=4, steps_per_increment=300, p_ref=100.0
    )
    assert res["p_cs"].shape == (2,) and np.all(np.isfinite(res["e_cs"]))
    assert res["p_cs"][1] > res["p_cs"][0] > 0
    assert res["r2"] == pytest.approx(1.0)
    line = res["Gamma"] - res["lambda"] * np.log10(res["p_cs"] / 100.0)
    assert np.allclose(line, res["e_cs"])
    assert 0 < res["Phi_cs"] < 60


def test_save_run_writes_the_numbers_and_every_series(tmp_path):
    import json

    series = [
        {"axial_strain": np.linspace(0, 0.1, 5), "label": "not an array"},
        {"axial_strain": np.arange(3.0)},
    ]
    out = {
        "number": np.float64(31.5),
        "rows": [{"mu": 0.5, "ok": np.bool_(True)}],
        "series": series,
        "config": {"n": np.int64(64), "tracker": object()},
        "when": object,
    }
    D.save_run(out, str(tmp_path / "new"), "study")
    tmp_path = tmp_path / "new"
    data = json.loads((tmp_path / "study.json").read_text())
    assert data["number"] == 31.5 and data["rows"] == [{"mu": 0.5, "ok": True}]
    assert data["config"] == {"n": 64} and "series" not in data and isinstance(data["when"], str)
    with np.load(tmp_path / "study.npz") as z:
        assert sorted(z.files) == ["axial_strain_0", "axial_strain_1"]
        assert np.array_equal(z["axial_strain_1"], np.arange(3.0))


def test_run_stage_drives_any_loading_path():
    """Pure shear (rve.loading) through the Chapter 2 driver: -e on y, +e on x in equal increments,
    so the accumulated axial strain is e, the volumetric strain 0 and the equivalent strain
    sum (de_1 - de_2) / 2 = e (on paper)."""
    from rve.loading import StageSpec

    stage = StageSpec(index=0, name="ps", kind="pure_shear", increments=4, axis=1, strain=0.01)
    out = D.run_stage(_small_box(100.0), stage, steps_per_increment=100, names=("friction_angle",))
    assert out["axial_strain"] == pytest.approx(np.linspace(0.0, 0.01, 5), abs=1e-15)
    assert np.all(np.abs(out["volumetric_strain"]) < 1e-15)
    assert out["equivalent_strain"][-1] == pytest.approx(0.01, rel=1e-12)
    with pytest.raises(ValueError, match="run_stage: give steps_per_increment or strain_rate"):
        D.run_stage(_small_box(100.0), stage)
