"""Macro drivers through the peak: Newton against dynamic relaxation on the band scene.

Runs scenes/fe2_biaxial_band.toml (plane-strain biaxial compression, weak-element imperfection)
at a chosen size with each macro driver (``solver.method`` and its knobs) and prints, per driver:

    reached     the axial strain (%) of the last committed load step, and why it stopped
    peak        the largest deviator q = F / width - p_c (kPa) and its axial strain (%)
    softening   (q_peak - q_end) / q_peak (%): how far down the softening branch it went
    updates     RVE updates (model evaluations of every point: Newton iterations and line-search
                halvings, or macro steps)
    CPU         process CPU seconds summed over the ranks, and per 1 % of axial strain
    |dq|        the largest |q - q_ref| over the axial strains both reached, in % of the first
                driver's peak (the first driver is the reference)

Every number of a row comes from one run (seed of the scene); ``os.getloadavg()`` is printed with
the table because the machine is shared. ``--write NAME`` replaces the block between the markers
``<!-- bench_macro_NAME:begin -->`` ... ``<!-- bench_macro_NAME:end -->`` in docs/localization.md.

    python benchmarks/bench_macro.py --cells 2 4 --grains 16 --strain 0.06 --steps 12
    mpiexec -n 2 python benchmarks/bench_macro.py --cells 4 8 --grains 64 --strain 0.1 --steps 40
"""

from __future__ import annotations

import argparse
import copy
import json
import math
import os
import platform
import signal
import sys
import time

os.environ.setdefault("NUMBA_NUM_THREADS", "1")
HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.join(HERE, "..")
sys.path.insert(0, ROOT)
sys.path.insert(0, os.path.join(ROOT, "examples"))
os.environ.setdefault("NUMBA_CACHE_DIR", os.path.join(ROOT, ".numba_cache"))

import fe2_band_study  # noqa: E402  (examples/: the band scene)
import numpy as np  # noqa: E402

from rve.util.docblock import replace_doc_block  # noqa: E402

DOC = os.path.join(ROOT, "docs", "localization.md")

# driver name -> [solver] knobs on top of the scene's
DRIVERS = {
    "newton": {},
    "newton_noise": {"noise_rtol": 5e-2, "max_iterations": 25, "line_search": True},
    "dr_viscous": {"method": "dynamic_relaxation", "relaxation_damping": "viscous"},
    "dr_kinetic": {"method": "dynamic_relaxation", "relaxation_damping": "kinetic"},
    "dr_local": {"method": "dynamic_relaxation", "relaxation_damping": "local"},
}


def band_scene(cells, grains, strain, steps, out_dir, solver_knobs, relaxation_steps=None) -> dict:
    """The band scene at a size (examples/fe2_band_study.py's :func:`band_scene`) with a driver's
    ``[solver]`` knobs on top of the scene's (``relaxation_steps`` for dynamic relaxation)."""
    sc = fe2_band_study.band_scene(cells, grains, strain, steps, out_dir)
    sc["solver"].update(solver_knobs)
    if relaxation_steps is not None and solver_knobs.get("method") == "dynamic_relaxation":
        sc["solver"]["relaxation_steps"] = relaxation_steps
    return sc


class _WallLimit(Exception):
    """--max-wall reached: the run is reported up to its last committed load step."""


def run_driver(sc: dict, comm, max_wall: float = 0.0) -> dict:
    from femdem.scene import load_scene
    from femdem.solver import ConvergenceError, FE2Solver

    t0 = time.process_time()
    tw = time.perf_counter()
    solver = FE2Solver(load_scene(sc), comm)
    why = "end of the load path"

    def out_of_time(signum, frame):
        raise _WallLimit()

    old = signal.signal(signal.SIGALRM, out_of_time)
    if max_wall:
        signal.alarm(int(max_wall))
    try:
        solver.run(progress=False)
    except ConvergenceError as exc:
        why = str(exc).splitlines()[0][:90]
    except _WallLimit:
        why = f"wall limit {max_wall:.0f} s (inside step {solver.step + 1})"
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, old)
    cpu = comm.allreduce(time.process_time() - t0)
    wall = time.perf_counter() - tw
    h = solver.history
    ly = sc["mesh"]["max"][1] - sc["mesh"]["min"][1]
    lx = sc["mesh"]["max"][0] - sc["mesh"]["min"][0]
    p_c = sc["materials"]["sand"]["pressure"]
    strain = np.array([-100.0 * r["u_top_y"] / ly for r in h])
    q = np.array([-r["F_top_y"] / lx - p_c for r in h]) / 1e3
    updates = sum(int(r.get("iterations", 0)) + int(r.get("backtracks", 0)) for r in h)
    from femdem.localization import localization_index, shear_band

    _, eps, _ = solver.problem.cell_fields()
    band = shear_band(solver.problem.cell_centroids, eps, threshold=2.0, comm=comm)
    return {
        "strain": strain,
        "q": q,
        "why": why,
        "cpu": cpu,
        "wall": wall,
        "updates": updates,
        "steps": len(h) - 1,
        "band_angle": abs(float(band["angle"])),
        "band_elongation": float(band["elongation"]),
        "localization_index": float(localization_index(eps, comm=comm)),
    }


def curve_distance(ref: dict, other: dict) -> float:
    """max |q - q_ref| over the common strain range, % of the reference's peak."""
    hi = min(ref["strain"][-1], other["strain"][-1])
    xs = np.linspace(0.0, hi, 200)
    qa = np.interp(xs, ref["strain"], ref["q"])
    qb = np.interp(xs, other["strain"], other["q"])
    peak = float(np.max(ref["q"]))
    return 100.0 * float(np.max(np.abs(qa - qb))) / peak if peak > 0 else math.nan


def table(rows: dict, args, comm) -> str:
    load = os.getloadavg()
    lines = [
        f"band scene {args.cells[0]} x {args.cells[1]} quadrilaterals (4 Gauss points each), "
        f"{args.grains}-disc RVEs, {args.strain * 100:g} % axial strain over {args.steps} load steps; "
        f"{comm.size} rank(s); {platform.machine()} {os.cpu_count()} cores, load average "
        f"{load[0]:.1f} / {load[1]:.1f} / {load[2]:.1f}",
        "",
        "| driver | reached (%) | stopped by | peak q (kPa) at (%) | softening (%) | updates | CPU (s) "
        "| CPU s per 1 % | max abs dq (% of ref peak) |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    ref = None
    for name, r in rows.items():
        k = int(np.argmax(r["q"]))
        soft = 100.0 * (r["q"][k] - r["q"][-1]) / r["q"][k] if r["q"][k] > 0 else 0.0
        per = r["cpu"] / r["strain"][-1] if r["strain"][-1] > 0 else math.nan
        dist = "ref" if ref is None else f"{curve_distance(ref, r):.1f}"
        ref = ref or r
        lines.append(
            f"| {name} | {r['strain'][-1]:.2f} | {r['why']} | {r['q'][k]:.2f} at {r['strain'][k]:.2f} "
            f"| {soft:.1f} | {r['updates']} | {r['cpu']:.0f} | {per:.0f} | {dist} |"
        )
    return "\n".join(lines)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cells", type=int, nargs=2, default=[2, 4])
    ap.add_argument("--grains", type=int, default=16)
    ap.add_argument("--strain", type=float, default=0.06, help="final axial strain (fraction)")
    ap.add_argument("--steps", type=int, default=12)
    ap.add_argument("--drivers", default="newton,dr_viscous,dr_kinetic,dr_local")
    ap.add_argument("--relaxation-steps", type=int, default=None)
    ap.add_argument("--out", default=os.path.join(ROOT, "results", "bench_macro"))
    ap.add_argument(
        "--reuse",
        action="store_true",
        help="take a driver's run from OUT/<driver>.json when it exists (runs split over processes)",
    )
    ap.add_argument(
        "--max-wall",
        type=float,
        default=0.0,
        help="seconds per driver (serial runs only), then report it up to its last committed step",
    )
    ap.add_argument("--write", default=None, metavar="NAME", help="write the table into docs/localization.md")
    args = ap.parse_args(argv)
    from femdem._fenics import MPI

    comm = MPI.COMM_WORLD
    rows = {}
    for name in args.drivers.split(","):
        saved = os.path.join(args.out, f"{name}.json")
        if args.reuse and os.path.exists(saved):
            with open(saved) as f:
                rows[name] = {k: np.array(v) if isinstance(v, list) else v for k, v in json.load(f).items()}
            continue
        sc = band_scene(
            args.cells,
            args.grains,
            args.strain,
            args.steps,
            os.path.join(args.out, name),
            copy.deepcopy(DRIVERS[name]),
            args.relaxation_steps,
        )
        rows[name] = run_driver(sc, comm, args.max_wall)
        if comm.rank == 0:
            os.makedirs(args.out, exist_ok=True)
            with open(saved, "w") as f:
                json.dump(
                    {k: v.tolist() if isinstance(v, np.ndarray) else v for k, v in rows[name].items()}, f
                )
        if comm.rank == 0:
            r = rows[name]
            print(
                f"{name}: reached {r['strain'][-1]:.2f} % ({r['why']}), {r['updates']} updates, "
                f"CPU {r['cpu']:.0f} s, wall {r['wall']:.0f} s",
                flush=True,
            )
    if comm.rank == 0:
        text = table(rows, args, comm)
        print(text)
        if args.write:
            replace_doc_block(DOC, f"bench_macro_{args.write}", text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
