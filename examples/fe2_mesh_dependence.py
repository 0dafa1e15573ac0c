"""Mesh dependence of the biaxial shear band, with and without the nonlocal average.

Runs the band scene (scenes/fe2_biaxial_band.toml, dynamic relaxation) at several meshes
(``--meshes``, default 2 x 4, 4 x 8 and 6 x 12 quadrilaterals) with the same RVEs (``--grains``
discs, the scene's seed) and the same imperfection (a ball of weak grains of radius
``--imperfection`` at the left edge, the same at every mesh), with the local strain increment
(``solver.nonlocal_length = 0``) and with its nonlocal average over each of ``--lengths``
(femdem/fe/nonlocal_average.py), and prints per run:

    peak q       the largest deviator q = F_top / width - p_c (kPa) and its axial strain (%)
    end q        q at the last step, and the drop from the peak (% of the peak)
    angle        the kinematic band angle (deg to the horizontal, femdem.localization.shear_band)
    n band       cells whose shear strain gamma (of the strain increment from the peak to the end)
                 exceeds ``--threshold`` x its median
    width        band width = (those cells' area) x cos(angle) / specimen width (mm): the band's
                 area over its length across the specimen
    width_tot    the same from the total strain at the end

and per pair of consecutive meshes (coarse, fine) at the same ``nonlocal_length``: the ratio of
the widths and two distances of the load curves (both runs have the same load steps): the
largest |q_fine - q_coarse| over the load steps from the coarse run's peak on, and the RMS of
q_fine - q_coarse over all load steps after the first, both in % of the coarse peak. The
regularization works when, with it, the width ratio is nearer 1 and the curve distances are
smaller than without.

Each run writes its raw results (curve, cell strains of every step) to ``<out>/<name>.npz``;
``--table`` computes the band measures from those files, so the runs can be separate processes:

    python examples/fe2_mesh_dependence.py --run 4 8 --length 0       # one run -> .npz
    python examples/fe2_mesh_dependence.py --table --write mesh       # table (and doc block)
    python examples/fe2_mesh_dependence.py                            # every run, then the table
"""

from __future__ import annotations

import argparse
import math
import os
import sys
import time

if __name__ == "__main__":
    os.environ.setdefault("NUMBA_NUM_THREADS", "1")
HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.join(HERE, "..")
sys.path.insert(0, ROOT)
sys.path.insert(0, HERE)
os.environ.setdefault("NUMBA_CACHE_DIR", os.path.join(ROOT, ".numba_cache"))

import numpy as np  # noqa: E402

from rve.util.docblock import replace_doc_block  # noqa: E402

DOC = os.path.join(ROOT, "docs", "localization.md")
DEFAULTS = dict(grains=64, strain=0.1, steps=10, relaxation_steps=10)


def run_name(cells, length) -> str:
    return f"mesh{cells[0]}x{cells[1]}_l{1e3 * length:g}mm"


def scene(cells, grains, strain, steps, relaxation_steps, length, imperfection, out_dir) -> dict:
    from fe2_band_study import setup

    sc = setup(cells, grains, strain, steps, out_dir, "dynamic_relaxation", relaxation_steps)
    sc["regions"][0]["where"]["radius"] = imperfection  # the same weak zone at every mesh
    sc["solver"]["nonlocal_length"] = length
    return sc


def band_width(centroids, volume, eps, lx, threshold) -> dict:
    from femdem.localization import shear_band, shear_strain

    band = shear_band(centroids, eps, threshold=threshold)
    gam = shear_strain(eps)
    inside = gam > threshold * np.median(gam)
    theta = abs(band["kinematic_angle"])
    ok = band["n_cells"] >= 3 and math.isfinite(theta)
    width = float(volume[inside].sum()) * math.cos(math.radians(theta)) / lx if ok else math.nan
    return {
        "angle": theta,
        "n_band": int(inside.sum()),
        "width_mm": 1e3 * width,
        "localization_index": band["localization_index"],
    }


def run_one(sc: dict) -> dict:
    from fe2_band_study import _curves

    from femdem.scene import load_scene
    from femdem.solver import ConvergenceError, FE2Solver

    solver = FE2Solver(load_scene(sc))
    eps_steps = []
    record = solver._record

    def record_with_strain(stats, timers):
        row = record(stats, timers)
        eps_steps.append(solver.problem.cell_fields()[1])
        return row

    solver._record = record_with_strain
    why = "end of the load path"
    t0 = time.process_time()
    try:
        solver.run(progress=False)
    except ConvergenceError as exc:
        why = str(exc).strip()
    cpu = time.process_time() - t0
    pb = solver.problem
    ea, _, s1, p_c = _curves(solver.history, sc)
    raw = {
        "cells": np.array(sc["mesh"]["cells"]),
        "nonlocal_length": sc["solver"]["nonlocal_length"],
        "grains": sc["materials"]["sand"]["n_grains"],
        "why": why,
        "cpu": cpu,
        "load": np.array(os.getloadavg()),
        "axial_strain": 100 * ea,
        "q": (s1 - p_c) / 1e3,
        "eps": np.array(eps_steps),
        "centroids": pb.cell_centroids,
        "volume": pb.cell_volume,
        "lx": sc["mesh"]["max"][0] - sc["mesh"]["min"][0],
        "updates": sum(int(r.get("iterations", 0)) for r in solver.history),
        "neighbours": pb.nonlocal_avg.neighbours if pb.nonlocal_avg is not None else 1.0,
    }
    return raw


def analyse(raw, threshold: float) -> dict:
    """The band and curve measures of one run's raw results (run_one, or its .npz)."""
    q = np.asarray(raw["q"], dtype=float)
    k = int(np.argmax(q))
    eps, lx = np.asarray(raw["eps"]), float(raw["lx"])
    cells = [int(c) for c in raw["cells"]]
    post = band_width(raw["centroids"], raw["volume"], eps[-1] - eps[k], lx, threshold)
    tot = band_width(raw["centroids"], raw["volume"], eps[-1], lx, threshold)
    return {
        "cells": cells,
        "nonlocal_length": float(raw["nonlocal_length"]),
        "grains": int(raw["grains"]),
        "why": str(raw["why"]),
        "cpu": float(raw["cpu"]),
        "load": [float(x) for x in raw["load"]],
        "axial_strain": np.asarray(raw["axial_strain"]).tolist(),
        "q": q.tolist(),
        "peak": k,
        "post": post,
        "total": tot,
        "cell_mm": 1e3 * lx / cells[0],
        "updates": int(raw["updates"]),
        "neighbours": float(raw["neighbours"]),
    }


def curve_distance(coarse: dict, fine: dict) -> float:
    """max |q_fine - q_coarse| over the common load steps from the coarse peak on, % of its peak."""
    qc, qf = np.asarray(coarse["q"]), np.asarray(fine["q"])
    n = min(qc.size, qf.size)
    k = coarse["peak"]
    if n <= k:
        return math.nan
    return float(100 * np.max(np.abs(qf[k:n] - qc[k:n])) / qc[k])


def curve_rms(coarse: dict, fine: dict) -> float:
    """RMS of q_fine - q_coarse over all common load steps after the first, % of the coarse peak."""
    qc, qf = np.asarray(coarse["q"]), np.asarray(fine["q"])
    n = min(qc.size, qf.size)
    return float(100 * np.sqrt(np.mean((qf[1:n] - qc[1:n]) ** 2)) / qc[coarse["peak"]])


def table(results: list[dict], args) -> str:
    by = {(tuple(r["cells"]), r["nonlocal_length"]): r for r in results}
    lengths = sorted({r["nonlocal_length"] for r in results})
    meshes = sorted({tuple(r["cells"]) for r in results}, key=lambda m: m[0] * m[1])
    load = os.getloadavg()
    r0 = results[0]
    lines = [
        f"band scene, {r0['grains']}-disc RVEs (seed of the scene), dynamic relaxation "
        f"({args.relaxation_steps} macro steps per load step), {args.strain * 100:g} % axial strain over "
        f"{args.steps} load steps, imperfection radius {1e3 * args.imperfection:g} mm at every mesh, band "
        f"cells above {args.threshold:g} x the median shear strain; serial runs; load average at the "
        f"end of each run in its row, now {load[0]:.1f}",
        "",
        "| mesh | nonlocal_length (mm) | points averaged | stopped by | peak q (kPa) at (%) | end q (kPa), "
        "drop (%) | angle (deg) | n band | width (mm) | width / cell | width_tot (mm) | CPU (s) | load |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for ln in lengths:
        for m in meshes:
            r = by.get((m, ln))
            if r is None:
                continue
            q, k = r["q"], r["peak"]
            drop = 100 * (q[k] - q[-1]) / q[k] if q[k] > 0 else math.nan
            p, t = r["post"], r["total"]
            lines.append(
                f"| {m[0]} x {m[1]} | {1e3 * ln:g} | {r['neighbours']:.0f} | {r['why'][:60]} | "
                f"{q[k]:.2f} at {r['axial_strain'][k]:.1f} | {q[-1]:.2f}, {drop:.0f} | {p['angle']:.1f} | "
                f"{p['n_band']} | {p['width_mm']:.1f} | {p['width_mm'] / r['cell_mm']:.2f} | "
                f"{t['width_mm']:.1f} | {r['cpu']:.0f} | {r['load'][0]:.1f} |"
            )
    lines += [
        "",
        "| meshes | nonlocal_length (mm) | width fine / coarse | width_tot fine / coarse | post-peak curve "
        "distance (% of coarse peak) | RMS curve distance (% of coarse peak) |",
        "|---|---|---|---|---|---|",
    ]
    for mc, mf in zip(meshes[:-1], meshes[1:]):
        for ln in lengths:
            c, f = by.get((mc, ln)), by.get((mf, ln))
            if c is None or f is None:
                continue
            wr = f["post"]["width_mm"] / c["post"]["width_mm"]
            wt = f["total"]["width_mm"] / c["total"]["width_mm"]
            lines.append(
                f"| {mc[0]} x {mc[1]} -> {mf[0]} x {mf[1]} | {1e3 * ln:g} | {wr:.2f} | {wt:.2f} | "
                f"{curve_distance(c, f):.1f} | {curve_rms(c, f):.1f} |"
            )
    lines += [
        "",
        "| axial strain (%) | "
        + " | ".join(f"q {m[0]}x{m[1]} l={1e3 * ln:g}" for ln in lengths for m in meshes)
        + " |",
    ]
    lines.append("|---|" + "---|" * (len(lengths) * len(meshes)))
    n = max(len(r["q"]) for r in results)
    for i in range(n):
        row = []
        ea = ""
        for ln in lengths:
            for m in meshes:
                r = by.get((m, ln))
                if r is not None and i < len(r["q"]):
                    row.append(f"{r['q'][i]:.2f}")
                    ea = ea or f"{r['axial_strain'][i]:.1f}"
                else:
                    row.append("")
        lines.append(f"| {ea} | " + " | ".join(row) + " |")
    return "\n".join(lines)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--run", type=int, nargs=2, metavar=("NX", "NY"), help="one run at this mesh")
    ap.add_argument("--length", type=float, default=None, help="nonlocal_length (m) of --run")
    ap.add_argument("--table", action="store_true", help="the report from the runs' JSON files")
    ap.add_argument("--lengths", type=float, nargs="+", default=[0.0, 0.0125])
    ap.add_argument("--meshes", type=int, nargs="+", default=[2, 4, 4, 8, 6, 12], help="NX1 NY1 NX2 NY2 ...")
    ap.add_argument("--grains", type=int, default=DEFAULTS["grains"])
    ap.add_argument("--strain", type=float, default=DEFAULTS["strain"])
    ap.add_argument("--steps", type=int, default=DEFAULTS["steps"])
    ap.add_argument("--relaxation-steps", type=int, default=DEFAULTS["relaxation_steps"])
    ap.add_argument(
        "--imperfection",
        type=float,
        default=0.0212,
        help="radius (m) of the weak zone (0.0212: it holds a cell midpoint of the 2 x 4 mesh)",
    )
    ap.add_argument("--threshold", type=float, default=2.0)
    ap.add_argument("--out", default=os.path.join(ROOT, "results", "fe2_mesh_dependence"))
    ap.add_argument("--write", default=None, metavar="NAME", help="write the table into docs/localization.md")
    args = ap.parse_args(argv)
    os.makedirs(args.out, exist_ok=True)
    if len(args.meshes) % 2:
        ap.error(f"--meshes = {args.meshes}; allowed: pairs NX NY")
    meshes = [tuple(args.meshes[i : i + 2]) for i in range(0, len(args.meshes), 2)]
    todo = []
    if args.run:
        todo = [(tuple(args.run), args.length if args.length is not None else 0.0)]
    elif not args.table:
        todo = [(m, ln) for ln in args.lengths for m in meshes]
    for cells, ln in todo:
        name = run_name(cells, ln)
        sc = scene(
            cells,
            args.grains,
            args.strain,
            args.steps,
            args.relaxation_steps,
            ln,
            args.imperfection,
            os.path.join(args.out, name),
        )
        raw = run_one(sc)
        np.savez(os.path.join(args.out, name + ".npz"), **raw)
        print(f"{name}: {raw['why']}; {raw['cpu']:.0f} CPU s", flush=True)
    if args.table or not args.run:
        results = []
        for ln in args.lengths:
            for m in meshes:
                p = os.path.join(args.out, run_name(m, ln) + ".npz")
                if os.path.exists(p):
                    with np.load(p) as z:
                        results.append(analyse({k: z[k] for k in z.files}, args.threshold))
        text = table(results, args)
        print(text)
        if args.write:
            replace_doc_block(DOC, f"fe2_mesh_dependence_{args.write}", text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
