"""The RVE-scene and Chapter 2 examples at their smoke size (moved to tests/examples next)."""

import importlib.util
import math
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[2]


def _example(name):
    spec = importlib.util.spec_from_file_location(f"example_{name}", ROOT / "examples" / f"{name}.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_example_biaxial_2d(tmp_path):
    ex = _example("rve_biaxial_2d")
    out = ex.run(ex.setup(smoke=True, out_dir=str(tmp_path)))
    assert 20.0 < out["peak_friction_angle"] < 40.0
    assert out["lateral_stress_error"] < 0.15
    assert out["result"].packing["n"] == 40
    fig = ex.plot(out, show=False, path=str(tmp_path / "summary.png"))
    assert (tmp_path / "summary.png").stat().st_size > 0
    assert fig.axes[2].lines[1].get_ydata()[0] == out["peak_friction_angle"]  # the shear stage's peak


def test_example_triaxial_3d(tmp_path):
    import meshio

    ex = _example("rve_triaxial_3d")
    out = ex.run(ex.setup(smoke=True, out_dir=str(tmp_path)))
    assert 20.0 < out["peak_friction_angle"] < 40.0
    assert out["lateral_stress_error"] < 0.15
    res = out["result"]
    assert math.isclose(res["axial_strain"][-1], 0.03, rel_tol=1e-9)
    m = meshio.read(res.vtu[-1])  # spheres as triangulated hulls
    assert {c.type for c in m.cells} == {"triangle", "line"}
    assert set(np.unique(m.point_data["grain_id"])) == set(range(40)) | {-1}


@pytest.mark.parametrize("name", ["ch2_peak_strength", "ch2_friction_sweep", "ch2_critical_state"])
def test_example_smoke_number(name):
    ex = _example(name)
    out = ex.run(ex.setup(smoke=True))
    lo, hi = ex.SMOKE_RANGE
    assert lo <= out["number"] <= hi, (name, out["number"])
