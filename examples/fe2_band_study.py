"""The biaxial shear band against theory: band angle and width, the classical bounds from the
same packing's RVE-alone biaxial test, and inside- against outside-band RVE diagnostics.

1. The element test: the band scene's specimen as ONE homogeneous element pair (a 1 x 1
   triangle mesh: two RVEs of the `sand` packing, the same BCs, driver and load path) is the
   RVE-alone plane-strain biaxial test of that packing. From it: the peak friction angle
   phi = asin((s1 - s3) / (s1 + s3)) (largest over the steps) and the dilation angle
   psi = asin(-d eps_v / d gamma) (largest over the steps up to the peak; eps_v = eps_a + eps_l,
   gamma = eps_a - eps_l, compression positive), and the classical band inclinations to the
   minor principal stress direction (the horizontal here):
   Roscoe 45 + psi/2 <= Arthur 45 + (phi + psi)/4 <= Coulomb 45 + phi/2.
2. The band run (scenes/fe2_biaxial_band.toml at ``--cells``/``--grains``, to ``--strain`` with
   the driver of ``--method``): at the last step femdem.localization.shear_band gives the band
   cells (shear strain > ``--threshold`` x median), the band's inclination (the gamma-weighted major
   axis of its cells) and its elongation; the width is (band cells' area) x cos(theta) / specimen
   width (band area over its length across the specimen). At every step the RVE diagnostics are
   averaged over the final band's cells and over the rest: void ratio, coordination, sliding
   fraction, mobilized friction angle.

    python examples/fe2_band_study.py --smoke            # seconds-to-a-minute size of the test
    python examples/fe2_band_study.py --cells 4 8 --grains 32 --strain 0.1 --steps 20 --write
"""

from __future__ import annotations

import argparse
import copy
import json
import math
import os
import sys
import time
import tomllib

if __name__ == "__main__":
    # one numba thread per rank, set before numba is imported; only when run as a script: an
    # importer (the test) keeps its own thread count (numba refuses a change once threads run)
    os.environ.setdefault("NUMBA_NUM_THREADS", "1")
HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.join(HERE, "..")
sys.path.insert(0, ROOT)
os.environ.setdefault("NUMBA_CACHE_DIR", os.path.join(ROOT, ".numba_cache"))

import numpy as np  # noqa: E402

from rve.util.docblock import replace_doc_block  # noqa: E402
from rve.util.files import atomic_write  # noqa: E402

SCENE = os.path.join(ROOT, "scenes", "fe2_biaxial_band.toml")
DOC = os.path.join(ROOT, "docs", "localization.md")
DIAGS = ("rve_void_ratio", "rve_coordination", "rve_sliding_fraction", "rve_friction_angle")
ELEMENT_REFINE = 4  # load steps of the element test per load step of the band run (2 RVEs: cheap)
# the test's size: 32 RVEs of 32 discs pass their peak and soften by 8 %; the mesh is too coarse
# for a band (no cell above 2 x the median shear strain: the band angle is checked at 4 x 8)
SMOKE = dict(cells=(2, 4), grains=32, strain=0.08, steps=8, relaxation_steps=5, spi=None)
# the band-angle smoke (tests/femdem/test_band_angle_smoke.py): 4 x 8 triangles, one RVE per cell
HEIGHT_BANDS = 4  # the report's shear strain profile from the bottom to the top platen
WINDOW = 1.0  # % of axial strain: the windows in which the report averages the (noisy) load curve
BAND_SMOKE = dict(cells=(4, 8), cell_type="triangle", grains=64, strain=0.1, steps=10, relaxation_steps=10)


def band_scene(cells, grains, strain, steps, out_dir, steps_per_increment=None) -> dict:
    """The band scene (scenes/fe2_biaxial_band.toml) at a size: ``cells`` (nx, ny), ``grains``
    per RVE, final axial ``strain`` over ``steps`` load steps, outputs in ``out_dir`` (no fields,
    plots or checkpoints); the scene's solver. The imperfection's radius is widened to hold at
    least one cell midpoint on coarse meshes (max(7 mm, 0.6 x the cell diagonal)). The band
    study and benchmarks/bench_macro.py both start from it."""
    with open(SCENE, "rb") as f:
        sc = tomllib.load(f)
    sc["mesh"]["cells"] = list(cells)
    lx = sc["mesh"]["max"][0] - sc["mesh"]["min"][0]
    ly = sc["mesh"]["max"][1] - sc["mesh"]["min"][1]
    diag = math.hypot(lx / cells[0], ly / cells[1])
    sc["regions"][0]["where"]["radius"] = max(0.007, 0.6 * diag)
    for m in sc["materials"].values():
        m["n_grains"] = grains
        if steps_per_increment:
            m["steps_per_increment"] = steps_per_increment
    for b in sc["bcs"]:
        if b["type"] == "platen" and b["side"] == "top":
            b["displacement"] = -strain * ly
    sc["load"]["steps"] = steps
    sc["output"].update({"dir": out_dir, "fields": False, "plot": False})
    sc["checkpoint"]["every"] = 0
    return sc


def setup(
    cells,
    grains,
    strain,
    steps,
    out_dir,
    method="dynamic_relaxation",
    relaxation_steps=10,
    steps_per_increment=None,
    cell_type=None,
) -> dict:
    """The study's band scene: :func:`band_scene` with the driver of ``method`` (dynamic
    relaxation with ``relaxation_steps``, or the scene's Newton) and the side reactions."""
    sc = band_scene(cells, grains, strain, steps, out_dir, steps_per_increment)
    if cell_type is not None:
        sc["mesh"]["cell_type"] = cell_type
    if method == "dynamic_relaxation":
        sc["solver"] = {"method": method, "relaxation_steps": relaxation_steps}
    sc["output"]["reactions"] = ["top", "left", "right"]
    return sc


def setup_size(size: dict, out_dir: str) -> dict:
    """:func:`setup` at one of the named sizes (:data:`SMOKE`, :data:`BAND_SMOKE`): the scene the
    tests run."""
    return setup(
        size["cells"],
        size["grains"],
        size["strain"],
        size["steps"],
        out_dir,
        relaxation_steps=size["relaxation_steps"],
        steps_per_increment=size.get("spi"),
        cell_type=size.get("cell_type"),
    )


def element_scene(band: dict, out_dir: str) -> dict:
    """The RVE-alone biaxial test of the band scene's packing: one homogeneous 1 x 1 triangle pair,
    ELEMENT_REFINE times as many load steps."""
    sc = copy.deepcopy(band)
    sc["mesh"]["cells"] = [1, 1]
    sc["mesh"]["cell_type"] = "triangle"
    sc["materials"] = {"sand": sc["materials"]["sand"]}
    sc["regions"] = [{"name": "specimen", "material": "sand", "where": {"type": "all"}}]
    sc["output"]["dir"] = out_dir
    sc["load"]["steps"] = ELEMENT_REFINE * band["load"]["steps"]  # psi needs the finer strain steps
    return sc


def _curves(h, sc):
    lx = sc["mesh"]["max"][0] - sc["mesh"]["min"][0]
    ly = sc["mesh"]["max"][1] - sc["mesh"]["min"][1]
    p_c = sc["materials"]["sand"]["pressure"]
    ea = np.array([-r["u_top_y"] / ly for r in h])
    el = np.array([-(r["u_right_x"] - r["u_left_x"]) / lx for r in h])  # lateral: the width's change
    s1 = np.array([-r["F_top_y"] / lx for r in h])
    return ea, el, s1, p_c


def element_test(sc: dict, comm=None) -> dict:
    from femdem.scene import load_scene
    from femdem.solver import ConvergenceError, FE2Solver

    solver = FE2Solver(load_scene(sc), comm)
    try:
        solver.run(progress=False)
    except ConvergenceError as exc:  # a stop is reported with what was reached
        print(f"element test stopped: {str(exc).splitlines()[0]}")
    ea, el, s1, p_c = _curves(solver.history, sc)
    phi = np.degrees(np.arcsin((s1 - p_c) / (s1 + p_c)))
    k = int(np.argmax(phi))
    dv, dg = np.diff(ea + el), np.diff(ea - el)
    with np.errstate(divide="ignore", invalid="ignore"):
        sin_psi = np.where(dg > 0, -dv / dg, np.nan)
    psi = float(np.degrees(np.arcsin(np.clip(np.nanmax(sin_psi[: max(k, 1)]), -1, 1))))
    q = s1 - p_c
    low = k + int(np.argmin(q[k:]))  # the lowest point after the peak, and the highest after that
    fall = float(100 * (q[k] - q[low]) / q[k]) if q[k] > 0 else 0.0
    rise = float(100 * (np.max(q[low:]) - q[low]) / q[k]) if q[k] > 0 else 0.0
    return {
        "fall_after_peak": fall,
        "rise_after_fall": rise,
        "phi_peak": float(phi[k]),
        "strain_at_peak": float(100 * ea[k]),
        "psi": psi,
        "roscoe": 45 + psi / 2,
        "arthur": 45 + (phi[k] + psi) / 4,
        "coulomb": 45 + phi[k] / 2,
        "axial_strain": 100 * ea,
        "phi": phi,
    }


class _WallLimit(Exception):
    """--max-wall reached: the band is analysed at its last committed load step."""


def band_run(sc: dict, threshold: float, comm=None, max_wall: float = 0.0) -> dict:
    from femdem.localization import shear_band
    from femdem.scene import load_scene
    from femdem.solver import MPI, ConvergenceError, FE2Solver

    solver = FE2Solver(load_scene(sc), comm)
    per_step = []
    record = solver._record

    def record_with_fields(stats, timers):  # the cell diagnostics of every committed step
        row = record(stats, timers)
        per_step.append(solver.problem.cell_fields())
        return row

    solver._record = record_with_fields
    why = "end of the load path"
    comm = solver.problem.comm
    t0, w0 = time.process_time(), time.perf_counter()
    load_step = solver._load_step

    def load_step_in_time(target, timers):  # the ranks agree on the wall time before each step
        if max_wall and comm.allreduce(time.perf_counter() - w0, op=MPI.MAX) > max_wall:
            raise _WallLimit()
        return load_step(target, timers)

    solver._load_step = load_step_in_time
    try:
        solver.run(progress=False)
    except ConvergenceError as exc:
        why = str(exc).splitlines()[0]
    except _WallLimit:
        why = f"the wall limit of {max_wall:.0f} s, after load step {solver.step}"
    cpu = comm.allreduce(time.process_time() - t0)  # all ranks' CPU
    wall = time.perf_counter() - w0
    pb = solver.problem
    # the owned cells of every rank, in rank order: the band and its diagnostics are global
    centroids = np.concatenate(comm.allgather(np.asarray(pb.cell_centroids)[:, :2]), axis=0)
    volume = np.concatenate(comm.allgather(np.asarray(pb.cell_volume)))
    gathered = []
    for _, eps_s, d in per_step:
        gathered.append(
            (
                np.concatenate(comm.allgather(np.asarray(eps_s)), axis=0),
                {k: np.concatenate(comm.allgather(np.asarray(d[k]))) for k in DIAGS if k in d},
            )
        )
    eps = gathered[-1][0]
    band = shear_band(centroids, eps, threshold=threshold)
    from femdem.localization import height_profile, shear_strain

    gam = shear_strain(eps)
    inside = gam > threshold * np.median(gam)
    profiles = [
        [100 * m for m in height_profile(centroids, shear_strain(e), HEIGHT_BANDS)] for e, _ in gathered
    ]
    lx = sc["mesh"]["max"][0] - sc["mesh"]["min"][0]
    theta = abs(band["angle"])
    width = (
        float(volume[inside].sum()) * math.cos(math.radians(theta)) / lx if band["n_cells"] >= 3 else math.nan
    )
    diag = {k: ([], []) for k in DIAGS}
    for _, d in gathered:
        for k in DIAGS:
            a = np.asarray(d.get(k, np.full(inside.size, np.nan)))
            diag[k][0].append(float(np.nanmean(a[inside])) if inside.any() else math.nan)
            diag[k][1].append(float(np.nanmean(a[~inside])) if (~inside).any() else math.nan)
    ea, el, s1, p_c = _curves(solver.history, sc)
    q = (s1 - p_c) / 1e3
    kpk = int(np.argmax(q))
    return {
        "why": why,
        "cpu": cpu,
        "wall": wall,
        "ranks": comm.size,
        "axial_strain": 100 * ea,
        "q": q,
        "peak_q": float(q[kpk]),
        "peak_strain": float(100 * ea[kpk]),
        "softening": float(100 * (q[kpk] - q[-1]) / q[kpk]),
        "angle": theta,
        "kinematic_angle": abs(band["kinematic_angle"]),
        "elongation": band["elongation"],
        "n_band": int(inside.sum()),
        "n_cells": int(inside.size),
        "width_mm": 1e3 * width,
        "cell_mm": 1e3 * lx / sc["mesh"]["cells"][0],
        "diag": diag,
        "centroids": centroids,
        "gamma": gam,
        "inside": inside,
        "profiles": profiles,
        "load": os.getloadavg()[0],
        "n_points": int(pb.comm.allreduce(sum(r.n_points for r in pb.regions))),
        "updates": sum(int(r.get("iterations", 0)) + int(r.get("backtracks", 0)) for r in solver.history),
    }


def _inside(angle: float, el: dict) -> str:
    return (
        "inside [Roscoe, Coulomb]" if el["roscoe"] <= angle <= el["coulomb"] else "OUTSIDE [Roscoe, Coulomb]"
    )


def windows(strain, q, width: float = WINDOW) -> list[tuple[float, float, float, int]]:
    """(start %, mean q, sd q, n) over the load steps in each ``width`` % of axial strain, the
    first window from the first step after the initial state: a noisy curve's level."""
    strain, q = np.asarray(strain)[1:], np.asarray(q)[1:]
    out = []
    lo = 0.0
    while lo < strain.max() - 1e-9:
        sel = (strain > lo + 1e-9) & (strain <= lo + width + 1e-9)
        if sel.sum() >= 2:
            out.append((lo, float(q[sel].mean()), float(q[sel].std(ddof=1)), int(sel.sum())))
        lo += width
    return out


def report(args, band: dict, el: dict) -> str:
    load = (band["load"],)
    m = "dynamic relaxation" if args.method == "dynamic_relaxation" else "Newton (scene knobs)"
    if args.method == "dynamic_relaxation":
        m += f" ({args.relaxation_steps} macro steps per load step"
        for key in ("relaxation_rtol", "relaxation_max_extra", "relaxation_predictor"):
            if getattr(args, key, None) is not None:
                m += f", {key} {getattr(args, key)}"
        m += ")"
    lines = [
        f"band scene {args.cells[0]} x {args.cells[1]} {args.cell_type or 'quadrilateral'}s, "
        f"{args.grains}-disc RVEs "
        f"(seed of the scene), {m}, {args.strain * 100:g} % axial strain over {args.steps} load steps; "
        f"load average {load[0]:.1f}; band run {band['wall']:.0f} s wall on {band['ranks']} rank(s), "
        f"{band['cpu']:.0f} CPU s, {band['updates']} RVE updates of all points; stopped by: {band['why']}",
        "",
        f"- load curve: peak q = {band['peak_q']:.2f} kPa at {band['peak_strain']:.2f} % axial strain, "
        f"softening to the end {band['softening']:.1f} % of the peak",
    ]
    win = windows(band["axial_strain"], band["q"])
    if len(win) >= 2:
        top = max(range(len(win)), key=lambda i: win[i][1])
        lines.append(
            f"- load curve in {WINDOW:g} % windows of axial strain (mean +- sd of q over the load steps "
            "in each, kPa): "
            + ", ".join(f"{lo:g}-{lo + WINDOW:g} %: {mq:.2f} +- {sq:.2f}" for lo, mq, sq, _ in win)
            + f"; the last window's mean is {100 * (win[top][1] - win[-1][1]) / win[top][1]:.1f} % below "
            f"the highest ({win[top][0]:g}-{win[top][0] + WINDOW:g} %)"
        )
    if band.get("profiles"):
        ea = np.asarray(band["axial_strain"])
        picks = [int(np.argmin(np.abs(ea - band["peak_strain"] / 2))), int(np.argmax(band["q"])), len(ea) - 1]
        lines.append(
            f"- shear strain by height, {HEIGHT_BANDS} slices from the bottom platen to the top (mean "
            "over the cells whose centroid is in the slice, %; a homogeneous specimen between smooth "
            "platens strains evenly up to its peak): "
            + "; ".join(
                f"at {ea[i]:.2f} % axial strain " + " / ".join(f"{v:.2f}" for v in band["profiles"][i])
                for i in picks
            )
        )
    lines += [
        f"- element (RVE-alone) biaxial test of the same packing: phi_peak = {el['phi_peak']:.1f} deg "
        f"at {el['strain_at_peak']:.2f} %, psi = {el['psi']:.1f} deg; its q falls after the peak by "
        f"{el['fall_after_peak']:.0f} % of the peak and rises after that by {el['rise_after_fall']:.0f} %",
        f"- band: {band['n_band']} of {band['n_cells']} cells above {args.threshold:g} x the median "
        f"shear strain; inclination to the horizontal {band['angle']:.1f} deg (kinematic "
        f"{band['kinematic_angle']:.1f} deg), elongation {band['elongation']:.2f}; width "
        f"{band['width_mm']:.1f} mm = {band['width_mm'] / band['cell_mm']:.2f} cell widths",
        f"- cost: {band['cpu'] / max(band['updates'] * band['n_points'], 1) * 1e3:.0f} ms CPU per RVE "
        f"update ({band['n_points']} RVEs x {band['updates']} updates); "
        + (
            f"this is the full size (512 RVEs): {band['wall'] / 60:.1f} min wall on {band['ranks']} "
            f"rank(s) at load average {band['load']:.1f}"
            if band["n_points"] == 512
            else "the full size (8 x 16 quadrilaterals: 512 RVEs) with as many macro steps would take "
            f"about {band['cpu'] / max(band['n_points'], 1) * 512 / 60:.0f} CPU minutes, "
            f"{band['cpu'] / max(band['n_points'], 1) * 512 / 2 / 60:.0f} min on 2 free cores (an "
            "estimate, not run; a finer mesh also relaxes more slowly)"
        ),
        f"- bounds: Roscoe 45 + psi/2 = {el['roscoe']:.1f}, Arthur 45 + (phi + psi)/4 = "
        f"{el['arthur']:.1f}, Coulomb 45 + phi/2 = {el['coulomb']:.1f} deg; the geometric angle lies "
        + _inside(band["angle"], el)
        + ", the kinematic angle "
        + _inside(band["kinematic_angle"], el),
        "",
        "| axial strain (%) | q (kPa) | void ratio in / out | coordination in / out | sliding fraction "
        "in / out "
        "| friction angle in / out (deg) |",
        "|---|---|---|---|---|---|",
    ]
    d = band["diag"]
    for i, e in enumerate(band["axial_strain"]):
        cells = [f"{d[k][0][i]:.3f} / {d[k][1][i]:.3f}" for k in DIAGS[:3]]
        cells.append(f"{d[DIAGS[3]][0][i]:.1f} / {d[DIAGS[3]][1][i]:.1f}")
        lines.append(f"| {e:.2f} | {band['q'][i]:.2f} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--smoke", action="store_true")
    ap.add_argument(
        "--band-smoke", action="store_true", help="the size of tests/femdem/test_band_angle_smoke.py"
    )
    ap.add_argument("--cell-type", default=None, choices=("quadrilateral", "triangle"))
    ap.add_argument("--cells", type=int, nargs=2, default=[4, 8])
    ap.add_argument("--grains", type=int, default=32)
    ap.add_argument("--strain", type=float, default=0.1)
    ap.add_argument("--steps", type=int, default=20)
    ap.add_argument("--method", default="dynamic_relaxation", choices=("dynamic_relaxation", "newton"))
    ap.add_argument("--relaxation-steps", type=int, default=10)
    ap.add_argument(
        "--relaxation-rtol", type=float, default=None, help="solver.relaxation_rtol (default: the solver's)"
    )
    ap.add_argument(
        "--relaxation-max-extra",
        type=int,
        default=None,
        help="solver.relaxation_max_extra (default: the solver's)",
    )
    ap.add_argument(
        "--imperfection-radius",
        type=float,
        default=None,
        help="radius (m) of the ball of weak grains at the left edge (default: max(7 mm, 0.6 x diagonal))",
    )
    ap.add_argument(
        "--relaxation-predictor",
        default=None,
        choices=("none", "tangent", "extrapolate"),
        help="solver.relaxation_predictor (default: the solver's)",
    )
    ap.add_argument(
        "--max-wall",
        type=float,
        default=0.0,
        help="wall seconds for the band run, checked before each load step, then analyse its last "
        "committed step",
    )
    ap.add_argument("--threshold", type=float, default=2.0)
    ap.add_argument("--out", default=os.path.join(ROOT, "results", "fe2_band_study"))
    ap.add_argument(
        "--report-only",
        action="store_true",
        help="no run: report (and --write, --plot) from the band_study.json the run saved in --out",
    )
    ap.add_argument("--plot", default=None, metavar="PNG", help="draw the band figure")
    ap.add_argument(
        "--compare",
        default=None,
        metavar="CSV",
        help="reactions.csv of a second run of the same scene: its 1 % window means beside this one's",
    )
    ap.add_argument(
        "--write", default=None, metavar="NAME", help="write the report into docs/localization.md"
    )
    args = ap.parse_args(argv)
    spi = None
    if args.smoke:
        args.cells, args.grains, args.strain, args.steps = (
            list(SMOKE["cells"]),
            SMOKE["grains"],
            SMOKE["strain"],
            SMOKE["steps"],
        )
        args.relaxation_steps, spi = SMOKE["relaxation_steps"], SMOKE["spi"]
    if args.band_smoke:
        b = BAND_SMOKE
        args.cells, args.grains, args.strain, args.steps = (
            list(b["cells"]),
            b["grains"],
            b["strain"],
            b["steps"],
        )
        args.relaxation_steps, args.cell_type = b["relaxation_steps"], b["cell_type"]
    sc = setup(
        args.cells,
        args.grains,
        args.strain,
        args.steps,
        os.path.join(args.out, "band"),
        args.method,
        args.relaxation_steps,
        spi,
        args.cell_type,
    )
    if args.imperfection_radius is not None:
        sc["regions"][0]["where"]["radius"] = args.imperfection_radius
    if args.method == "dynamic_relaxation":  # the relaxation tolerance, where asked (else the default)
        for key in ("relaxation_rtol", "relaxation_max_extra", "relaxation_predictor"):
            if getattr(args, key) is not None:
                sc["solver"][key] = getattr(args, key)
    saved = os.path.join(args.out, "band_study.json")
    if args.report_only:  # the report of a finished run, from what it saved
        with open(saved) as f:
            data = json.load(f)
        args = argparse.Namespace(**{**vars(args), **data["args"], "report_only": True})
        band, el = data["band"], data["element"]
        rank = 0
    else:
        el = element_test(element_scene(sc, os.path.join(args.out, "element")))
        band = band_run(sc, args.threshold, max_wall=args.max_wall)
        from femdem.solver import MPI

        rank = MPI.COMM_WORLD.rank
        if rank == 0:  # the analysis is global (gathered): one rank saves and reports it
            keep = (
                "cells",
                "cell_type",
                "grains",
                "strain",
                "steps",
                "method",
                "relaxation_steps",
                "threshold",
            )
            data = {"args": {k: getattr(args, k) for k in keep}, "band": band, "element": el}
            os.makedirs(args.out, exist_ok=True)
            atomic_write(saved, json.dumps(data, default=_plain))
    if rank == 0:
        text = report(args, band, el)
        if args.compare:
            text = text.replace("\n\n|", "\n" + compare_line(args.compare, band, sc) + "\n\n|", 1)
        print(text)
        if args.write:
            replace_doc_block(DOC, f"fe2_band_study_{args.write}", text)
        if args.plot:
            plot(band, args.plot)
    return 0


def compare_line(csv_path: str, band: dict, sc: dict) -> str:
    """The load curve of a second run of the same scene (its reactions.csv) in the report's
    windows, and the largest distance between the two runs' window means."""
    import csv

    with open(csv_path, newline="") as f:
        rows = [{k: float(v) for k, v in r.items() if k.startswith(("u_", "F_"))} for r in csv.DictReader(f)]
    ea, _, s1, p_c = _curves(rows, sc)
    mine = {lo: m for lo, m, _, _ in windows(band["axial_strain"], band["q"])}
    other = windows(100 * ea, (s1 - p_c) / 1e3)
    common = [(lo, mine[lo], m) for lo, m, _, _ in other if lo in mine]
    gap = max((abs(a - b) for _, a, b in common), default=math.nan)
    top = max(mine.values(), default=math.nan)
    return (
        f"- a second run of the same scene ({csv_path}, {len(rows) - 1} load steps): q in the same "
        "windows "
        + ", ".join(f"{lo:g}-{lo + WINDOW:g} %: {m:.2f} +- {sq:.2f}" for lo, m, sq, _ in other)
        + f"; the largest distance between the two runs' window means is {gap:.2f} kPa "
        f"({100 * gap / top:.0f} % of this run's highest window)"
    )


def _plain(x):
    """numpy values as JSON."""
    if isinstance(x, np.ndarray):
        return x.tolist()
    if isinstance(x, np.generic):
        return x.item()
    raise TypeError(f"not JSON: {type(x)}")


def plot(band: dict, path: str) -> None:
    """The band figure: the cells' shear strain at the end (band cells outlined), the load curve,
    and the band's and the rest's void ratio and mobilized friction angle against axial strain."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    x, gam = np.asarray(band["centroids"]), 100 * np.asarray(band["gamma"])
    inside = np.asarray(band["inside"], dtype=bool)
    ea, d = np.asarray(band["axial_strain"]), band["diag"]
    fig, axs = plt.subplots(1, 4, figsize=(15, 5), gridspec_kw={"width_ratios": [1, 1.4, 1.4, 1.4]})
    sc = axs[0].scatter(x[:, 0], x[:, 1], c=gam, s=60, marker="s", cmap="viridis")
    axs[0].scatter(x[inside, 0], x[inside, 1], s=60, marker="s", facecolors="none", edgecolors="r")
    axs[0].set_aspect("equal")
    axs[0].set_title("shear strain (%) at the end;\nred: band cells")
    fig.colorbar(sc, ax=axs[0], shrink=0.8)
    axs[1].plot(ea, band["q"], ".-", lw=0.8)
    w = windows(ea, band["q"])
    if w:
        axs[1].step(
            [lo for lo, *_ in w] + [w[-1][0] + WINDOW], [m for _, m, *_ in w] + [w[-1][1]], where="post"
        )
    axs[1].set(xlabel="axial strain (%)", ylabel="q (kPa)", title=f"load curve; {WINDOW:g} % window means")
    for ax, key, label in (
        (axs[2], DIAGS[0], "void ratio"),
        (axs[3], DIAGS[3], "mobilized friction angle (deg)"),
    ):
        ax.plot(ea, d[key][0], label="inside the band")
        ax.plot(ea, d[key][1], label="outside")
        ax.set(xlabel="axial strain (%)", title=label)
        ax.legend()
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


if __name__ == "__main__":
    sys.exit(main())
