"""Full-size FE² biaxial test in which a shear band forms (scenes/fe2_biaxial_band.toml).

In the spirit of Guo & Zhao (2014): a 5 cm x 10 cm plane-strain specimen on 8 x 16 bilinear
quadrilaterals (4 Gauss points each: 512 RVEs of 32 discs), smooth platens, a constant confining
pressure of 10 kPa, and one small region of lower-friction grains on the left edge as the
imperfection. The RVE tangent is corrected by secants (``tangent_update = "broyden"``) and every
Newton correction is bounded by a trust region (``max_strain_correction``); without them Newton
stalls at the peak. See docs/performance.md for the full run (tens of minutes on one core)
measured before the servo-after-restore fix; since the fix Newton stops one step past the peak
(2.8 % axial strain; docs/tradeoffs.md, "Shear band").

The numbers below were measured before the RVE-response fix of issue 12 (not rerun). The
documented numbers are the localization index (femdem.localization): the largest cell shear
strain gamma = sqrt(((e_xx - e_yy)/2)^2 + (g_xy/2)^2) over its median at the last step, about 1 in
a uniform specimen (14 at the end of the pre-fix full run of docs/performance.md; 5.1 at the
last step the run now reaches, where the band lies at 49 deg, elongation 4.7), and the band's angle
to the horizontal with its elongation (femdem.localization.shear_band; benchmarks/bench_band.py
sweeps them against mesh, load steps and grains). At smoke size (FEMDEM_SMOKE=1: 2 x 4 elements,
16-grain RVEs, 3 load steps to 0.6 %, pre-peak) the test asserts only that the index is finite
and >= 1 and that the platen force rises above the confinement.

    python examples/fe2_biaxial_band.py              # the full run, then tools/plot_band.py
"""

from __future__ import annotations

import os
import sys
import tomllib

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))
from femdem.localization import localization_index, shear_band  # noqa: E402

HERE = os.path.dirname(os.path.abspath(__file__))
SCENE = os.path.join(HERE, "..", "scenes", "fe2_biaxial_band.toml")


def setup(smoke: bool | None = None, out_dir: str | None = None) -> dict:
    """The scene as a dict (smoke size when FEMDEM_SMOKE=1 or smoke=True)."""
    smoke = os.environ.get("FEMDEM_SMOKE") == "1" if smoke is None else smoke
    with open(SCENE, "rb") as f:
        scene = tomllib.load(f)
    if smoke:
        scene["mesh"]["cells"] = [2, 4]
        scene["load"]["steps"] = 3
        scene["load"]["final"] = 0.1
        for m in scene["materials"].values():
            m["n_grains"] = 16
            m["steps_per_increment"] = 30
        scene["regions"][0]["where"]["radius"] = 0.02
        scene["checkpoint"]["every"] = 0
        scene["output"]["fields"] = False
    if out_dir is not None:
        scene["output"]["dir"] = out_dir
    return scene


def run(scene: dict, progress: bool = True) -> dict:
    from femdem.scene import load_scene
    from femdem.solver import FE2Solver

    solver = FE2Solver(load_scene(scene))
    res = solver.run(progress=progress)
    _, strain, _ = solver._cell_fields()
    band = shear_band(solver.cell_centroids, strain, comm=solver.comm)
    F = -res.reaction("top", "y")
    width = scene["mesh"]["max"][0] - scene["mesh"]["min"][0]
    p_conf = scene["materials"]["sand"]["pressure"]
    s1 = F / width
    ratio = (s1 - p_conf) / (s1 + p_conf)
    return {
        "result": res,
        "F": F,
        "stress_ratio": ratio,
        "peak_stress_ratio": float(np.max(ratio)),
        "localization_index": localization_index(strain, comm=solver.comm),
        "band_angle": abs(band["angle"]),
        "band_kinematic_angle": abs(band["kinematic_angle"]),
        "band_elongation": band["elongation"],
    }


def main(argv=None) -> int:
    out = run(setup())
    print(
        f"peak (s1-s3)/(s1+s3) = {out['peak_stress_ratio']:.3f}; localization index "
        f"{out['localization_index']:.2f}; band at {out['band_angle']:.0f} deg to the horizontal "
        f"(kinematic {out['band_kinematic_angle']:.0f} deg, elongation {out['band_elongation']:.1f}); "
        f"fields in {out['result'].output_dir} "
        "(python tools/plot_band.py DIR draws the band)"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
