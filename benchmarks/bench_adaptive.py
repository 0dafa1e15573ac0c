"""The dem model's adaptive option: DEM work saved against the error it introduces.

Runs the FE² demo scene (scenes/fe2_demo.toml, 36 RVEs) with ``adaptive_strain`` = 0 (every
point runs DEM at every Newton iterate: the reference) and with larger bounds, and prints a table:
RVE updates, tangent-only updates, DEM steps, CPU seconds, and the error of the platen-force curve
(max |F - F_ref| / max |F_ref - F_0| over the load steps).

    python benchmarks/bench_adaptive.py [--bounds 0 2e-4 5e-4 1e-3] [--steps 10] [--reversal]
"""

from __future__ import annotations

import argparse
import os
import platform
import sys
import time
import tomllib

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
SCENE = os.path.join(HERE, "..", "scenes", "fe2_demo.toml")


def run(bound: float, steps: int, out: str, reversal: bool = False) -> dict:
    from femdem.scene import load_scene
    from femdem.solver import FE2Solver

    with open(SCENE, "rb") as f:
        d = tomllib.load(f)
    if reversal:  # load to 1, unload to 0.4, reload to 1: points unload far from failure
        up = [k / steps for k in range(1, steps + 1)]
        down = [1.0 - 0.6 * k / steps for k in range(1, steps + 1)]
        back = [0.4 + 0.6 * k / steps for k in range(1, steps + 1)]
        d["load"] = {"factors": up + down + back}
    else:
        d["load"]["steps"] = steps
    d["checkpoint"]["every"] = 0
    d["output"].update({"dir": out, "fields": False, "plot": False})
    for m in d["materials"].values():
        m["adaptive_strain"] = bound
    sol = FE2Solver(load_scene(d))
    t0 = time.process_time()
    res = sol.run(progress=False)
    cpu = time.process_time() - t0
    models = [r.model for r in sol.regions]
    return {
        "bound": bound,
        "F": -res.reaction("top", "y"),
        "cpu": cpu,
        "dem_steps": sum(m.dem_steps for m in models),
        "rve_updates": sum(m.rve_updates for m in models),
        "tangent_updates": sum(m.tangent_updates for m in models),
        "iterations": int(sum(h.get("iterations", 0) for h in res.history)),
    }


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--bounds", type=float, nargs="+", default=[0.0, 2e-4, 5e-4, 1e-3])
    ap.add_argument("--steps", type=int, default=10)
    ap.add_argument("--out", default="/tmp/femdem_bench_adaptive")
    ap.add_argument(
        "--reversal",
        action="store_true",
        help="load to the scene's platen strain, unload to 0.4 of it, reload (3 x --steps load steps)",
    )
    a = ap.parse_args(argv)
    rows = [run(b, a.steps, os.path.join(a.out, f"b{b:g}"), a.reversal) for b in a.bounds]
    ref = rows[0]
    span = np.max(np.abs(ref["F"] - ref["F"][0]))
    with open(SCENE, "rb") as f:
        d = tomllib.load(f)
    top = [b for b in d["bcs"] if b.get("side") == "top" and "displacement" in b][0]
    e = 100.0 * abs(top["displacement"]) / (d["mesh"]["max"][1] - d["mesh"]["min"][1])
    path = (
        f"3 x {a.steps} load steps: {e:.3g} %, back to {0.4 * e:.3g} %, again to {e:.3g} % axial strain"
        if a.reversal
        else f"{a.steps} load steps to {e:.3g} % axial strain"
    )
    print(
        f"# adaptive option, FE² demo scene (36 RVEs of 32 discs, {path}); machine: "
        f"{platform.processor() or platform.machine()}, "
        f"{os.cpu_count()} cores, numba threads {os.environ.get('NUMBA_NUM_THREADS', 'default')}"
    )
    print(
        "| adaptive_strain | Newton its | RVE (DEM) updates | tangent-only updates | DEM steps | CPU s "
        "| force-curve error |"
    )
    print("|---|---|---|---|---|---|---|")
    for r in rows:
        err = np.max(np.abs(r["F"] - ref["F"])) / span if span > 0 else 0.0
        print(
            f"| {r['bound']:g} | {r['iterations']} | {r['rve_updates']} | {r['tangent_updates']} | "
            f"{r['dem_steps']} | {r['cpu']:.1f} | {100 * err:.2f} % |"
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
