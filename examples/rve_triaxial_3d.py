"""Drained triaxial compression of a periodic RVE of spheres (3D).

A periodic cell of spheres (diameters uniform in 0.8-1.2 mm, mu = 0.5) is packed at random,
consolidated isotropically to p = 100 kPa with low friction (mu = 0.1 while compressing), and
compressed along z with both lateral stresses held at the confining pressure by the cell's
stress servo: the conventional drained triaxial test (sigma_2 = sigma_3). The scene is
``scenes/rve_triaxial_3d.toml``; ``setup()`` reads it and ``run()`` executes it with
:func:`rve.scene.run_rve_scene` (CSV, PNG plots, VTU snapshots of the spheres, checkpoints
under ``results/``).

What to expect: frictional spheres that may roll freely are weak for a granular material:
peak mobilized friction angles (Mohr-Coulomb, sin phi = (s1 - s3) / (s1 + s3)) of roughly
20-30 degrees for mu = 0.5, with dilation of the dense sample after a short contractive phase.

**The documented number**: the peak mobilized friction angle phi_peak over the shear stage.
Measured here (2026-12-20, after the RVE-response fix of issue 12): 28.0 degrees at the full
size (300 spheres, 10 % axial strain, seed 0, 9 s; 29.6 before the fix), 34.8 degrees at the
smoke size (``FEMDEM_SMOKE=1``: 40 spheres, 3 %, seed 0; 29.9 before; seeds 0-5 gave 27-38
degrees then). ``tests/examples/test_rve_scene_examples.py`` bounds phi_peak at the smoke size by the
measured seed scatter (``python tools/seed_scatter.py``, 8 packing seeds: 31.9 +- 4.1 degrees; the
test accepts mean +- 3.5 sd) and checks it against Eq. 2.2 recomputed from the written stresses;
the lateral stresses' largest error by mean + 3.5 sd of the same seeds (0.063 +- 0.012; 2.5 % at
the full size).

Run it:  ``python examples/rve_triaxial_3d.py`` (plots at the end), ``FEMDEM_SMOKE=1 python
examples/rve_triaxial_3d.py``, or ``femdem rve scenes/rve_triaxial_3d.toml``.
"""

from __future__ import annotations

import os
import tomllib
from pathlib import Path

import numpy as np

SCENE = Path(__file__).resolve().parent.parent / "scenes" / "rve_triaxial_3d.toml"


def setup(smoke: bool | None = None, out_dir: str | None = None) -> dict:
    """The scene as a dict (``scenes/rve_triaxial_3d.toml``, shrunk at the smoke size)."""
    from rve.util.smoke import smoke_requested

    with open(SCENE, "rb") as fh:
        scene = tomllib.load(fh)
    scene["rve"]["name"] = "rve_triaxial_3d"
    if smoke_requested(smoke):
        scene["grains"]["n"] = 40
        scene["cell"]["steps_per_increment"] = 300
        scene["path"][0].update(strain=0.03, increments=6)
        scene["output"].update(vtu_every=0, dir="results/rve_triaxial_3d_smoke")
    if out_dir is not None:
        scene["output"]["dir"] = out_dir
    return scene


def run(scene: dict | None = None, progress: bool = False) -> dict:
    """Run the scene; return the result and the documented number."""
    from rve.scene import run_rve_scene

    res = run_rve_scene(scene or setup(), progress=progress)
    shear = res.stage_rows("shear")
    confining = res.scene.path[0].confining
    lateral = np.stack([res["s_xx"][shear], res["s_yy"][shear]])
    return {
        "result": res,
        "axial_strain": res["axial_strain"],
        "q_over_p": res["q_over_p"],
        "volumetric_strain": res["volumetric_strain"],
        "friction_angle": res["friction_angle"],
        "peak_friction_angle": float(res["friction_angle"][shear].max()),
        "number": float(res["friction_angle"][shear].max()),
        "lateral_stress_error": float(np.abs(-lateral / confining - 1.0).max()),
    }


def plot(out: dict, show: bool = True, path: str | None = None):
    """Stress ratio, volumetric strain and mobilized friction angle against the axial strain."""
    from rve.diagnostics import plot_drained

    return plot_drained(
        out["axial_strain"],
        out["q_over_p"],
        out["volumetric_strain"],
        out["friction_angle"],
        title=f"3D drained triaxial, {out['result'].packing['n']} spheres: "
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
