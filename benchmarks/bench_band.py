"""Speed against accuracy where a shear band forms: the FE² biaxial test of scenes/fe2_biaxial_band.toml.

The trade study of bench_tradeoffs.py measures the FE² knobs on the demo scene, which stops
before the peak. Here the specimen is loaded to 6 % axial strain, through the peak into
localization, and each setting changes ONE knob of the full-size scene (8 x 16 quadrilaterals,
30 load steps, 32-disc RVEs). Measured:

    peak / residual friction angle   asin((s1 - s3) / (s1 + s3)) of the platen stress s1 and the
                                     confinement s3: the largest, and the mean over the last 30 %
                                     of the load steps                                      [deg]
    reaction curve error             max over the reference's load factors of |F - F_ref|, in %
                                     of the reference's rise F_ref(peak) - F_ref(0)
    band angle                       femdem.localization.shear_band at the last step: the band
                                     cells' (shear > 2 x median) major axis to the horizontal, its
                                     elongation (a line >> 1, a wedge or blob ~ 1), the zero-extension
                                     (kinematic) angle, and the localization index max / median
    cost                             CPU s, Newton iterations, RVE updates, DEM steps

Every run uses the Newton noise floor (solver.noise_rtol = 5e-2, rtol 1e-2, 25 iterations per
attempt) so that settings finish the load path; the imperfection's radius is widened on coarse meshes
so that it holds at least one cell (max(7 mm, 0.6 x the cell diagonal); the table states it). A
run that still stops reports the load factor it reached and is compared over what it did; its
committed state is in OUT/<knob>_<value>/checkpoints (OUT/reference for the reference), from which a
run with other solver knobs can continue (restart=True).

    python benchmarks/bench_band.py --quick    # ~5 min: 4x8 reference, two rows
    python benchmarks/bench_band.py --write    # ~45 min on one core: the table of docs/tradeoffs.md
"""

from __future__ import annotations

import argparse
import math
import os
import sys
import time

os.environ.setdefault("NUMBA_NUM_THREADS", "1")
HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.join(HERE, "..")
sys.path.insert(0, ROOT)
sys.path.insert(0, HERE)
sys.path.insert(0, os.path.join(ROOT, "examples"))
os.environ.setdefault("NUMBA_CACHE_DIR", os.path.join(ROOT, ".numba_cache"))

import bench_tradeoffs as bt  # noqa: E402  (machine line, number format)
import numpy as np  # noqa: E402

# Newton past the peak: the scene's rtol 1e-2 with a noise floor of 5e-2 and 25 iterations per
# attempt. With 3e-2 and 15 (tried first) the 6x12 and 8x16 runs stopped one step past the peak
# (load factor 0.49): every substep stalled near the floor; 5e-2 and 25 took 6x12 to the end.
NOISE_RTOL = 5e-2
MAX_ITERATIONS = 25
# cells above this x the median shear strain form the band. The runs localize weakly (index 2-3
# at the end: a softened zone rather than a one-element band), so 2 rather than the 3 of
# tools/plot_band.py, which finds no cell in most of them
BAND_THRESHOLD = 2.0
REF = {"cells": [8, 16], "steps": 30, "n_grains": 32}
REF_QUICK = {"cells": [4, 8], "steps": 15, "n_grains": 32}
SWEEPS = {"cells": [[4, 8], [6, 12], [8, 16]], "steps": [15, 30], "n_grains": [16, 32]}
SWEEPS_QUICK = {"cells": [[3, 6], [4, 8]], "n_grains": [16, 32]}
REF_SMOKE = {"cells": [2, 4], "steps": 3, "n_grains": 16}  # checks the script, measures nothing
SWEEPS_SMOKE = {"steps": [2, 3]}


def scene(knobs, out_dir):
    import fe2_biaxial_band

    sc = fe2_biaxial_band.setup(smoke=False, out_dir=out_dir)
    nx, ny = (int(c) for c in knobs["cells"])
    sc["mesh"]["cells"] = [nx, ny]
    sc["load"]["steps"] = int(knobs["steps"])
    for m in sc["materials"].values():
        m["n_grains"] = int(knobs["n_grains"])
    lx = sc["mesh"]["max"][0] - sc["mesh"]["min"][0]
    ly = sc["mesh"]["max"][1] - sc["mesh"]["min"][1]
    diag = math.hypot(lx / nx, ly / ny)
    where = sc["regions"][0]["where"]
    where["radius"] = max(float(where["radius"]), 0.6 * diag)
    sc["solver"]["noise_rtol"] = NOISE_RTOL
    sc["solver"]["max_iterations"] = MAX_ITERATIONS
    sc["checkpoint"]["every"] = 0
    sc["output"].update({"fields": False, "plot": False, "csv": False})
    return sc


def run(knobs, out_dir, log):
    from femdem.localization import shear_band
    from femdem.scene import load_scene
    from femdem.solver import FE2Solver

    sc = scene(knobs, out_dir)
    t0 = time.process_time()
    solver = FE2Solver(load_scene(sc))
    failed = detail = None
    try:
        solver.run(progress=False)
    except Exception as e:  # a setting that stops is a measurement too: keep what it committed
        failed = f"{type(e).__name__}: {str(e).splitlines()[0][:90]}"
        detail = str(e)  # the last attempts and their residuals (results.json)
        log(f"  stopped: {detail}")
    cpu = time.process_time() - t0
    hist = solver.history
    lam = np.array([h["load_factor"] for h in hist])
    F = -np.array([h["F_top_y"] for h in hist])
    width = sc["mesh"]["max"][0] - sc["mesh"]["min"][0]
    s3 = float(sc["materials"]["sand"]["pressure"])
    s1 = F / width
    phi = np.degrees(np.arcsin(np.clip((s1 - s3) / (s1 + s3), -1.0, 1.0)))
    tail = max(1, int(round(0.3 * (len(phi) - 1))))
    _, strain, _ = solver._cell_fields()
    band = shear_band(solver.cell_centroids, strain, threshold=BAND_THRESHOLD, comm=solver.comm)
    models = [r.model for r in solver.regions]
    k_peak = int(np.argmax(F))
    return {
        "lam": lam,
        "F": F,
        "cpu": cpu,
        "failed": failed,
        "failed_detail": detail,
        "lam_end": float(lam[-1]),
        "phi_peak": float(phi.max()),
        "eps_peak": float(lam[k_peak]) * 6.0,
        "phi_res": float(phi[-tail:].mean()) if len(phi) > 1 else float("nan"),
        "band_angle": abs(band["angle"]),
        "band_kin": abs(band["kinematic_angle"]),
        "elongation": band["elongation"],
        "band_cells": band["n_cells"],
        "n_cells": int(len(strain)),
        "li": band["localization_index"],
        "radius_mm": 1e3 * float(sc["regions"][0]["where"]["radius"]),
        "its": int(sum(h.get("iterations", 0) for h in hist)),
        "updates": int(sum(getattr(m, "rve_updates", 0) for m in models)),
        "steps": int(sum(getattr(m, "dem_steps", 0) for m in models)),
        "rves": int(sum(getattr(m, "n_points", 0) for m in models)),
    }


def curve_error(r, ref):
    """max |F - F_ref| over the reference's load factors both runs reached, in % of the
    reference's rise to its peak."""
    keep = ref["lam"] <= r["lam_end"] + 1e-12
    F = np.interp(ref["lam"][keep], r["lam"], r["F"])
    rise = float(ref["F"].max() - ref["F"][0])
    return 100.0 * float(np.max(np.abs(F - ref["F"][keep]))) / rise


def _f(v, nd):
    return "-" if v != v else f"{v:.{nd}f}"


def table(ref_knobs, rows) -> str:
    head = (
        "| knob | value | RVEs | reached [%] | peak phi [deg] (at eps %) | residual phi [deg] | curve "
        "err [%] "
        "| band angle [deg] | elongation | kinematic angle [deg] | band cells | localization index "
        "| imperfection r [mm] | CPU [s] | Newton its | RVE updates | DEM steps |"
    )
    lines = [head, "|" + "---|" * (head.count("|") - 1)]
    for r in rows:
        v = bt.fmt(r["value"]) + (" (ref)" if r["is_ref"] else "")
        reached = f"{6.0 * r['lam_end']:.1f}" + (" (stopped)" if r["failed"] else "")
        lines.append(
            f"| {r['knob']} | {v} | {r['rves']} | {reached} | {r['phi_peak']:.1f} ({r['eps_peak']:.1f}) | "
            f"{r['phi_res']:.1f} | {bt.fmt(r['err'], 1)} | {_f(r['band_angle'], 0)} | "
            f"{_f(r['elongation'], 2)} | "
            f"{_f(r['band_kin'], 0)} | {r['band_cells']} of {r['n_cells']} | {r['li']:.1f} | "
            f"{r['radius_mm']:.1f} | "
            f"{r['cpu']:.0f} | {r['its']} | {r['updates']} | {r['steps']} |"
        )
    return "\n".join(lines)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--quick", action="store_true", help="4x8 reference, 3x6 and 16-grain rows (~5 min)")
    ap.add_argument("--smoke", action="store_true", help="2x4 elements, 3 steps: checks the script (~30 s)")
    ap.add_argument("--write", action="store_true", help="rewrite the bench_band block of docs/tradeoffs.md")
    ap.add_argument("--out", default="/tmp/femdem_bench_band")
    a = ap.parse_args(argv)
    if a.smoke and a.write:
        ap.error("--smoke measures nothing: not with --write")
    ref_knobs = REF_SMOKE if a.smoke else REF_QUICK if a.quick else REF
    sweeps = SWEEPS_SMOKE if a.smoke else SWEEPS_QUICK if a.quick else SWEEPS
    t_start = time.time()

    def log(msg):
        print(f"[{time.time() - t_start:7.1f}s] {msg}", file=sys.stderr, flush=True)

    header = (
        f"Machine: {bt.machine()}. Mode: {'--smoke' if a.smoke else '--quick' if a.quick else 'full'}; "
        f"run {time.strftime('%Y-%m-%d')}. "
        f"Scene scenes/fe2_biaxial_band.toml to 6 % axial strain; reference {ref_knobs}; every run with "
        f"solver.noise_rtol = {NOISE_RTOL:g} and max_iterations = {MAX_ITERATIONS}; band: cells above "
        f"{BAND_THRESHOLD:g} x the median shear strain "
        "at the last step (femdem.localization.shear_band); angles to the horizontal (the direction of "
        "the confinement)."
    )
    log("reference")
    ref = run(ref_knobs, os.path.join(a.out, "reference"), log)
    log(f"reference: cpu {ref['cpu']:.0f}s peak {ref['phi_peak']:.1f} band {ref['band_angle']:.0f} deg")
    rows = []
    for knob, values in sweeps.items():
        for v in values:
            k = {**ref_knobs, knob: v}
            is_ref = k == ref_knobs
            if not is_ref:
                log(f"{knob}={v}")
            r = ref if is_ref else run(k, os.path.join(a.out, f"{knob}_{bt.fmt(v)}"), log)
            rows.append({"knob": knob, "value": v, "is_ref": is_ref, "err": curve_error(r, ref), **r})
            log(
                f"{knob}={v}: cpu {r['cpu']:.0f}s peak {r['phi_peak']:.1f} band {r['band_angle']:.0f} deg "
                f"(elongation {r['elongation']:.2f}) err {rows[-1]['err']:.1f}%"
            )
    text = "\n".join(
        [header, "", table(ref_knobs, rows), "", f"Total wall time {time.time() - t_start:.0f} s."]
    )
    print(text)
    import json

    os.makedirs(a.out, exist_ok=True)
    with open(os.path.join(a.out, "results.json"), "w") as f:
        json.dump(
            {
                "rows": [
                    {k: (v.tolist() if isinstance(v, np.ndarray) else v) for k, v in r.items()} for r in rows
                ],
                "text": text,
            },
            f,
            default=float,
        )
    if a.write:
        from rve.util.docblock import replace_doc_block

        replace_doc_block(os.path.join(ROOT, "docs", "tradeoffs.md"), "bench_band", text)
        log("wrote docs/tradeoffs.md")
    return 0


if __name__ == "__main__":
    sys.exit(main())
