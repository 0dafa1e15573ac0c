"""examples/rve_biaxial_2d.py and rve_triaxial_3d.py at their smoke size: the scenes' drained tests."""

import math

import numpy as np
import pytest

from example_runs import seed_scatter

#: the smoke runs' seed scatter: tests/examples/seed_scatter.json, written by ``python
#: tools/seed_scatter.py --seeds 0-7 --examples rve_biaxial_2d,rve_triaxial_3d --json ...``
#: (2026-12-22, 8 packing seeds; it reproduced the numbers of the first run of the day to the
#: digits printed: peak 32.14 +- 3.31 / 31.86 +- 4.08 deg, lateral error 0.0709 +- 0.0126 /
#: 0.0629 +- 0.0116)

#: a seed-0 value outside mean +- K sd is a 1-in-2000 draw of a normal scatter: a changed response
K = 3.5


def check_against_scatter_and_stresses(name, out, dim):
    """The peak is the one Eq. 2.2 gives from the written stress components (recomputed here from
    the principal stresses of the s_* columns over the shear stage), and the peak and the servo's
    lateral error lie in the band of the measured seed scatter (not picked: at 40 grains the seeds
    scatter by +-3-4 degrees, so no band narrower than this is honest at the smoke size)."""
    from rve.loading.base import VOIGT_NAMES

    res = out["result"]
    rows = res.stage_rows("shear")
    names = VOIGT_NAMES[dim]
    phi = []
    for k in np.flatnonzero(rows):
        v = [res[f"s_{c}"][k] for c in names]
        sig = (
            np.array([[v[0], v[2]], [v[2], v[1]]])
            if dim == 2
            else np.array([[v[0], v[5], v[4]], [v[5], v[1], v[3]], [v[4], v[3], v[2]]])
        )
        lam = -np.linalg.eigvalsh(sig)  # compression positive, descending
        phi.append(np.degrees(np.arcsin((lam.max() - lam.min()) / (lam.max() + lam.min()))))
    assert out["peak_friction_angle"] == pytest.approx(max(phi), abs=1e-6)
    n, (m, sd), (lm, lsd) = seed_scatter(name)
    assert n == 8
    assert m - K * sd < out["peak_friction_angle"] < m + K * sd
    assert out["lateral_stress_error"] < lm + K * lsd


def test_biaxial_2d_holds_its_lateral_stress_and_plots_its_peak(example, tmp_path):
    ex = example("rve_biaxial_2d")
    out = ex.out
    check_against_scatter_and_stresses("rve_biaxial_2d", out, 2)
    assert out["result"].packing["n"] == 40
    fig = ex.module.plot(out, show=False, path=str(tmp_path / "summary.png"))
    assert (tmp_path / "summary.png").stat().st_size > 0
    assert fig.axes[2].lines[1].get_ydata()[0] == out["peak_friction_angle"]  # the shear stage's peak


def test_triaxial_3d_reaches_its_strain_and_writes_sphere_hulls(example):
    import meshio

    out = example("rve_triaxial_3d").out
    check_against_scatter_and_stresses("rve_triaxial_3d", out, 3)
    res = out["result"]
    assert math.isclose(res["axial_strain"][-1], 0.03, rel_tol=1e-9)
    m = meshio.read(res.vtu[-1])  # spheres as triangulated hulls
    assert {c.type for c in m.cells} == {"triangle", "line"}
    assert set(np.unique(m.point_data["grain_id"])) == set(range(40)) | {-1}
