"""Study drivers (rve.diagnostics.studies): a CSL sweep on tiny cells, run_stage, saved runs, seed tables."""

import numpy as np
import pytest

from rve import diagnostics as D


def _small_box(p):
    from rve.packing import chapter2_recipe

    return chapter2_recipe(n=40, mode="box", seed=2, pressure=p)[0]


def test_critical_state_line_sweep_against_independent_references():
    """Three pressures, tiny cells (too short for a critical state: this checks the plumbing).
    The states come back in the order of the lateral stresses with p_cs above each (a drained
    compression test: p = sigma_lateral / (1 - sin Phi) > sigma_lateral), and the fitted line and
    its r^2 equal an independent least-squares fit (numpy.polyfit) through the reported points --
    three points, so r^2 < 1 in general."""
    lateral = (50.0, 100.0, 200.0)
    res = D.critical_state_line(
        _small_box, lateral, axial_strain=0.03, increments=4, steps_per_increment=300, p_ref=100.0
    )
    assert res["p_cs"].shape == (3,) and np.all(np.isfinite(res["e_cs"]))
    assert np.all(res["p_cs"] > np.array(lateral)) and np.all(np.diff(res["p_cs"]) > 0)
    assert np.array_equal(res["pressures"], lateral)
    x = np.log10(res["p_cs"] / 100.0)
    slope, icpt = np.polyfit(x, res["e_cs"], 1)
    assert res["lambda"] == pytest.approx(-slope, rel=1e-9, abs=1e-12)
    assert res["Gamma"] == pytest.approx(icpt, rel=1e-12)
    pred = icpt + slope * x
    r2 = 1 - np.sum((res["e_cs"] - pred) ** 2) / np.sum((res["e_cs"] - res["e_cs"].mean()) ** 2)
    assert res["r2"] == pytest.approx(r2, rel=1e-9)
    assert res["Phi_cs"] == pytest.approx(float(np.mean(res["phi_cs_each"])), rel=1e-12)


def test_seed_stats():
    """mean and sample std of the finite values (the doc block: tests/rve/util/test_docblock.py)."""
    m, s, n = D.seed_stats([1.0, 2.0, 4.0, float("nan")])
    assert (m, n) == (pytest.approx(7 / 3), 3)
    assert s == pytest.approx(np.sqrt(((1 - 7 / 3) ** 2 + (2 - 7 / 3) ** 2 + (4 - 7 / 3) ** 2) / 2))
    assert D.format_mean_std([1.0, 3.0], 1) == "2.0 +/- 1.4" and D.format_mean_std([2.0]) == "2.00"
    assert D.format_mean_std([]) == "n/a"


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
