"""FE² demo: plane-strain biaxial compression with a DEM RVE at every Gauss point.

This is what ``make demo`` runs. The macroscale is a DOLFINx P1 triangle mesh of a 5 cm x 10 cm
specimen (scenes/fe2_demo.toml); every Gauss point carries a periodic RVE of 32 polydisperse discs
consolidated at the confining pressure. The top platen moves down by 1 % axial strain in 10 load
steps (pre-peak) while the sides keep a constant pressure; a band of lower-friction grains seeds
localization. At the end it plots the platen force against its displacement and the mobilized
friction angle of every RVE.

The documented number: the peak deviatoric stress ratio ``q/p`` on the platen, (sigma_1 -
sigma_3)/(sigma_1 + sigma_3) from the top reaction and the confining pressure, asserted to be
positive and below 1 at smoke size (FEMDEM_SMOKE=1: 2 load steps, 16-grain RVEs).
"""

from __future__ import annotations

import os
import sys
import tomllib

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
SCENE = os.path.join(HERE, "..", "scenes", "fe2_demo.toml")


def setup(smoke: bool | None = None, out_dir: str | None = None) -> dict:
    """The scene as a dict (smoke size when FEMDEM_SMOKE=1 or smoke=True)."""
    smoke = os.environ.get("FEMDEM_SMOKE") == "1" if smoke is None else smoke
    with open(SCENE, "rb") as f:
        scene = tomllib.load(f)
    if smoke:
        scene["load"]["steps"] = 2
        scene["load"]["final"] = 0.2
        scene["mesh"]["cells"] = [1, 2]
        for m in scene["materials"].values():
            m["n_grains"] = 16
            m["steps_per_increment"] = 30
        scene["checkpoint"]["every"] = 0
    if out_dir is not None:
        scene["output"]["dir"] = out_dir
    return scene


def run(scene: dict, progress: bool = True) -> dict:
    from femdem.solver import run_scene

    res = run_scene(scene, progress=progress)
    F = -res.reaction("top", "y")  # compressive platen force (N per m thickness)
    u = -res.displacement("top", "y")
    width = scene["mesh"]["max"][0] - scene["mesh"]["min"][0]
    p_conf = scene["materials"]["sand"]["pressure"]
    s1 = F / width
    ratio = (s1 - p_conf) / (s1 + p_conf)
    return {"result": res, "u": u, "F": F, "stress_ratio": ratio, "peak_stress_ratio": float(np.max(ratio))}


def plot(out: dict, path: str) -> str:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(1, 1, figsize=(5, 4))
    ax.plot(out["u"] * 1e3, out["stress_ratio"], "o-")
    ax.set_xlabel("platen displacement [mm]")
    ax.set_ylabel(r"$(\sigma_1-\sigma_3)/(\sigma_1+\sigma_3)$")
    ax.set_title("FE² biaxial test: DEM RVEs at Gauss points")
    ax.grid(True, alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def main(argv=None, plot_result: bool = True) -> int:
    """Run the demo; ``plot_result=False`` (``femdem demo --no-plot``) skips the stress-ratio plot."""
    scene = setup()
    scene["output"]["plot"] = plot_result  # reactions.png too
    out = run(scene)
    res = out["result"]
    png = None
    if res.csv_path and plot_result:
        png = plot(out, os.path.join(os.path.dirname(res.csv_path), "stress_ratio.png"))
    print(
        f"peak (s1-s3)/(s1+s3) = {out['peak_stress_ratio']:.3f}"
        + (f"; plot: {png}" if png else "")
        + (f"; reactions: {res.csv_path}" if res.csv_path else "")
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
