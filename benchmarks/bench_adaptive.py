"""The dem model's adaptive option: DEM work saved against the error it introduces.

Runs the FE² demo scene (scenes/fe2_demo.toml, 36 RVEs) with ``adaptive_strain`` = 0 (every
point runs DEM at every Newton iterate: the reference) and with larger bounds, and prints a table:
RVE updates, tangent-only updates, DEM steps, CPU seconds, and the error of the platen-force curve
(max |F - F_ref| / max |F_ref - F_0| over the load steps).

    python benchmarks/bench_adaptive.py [--bounds 0 2e-4 5e-4 1e-3] [--steps 10] [--reversal]

``--scene band``: the band scene (scenes/fe2_biaxial_band.toml as benchmarks/bench_band.py sets it
up, through the peak into localization) at a small size (``--cells``, ``--grains``, ``--steps``),
over ``--seeds`` packing seeds: per seed and bound the same table, then the RVE updates saved
(1 - updates / updates at bound 0) and the force-curve error as mean +- standard deviation over
the seeds; ``--write`` puts that block into docs/performance.md and docs/localization.md.

    python benchmarks/bench_adaptive.py --scene band --bounds 0 2e-4 1e-3 --seeds 2 --write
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


#: the block --write fills in docs/performance.md and docs/localization.md (rve.util.docblock)
DOC_BLOCK = "bench_adaptive_band"
DOCS = [os.path.join(HERE, "..", "docs", n) for n in ("performance.md", "localization.md")]


def band_scene(cells, grains: int, steps: int, seed: int, out: str) -> dict:
    """The band scene as benchmarks/bench_band.py runs it, at ``cells`` with ``grains``-disc RVEs."""
    sys.path.insert(0, HERE)
    sys.path.insert(0, os.path.join(HERE, "..", "examples"))
    import bench_band

    d = bench_band.scene({"cells": list(cells), "steps": steps, "n_grains": grains}, out)
    for m in d["materials"].values():
        m["seed"] = seed
    return d


def run(bound: float, steps: int, out: str, reversal: bool = False, scene: dict | None = None) -> dict:
    from femdem.scene import load_scene
    from femdem.solver import FE2Solver

    if scene is not None:
        d = scene
        d["output"]["dir"] = out
    else:
        with open(SCENE, "rb") as f:
            d = tomllib.load(f)
    if scene is not None:
        pass
    elif reversal:  # load to 1, unload to 0.4, reload to 1: points unload far from failure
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
    failed = ""
    try:
        sol.run(progress=False)
    except Exception as e:  # a run that stops is compared over what it committed
        failed = f"{type(e).__name__} at load factor {sol.lam:.3g}"
    cpu = time.process_time() - t0
    F = -np.array([h["F_top_y"] for h in sol.history])
    models = [r.model for r in sol.regions]
    return {
        "bound": bound,
        "F": F,
        "failed": failed,
        "cpu": cpu,
        "dem_steps": sum(m.dem_steps for m in models),
        "rve_updates": sum(m.rve_updates for m in models),
        "tangent_updates": sum(m.tangent_updates for m in models),
        "iterations": int(sum(h.get("iterations", 0) for h in sol.history)),
    }


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--bounds", type=float, nargs="+", default=[0.0, 2e-4, 5e-4, 1e-3])
    ap.add_argument("--steps", type=int, default=None, help="load steps (demo 10, band 15)")
    ap.add_argument("--scene", choices=["demo", "band"], default="demo")
    ap.add_argument("--cells", type=int, nargs=2, default=[3, 6], help="band: quadrilaterals")
    ap.add_argument("--grains", type=int, default=16, help="band: discs per RVE")
    ap.add_argument("--seeds", type=int, default=2, help="band: packing seeds 1..N")
    ap.add_argument("--write", action="store_true", help="band: write the block into the docs")
    ap.add_argument("--out", default="/tmp/femdem_bench_adaptive")
    ap.add_argument(
        "--reversal",
        action="store_true",
        help="load to the scene's platen strain, unload to 0.4 of it, reload (3 x --steps load steps)",
    )
    a = ap.parse_args(argv)
    if a.scene == "band":
        return band_main(a)
    a.steps = a.steps or 10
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


def _err(r, ref) -> float:
    """max |F - F_ref| / max |F_ref - F_0| over the load steps both runs committed."""
    n = min(len(r["F"]), len(ref["F"]))
    span = np.max(np.abs(ref["F"][:n] - ref["F"][0]))
    return float(np.max(np.abs(r["F"][:n] - ref["F"][:n])) / span) if span > 0 else 0.0


def band_main(a) -> int:
    steps = a.steps or 15
    if a.bounds[0] != 0.0:
        raise SystemExit("--bounds: the first must be 0 (the reference)")
    nx, ny = a.cells
    lines = [
        f"Band scene (scenes/fe2_biaxial_band.toml as benchmarks/bench_band.py runs it: noise floor, "
        f"6 % axial strain) at {nx} x {ny} quadrilaterals ({4 * nx * ny} RVEs of {a.grains} discs), "
        f"{steps} load steps, packing seeds 1..{a.seeds}; serial, "
        f"{platform.processor() or platform.machine()}, "
        f"{os.cpu_count()} cores, numba threads {os.environ.get('NUMBA_NUM_THREADS', 'default')}, "
        f"run {time.strftime('%Y-%m-%d')}, load average {os.getloadavg()[0]:.1f} at the start.",
        "",
        "| seed | adaptive_strain | Newton its | RVE (DEM) updates | tangent-only updates | DEM steps "
        "| CPU s | force-curve error | reached |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    saved = {b: [] for b in a.bounds[1:]}
    errs = {b: [] for b in a.bounds[1:]}
    for seed in range(1, a.seeds + 1):
        rows = []
        for b in a.bounds:
            sc = band_scene(a.cells, a.grains, steps, seed, "")
            rows.append(run(b, steps, os.path.join(a.out, f"band_s{seed}_b{b:g}"), scene=sc))
        ref = rows[0]
        for r in rows:
            e = _err(r, ref)
            reached = r["failed"] or "end"
            lines.append(
                f"| {seed} | {r['bound']:g} | {r['iterations']} | {r['rve_updates']} | "
                f"{r['tangent_updates']} | {r['dem_steps']} | {r['cpu']:.1f} | {100 * e:.2f} % | {reached} |"
            )
            if r["bound"] > 0:
                saved[r["bound"]].append(1.0 - r["rve_updates"] / ref["rve_updates"])
                errs[r["bound"]].append(e)
        print("\n".join(lines[-len(rows) :]), flush=True)
    lines += ["", f"Over the {a.seeds} seeds (mean +- standard deviation):", ""]
    lines += ["| adaptive_strain | RVE updates saved | force-curve error |", "|---|---|---|"]
    for b in a.bounds[1:]:
        s, e = np.array(saved[b]), np.array(errs[b])
        lines.append(
            f"| {b:g} | {100 * s.mean():.1f} +- {100 * s.std():.1f} % "
            f"| {100 * e.mean():.2f} +- {100 * e.std():.2f} % |"
        )
    lines.append(f"\nload average {os.getloadavg()[0]:.1f} at the end.")
    text = "\n".join(lines)
    print(text)
    if a.write:
        from rve.util.docblock import replace_doc_block

        for path in DOCS:
            replace_doc_block(path, DOC_BLOCK, text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
