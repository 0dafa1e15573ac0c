"""Drained biaxial compression of a periodic RVE of polydisperse discs (2D, plane strain).

The standalone-RVE counterpart of what every Gauss point of an FE² run does. A periodic cell of
polydisperse discs (the thesis' Chapter 2 grading: mean diameter 0.6 mm, +/- 66.74 %, mu = 0.5)
is packed at random, consolidated isotropically to p = 100 kPa with low friction (mu = 0.1 while
compressing: a dense sample), and then compressed along y with the lateral stress sigma_xx held
at the confining pressure by the cell's stress servo (drained biaxial test). The scene is
``scenes/rve_biaxial_2d.toml``; ``setup()`` reads it, ``run()`` executes it with
:func:`rve.scene.run_rve_scene` (CSV, PNG plots, VTU snapshots, checkpoints under
``results/``).

What to expect: a dense disc packing reaches its peak stress ratio within a few per cent of
axial strain, dilates (volumetric strain turns negative, i.e. the sample expands) and softens
toward a critical-state friction angle. Frictional discs cannot interlock the way angular grains
do, so their strength is modest: with mu = 0.5 the literature (and the thesis' Chapter 2) gives
peak mobilized friction angles of about 20-30 degrees.

**The documented number**: the peak mobilized friction angle phi_peak = max over the shear stage
of asin((s1 - s2) / (s1 + s2)) (thesis Eq. 2.2). Measured here (2026-12-20, after the
RVE-response fix of issue 12, whose quasi-static stress holds no dashpot of the imposed rate):
23.5 degrees at the full size (400 discs, 10 % axial strain, seed 0, 9 s; over its last 5
increments the stress ratio averages q/p = 0.28, i.e. ~17 degrees; before the fix 27.4 and
0.32), 29.6 degrees at the smoke size (``FEMDEM_SMOKE=1``: 40 discs, 4 %, seed 0; 31.7 before;
40 discs of a 5:1 grading are far from a representative volume).
``tests/examples/test_rve_scene_examples.py`` bounds phi_peak at the smoke size by the measured seed
scatter (``python tools/seed_scatter.py``, 8 packing seeds: 32.1 +- 3.3 degrees; the test accepts
mean +- 3.5 sd) and checks it against Eq. 2.2 recomputed from the written stresses; the servo's
largest lateral stress error by mean + 3.5 sd of the same seeds (0.071 +- 0.013; 2.8 % at the
full size).

Run it:  ``python examples/rve_biaxial_2d.py`` (plots at the end), or ``FEMDEM_SMOKE=1 python
examples/rve_biaxial_2d.py`` for the tiny size, or ``femdem rve scenes/rve_biaxial_2d.toml``.
"""

from __future__ import annotations

import os
import tomllib
from pathlib import Path

SCENE = Path(__file__).resolve().parent.parent / "scenes" / "rve_biaxial_2d.toml"


def setup(smoke: bool | None = None, out_dir: str | None = None) -> dict:
    """The scene as a dict (``scenes/rve_biaxial_2d.toml``, shrunk at the smoke size)."""
    from rve.util.smoke import smoke_requested

    with open(SCENE, "rb") as fh:
        scene = tomllib.load(fh)
    scene["rve"]["name"] = "rve_biaxial_2d"
    if smoke_requested(smoke):
        scene["grains"]["n"] = 40
        scene["cell"]["steps_per_increment"] = 400
        scene["path"][0].update(strain=0.04, increments=10)
        scene["output"].update(vtu_every=0, dir="results/rve_biaxial_2d_smoke")
    if out_dir is not None:
        scene["output"]["dir"] = out_dir
    return scene


def run(scene: dict | None = None, progress: bool = False) -> dict:
    """Run the scene; return the result and the documented number."""
    from rve.scene import run_rve_scene

    res = run_rve_scene(scene or setup(), progress=progress)
    shear = res.stage_rows("shear")
    confining = res.scene.path[0].confining
    return {
        "result": res,
        "axial_strain": res["axial_strain"],
        "q_over_p": res["q_over_p"],
        "volumetric_strain": res["volumetric_strain"],
        "friction_angle": res["friction_angle"],
        "peak_friction_angle": float(res["friction_angle"][shear].max()),
        "number": float(res["friction_angle"][shear].max()),
        "lateral_stress_error": float(abs(-res["s_xx"][shear] / confining - 1.0).max()),
    }


def plot(out: dict, show: bool = True, path: str | None = None):
    """Stress ratio, volumetric strain and mobilized friction angle against the axial strain."""
    from rve.diagnostics import plot_drained

    return plot_drained(
        out["axial_strain"],
        out["q_over_p"],
        out["volumetric_strain"],
        out["friction_angle"],
        title=f"2D drained biaxial, {out['result'].packing['n']} discs: "
        f"peak friction angle {out['peak_friction_angle']:.1f} deg",
        peak=out["peak_friction_angle"],
        path=path,
        show=show,
    )


if __name__ == "__main__":
    import sys

    sys.path.insert(0, str(Path(__file__).resolve().parent.parent))  # a checkout, not installed
    o = run(setup(), progress=True)
    print(
        f"peak mobilized friction angle: {o['peak_friction_angle']:.2f} deg; "
        f"max lateral stress error {100 * o['lateral_stress_error']:.1f} %; output in {o['result'].out_dir}"
    )
    plot(o, path=os.path.join(o["result"].out_dir, "summary.png"))
