"""The strip-footing example (examples/fe2_footing.py, scenes/fe2_footing.toml) at smoke size.

24 triangles with 32-disc RVEs (the scene's packing, 30 DEM steps per increment, no relaxation),
4 load steps to s = 2.4 cm (s / B = 2.4 %). The collapse pressure must be finite and at least the
lower bound derived in docs/localization.md ("Strip footing") from the packing's own RVE-alone
biaxial test: K_p(phi*)^2 q with tan phi* = sin phi_cs (Radenkovic's non-associated reduction at
critical state, psi = 0); the load-settlement curve must have passed a peak or reached a plateau
(the slope of the last step below PLATEAU_SLOPE_RATIO of the first's).
"""

import math
import os
import tomllib

import gmsh  # noqa: F401  (a dependency: a missing gmsh fails, it is not skipped)
import numpy as np
import pytest

from femdem import footing as F

from example_runs import load_example

fe2_footing = load_example("fe2_footing")


def test_curve_summary_finds_peak_and_plateau():
    s = np.linspace(0.0, 0.05, 6)
    rising = 1.0 + 100.0 * s  # straight: no plateau
    out = fe2_footing.curve_summary(s, rising)
    assert not out["peaked"] and not out["plateau"] and out["slope_ratio"] == pytest.approx(1.0)
    peak = np.array([1.0, 3.0, 4.0, 4.5, 4.2, 4.1])
    out = fe2_footing.curve_summary(s, peak)
    assert out["peaked"] and out["plateau"] and out["collapse_pressure"] == 4.5 and out["peak_step"] == 3
    flat = np.array([1.0, 3.0, 4.0, 4.4, 4.6, 4.65])
    out = fe2_footing.curve_summary(s, flat)
    assert not out["peaked"] and out["plateau"]


def test_scene_names_the_mesh_groups():
    """The committed scene validates against the committed mesh (groups by name)."""
    from femdem.scene import load_scene

    here = os.path.join(os.path.dirname(__file__), "..", "..", "scenes", "fe2_footing.toml")
    sc = load_scene(here)
    names = {b.where.params["name"] for b in sc.bcs}
    assert names == {"footing", "symmetry", "far_side", "bottom", "surface"}
    assert sc.output.reactions == ("footing", "bottom")
    with open(here, "rb") as f:
        raw = tomllib.load(f)
    q = next(b["value"] for b in raw["bcs"] if b["type"] == "pressure")
    assert raw["materials"]["sand"]["pressure"] == q  # the initial stress is in equilibrium


@pytest.mark.slow
def test_footing_smoke_collapses_above_the_lower_bound(tmp_path):
    out = fe2_footing.run(fe2_footing.setup(smoke=True, out_dir=str(tmp_path)), progress=False)
    q = out["q"]
    qc = out["collapse_pressure"]
    assert math.isfinite(qc) and qc > q
    phi_cs = out["biaxial"]["phi_cs"]
    assert 0.0 < phi_cs < 60.0
    bound = F.lower_bound_pressure(F.davis_friction_angle(phi_cs, 0.0), q)
    assert qc >= bound, (qc / q, bound / q)
    assert out["plateau"], (out["slope_ratio"], out["pressure"] / q)
    # the curve and the ParaView fields were written
    rows = (tmp_path / "footing_curve.csv").read_text().splitlines()
    assert len(rows) == 1 + 1 + 4
    assert (tmp_path / "shear_strain.xdmf").is_file() and (tmp_path / "shear_strain.h5").is_file()
    # every step converged at rtol or was accepted at the documented noise floor
    h = out["result"].history
    assert all(r["residual_ratio"] <= 5e-2 for r in h[1:])


@pytest.mark.slow
def test_footing_smoke_restart_equals_uninterrupted(tmp_path):
    """The smoke footing (Broyden secant tangents, the noise floor, the displacement-controlled
    footing) restarted from its step-2 checkpoint gives step 3 bit for bit as the uninterrupted
    run does (which wrote that checkpoint on its way)."""

    def config():
        c = fe2_footing.setup(smoke=True, out_dir=str(tmp_path), final=0.75)  # 3 of the 4 steps
        c["scene"]["checkpoint"]["every"] = 2
        return c

    full = fe2_footing.run(config(), progress=False)["result"]
    again = fe2_footing.run(config(), progress=False, restart=True)["result"]  # step 3 only
    assert [h["step"] for h in again.history] == [0, 1, 2, 3]
    assert again.history[3]["iterations"] > 0  # step 3 was computed again, not read back
    for side in ("footing", "bottom"):
        np.testing.assert_array_equal(again.reaction(side, "y"), full.reaction(side, "y"))
        np.testing.assert_array_equal(again.displacement(side, "y"), full.displacement(side, "y"))
    assert again.history[3]["residuals"] == full.history[3]["residuals"]
