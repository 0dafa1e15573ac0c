"""examples/rve_biaxial_2d.py and rve_triaxial_3d.py at their smoke size: the scenes' drained tests."""

import math

import numpy as np


def test_biaxial_2d_holds_its_lateral_stress_and_plots_its_peak(example, tmp_path):
    ex = example("rve_biaxial_2d")
    out = ex.out
    assert 20.0 < out["peak_friction_angle"] < 40.0
    assert out["lateral_stress_error"] < 0.15
    assert out["result"].packing["n"] == 40
    fig = ex.module.plot(out, show=False, path=str(tmp_path / "summary.png"))
    assert (tmp_path / "summary.png").stat().st_size > 0
    assert fig.axes[2].lines[1].get_ydata()[0] == out["peak_friction_angle"]  # the shear stage's peak


def test_triaxial_3d_reaches_its_strain_and_writes_sphere_hulls(example):
    import meshio

    out = example("rve_triaxial_3d").out
    assert 20.0 < out["peak_friction_angle"] < 40.0
    assert out["lateral_stress_error"] < 0.15
    res = out["result"]
    assert math.isclose(res["axial_strain"][-1], 0.03, rel_tol=1e-9)
    m = meshio.read(res.vtu[-1])  # spheres as triangulated hulls
    assert {c.type for c in m.cells} == {"triangle", "line"}
    assert set(np.unique(m.point_data["grain_id"])) == set(range(40)) | {-1}
