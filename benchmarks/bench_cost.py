"""A cost model of an FE² run, checked against the demo scene at 1 and 2 MPI ranks (issue 14, P5).

The model of the wall time of a run on P ranks:

    T(P) = F  +  U t_u imb(P) / P  +  I (e_fe / P + n_c alpha(P))

    F        fixed: imports (DOLFINx, numba), the FE set-up (mesh, DOLFINx form compilation,
             regions) and the one consolidation of a ``variation = "none"`` packing (on rank 0,
             broadcast: femdem/materials/dem/model.py). Does not shrink with P.
    U        RVE updates of the run (all ranks; the same at every P: results are independent of
             the rank count); t_u = h + c N S: the cost of one update, from a one-RVE
             micro-benchmark (bench_batch.KernelClock): h the Python hand-over per trial, c the
             compiled cost per grain-step, N grains, S DEM steps per update (the run's).
    imb(P)   max over ranks of the points / their mean (the partition's; 1 at P = 1).
    I        Newton iterations (the same at every P); e_fe the FE work per iteration (assembly,
             solve) measured at 1 rank; n_c alpha(P): the communication per iteration, alpha(P)
             the measured latency of one allreduce at P ranks and n_c the collectives per
             iteration it takes to explain the 2-rank run (fitted: printed, not predicted).

What is checked: the RVE phase (U t_u imb / P, CPU time, predicted from the micro-benchmark, not
from the runs) against the runs' CPU time in DEMModel.update (max over ranks), and the fixed cost
against the runs' set-up, at 1 and 2 ranks. Wall times are printed beside them with the load
average: on a machine shared by other engineers the wall time of a rank is its CPU time stretched
by the competition for the cores. The extrapolation to 1000 ranks takes the demo's updates per RVE
and its Newton iterations, at 1000 x its RVEs.

    python benchmarks/bench_cost.py               # ~3 min (two runs of the demo scene)
    python benchmarks/bench_cost.py --write       # and the block of docs/performance.md
"""

from __future__ import annotations

import argparse
import json
import math
import os
import subprocess
import sys
import tempfile
import time

T_START = time.perf_counter()
os.environ.setdefault("NUMBA_NUM_THREADS", "1")
HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.join(HERE, "..")
sys.path.insert(0, ROOT)
sys.path.insert(0, HERE)
sys.path.insert(0, os.path.join(ROOT, "examples"))
os.environ.setdefault("NUMBA_CACHE_DIR", os.path.join(ROOT, ".numba_cache"))

RANKS = (1, 2)
EXTRAPOLATE = (1, 2, 16, 128, 1000)


def load() -> str:
    return "{:.1f}/{:.1f}/{:.1f}".format(*os.getloadavg())


# ------------------------------------------------------------------------------------------------
# the run (one process per rank: mpiexec -n P python bench_cost.py --worker OUT)
# ------------------------------------------------------------------------------------------------
def worker(out_path, cells):
    import numpy as np

    from femdem._fenics import MPI
    from femdem.materials.dem import DEMModel
    from femdem.scene import load_scene
    from femdem.solver import FE2Solver

    t_import = time.perf_counter() - T_START
    comm = MPI.COMM_WORLD
    import bench_batch
    import fe2_demo

    clock, _ = bench_batch.time_updates()  # this process runs one scene: nothing to restore
    d = comm.bcast(tempfile.mkdtemp(prefix="bench_cost_") if comm.rank == 0 else None)
    sc = fe2_demo.setup(smoke=False, out_dir=d)
    if cells:
        sc["mesh"]["cells"] = list(cells)
    sc["checkpoint"]["every"] = 0
    sc["output"].update({"fields": False, "plot": False, "csv": False})
    l0 = load()
    c0 = time.process_time()
    t0 = time.perf_counter()
    solver = FE2Solver(load_scene(sc))
    t_setup = time.perf_counter() - t0
    models = [r.model for r in solver.problem.regions if isinstance(r.model, DEMModel)]
    t_consol = sum(m.setup_seconds for m in models)
    t1 = time.perf_counter()
    res = solver.run(progress=False)
    t_run = time.perf_counter() - t1
    cpu = time.process_time() - c0
    rows = [h for h in res.history[1:]]
    comm.barrier()
    ta = time.perf_counter()
    for _ in range(200):
        comm.allreduce(1.0)
    alpha = (time.perf_counter() - ta) / 200
    mine = {
        "points": sum(m.n_points for m in models),
        "updates": sum(m.rve_updates for m in models),
        "dem_steps": sum(m.dem_steps for m in models),
        "rve_cpu": clock["cpu"],
        "cpu": cpu,
        "t_consol": t_consol,
        "t_setup": t_setup,
        "t_import": t_import,
    }
    every = comm.gather(mine)
    if comm.rank == 0:
        out = {
            "ranks": comm.size,
            "n_grains": int(sc["materials"]["sand"]["n_grains"]),
            "ranks_data": every,
            "t_run": t_run,
            "t_material": float(sum(r["t_material"] for r in rows)),
            "t_fe": float(sum(r["t_fe"] for r in rows)),
            "t_steps": float(sum(r["t_wall"] for r in rows)),
            "iterations": int(sum(r["iterations"] for r in rows)),
            "alpha": comm.allreduce(alpha, op=MPI.MAX),
            "F": np.asarray(res.reaction("top", "y")).tolist(),
            "load": f"{l0} → {load()}",
            "t_total": time.perf_counter() - T_START,
        }
    else:
        comm.allreduce(alpha, op=MPI.MAX)
    if comm.rank == 0:
        with open(out_path, "w") as f:
            json.dump(out, f)
        import shutil

        shutil.rmtree(d, ignore_errors=True)


# ------------------------------------------------------------------------------------------------
# the model's per-update cost: one RVE of the demo, one thread
# ------------------------------------------------------------------------------------------------
def micro(repeats=5, n_points=16):
    import statistics

    import bench_batch as bb
    import numpy as np

    clock = bb.KernelClock()
    try:
        m = bb._model(n_points, tangent_update="none")  # the demo's sand: the band's without Broyden
        de = bb._increments(n_points)
        m.update(de)
        m.rollback()
        rows = []
        for _ in range(repeats):
            clock.cpu = 0.0
            s0 = m.dem_steps
            t = time.thread_time()
            m.update(de)
            cpu = time.thread_time() - t
            steps = (m.dem_steps - s0) / n_points
            m.rollback()
            rows.append((cpu / n_points, clock.cpu / n_points, steps))
    finally:
        clock.restore()
    cpu, kern, steps = (statistics.median(r[i] for r in rows) for i in range(3))
    n = bb.BAND_SAND["n_grains"]
    return {
        "h": cpu - kern,
        "c": kern / (n * steps),
        "steps": steps,
        "n": n,
        "load": load(),
        "spread": float(np.ptp([r[0] for r in rows]) / cpu),
    }


def run_ranks(ranks, cells):
    mpiexec = os.path.join(os.path.dirname(sys.executable), "mpiexec")
    runs = {}
    for p in ranks:
        with tempfile.NamedTemporaryFile(suffix=".json", delete=False) as f:
            path = f.name
        cmd = [mpiexec, "-n", str(p), sys.executable, os.path.abspath(__file__), "--worker", path]
        if cells:
            cmd += ["--cells", *map(str, cells)]
        env = dict(os.environ, NUMBA_NUM_THREADS="1")
        subprocess.run(cmd, check=True, env=env, stdout=subprocess.DEVNULL)
        with open(path) as f:
            runs[p] = json.load(f)
        os.unlink(path)
        print(f"{p} rank(s): " + json.dumps({k: v for k, v in runs[p].items() if k != "F"}), flush=True)
    return runs


# ------------------------------------------------------------------------------------------------
# the model
# ------------------------------------------------------------------------------------------------
def model(mc, runs):
    r1 = runs[1]
    d1 = r1["ranks_data"][0]
    U = d1["updates"]
    S = d1["dem_steps"] / max(U, 1)
    t_u = mc["h"] + mc["c"] * mc["n"] * S
    its = r1["iterations"]
    e_fe = (r1["t_steps"] - r1["t_material"]) / max(its, 1)
    fixed = d1["t_import"] + d1["t_setup"]
    n_c = None
    if 2 in runs:
        r2 = runs[2]
        e2 = (r2["t_steps"] - r2["t_material"]) / max(r2["iterations"], 1)
        n_c = max(0.0, (e2 - e_fe / 2) / r2["alpha"])
    return {"U": U, "S": S, "t_u": t_u, "I": its, "e_fe": e_fe, "fixed": fixed, "n_c": n_c}


def predict_rve(md, run):
    pts = [d["points"] for d in run["ranks_data"]]
    imb = max(pts) / (sum(pts) / len(pts))
    return md["U"] * md["t_u"] * imb / len(pts), imb


def tables(mc, runs, md) -> str:
    lines = [
        f"One-RVE micro-benchmark (the demo's 32-disc RVE, relax on, one thread, load {mc['load']}): "
        f"h = {1e6 * mc['h']:.0f} µs of Python hand-over per trial, c = {1e9 * mc['c']:.1f} ns of "
        f"compiled work per grain-step (spread of the trial CPU over the repeats "
        f"{100 * mc['spread']:.0f} %).",
        "",
        f"Demo scene (scenes/fe2_demo.toml): U = {md['U']} RVE updates of S = {md['S']:.0f} DEM steps "
        f"on average, so t_u = h + c N S = {1e3 * md['t_u']:.2f} ms per update; I = {md['I']} Newton "
        f"iterations; e_fe = {1e3 * md['e_fe']:.1f} ms of FE work per iteration (1 rank, wall).",
        "",
        "| ranks | Newton its | RVE updates | RVE phase CPU s: model | measured (max over ranks) "
        "| partition imbalance | RVE phase wall s (t_material) | fixed s: model (1-rank F) "
        "| measured set-up + imports (rank 0) | consolidation s (rank 0 / the others' wait for it) "
        "| whole run wall s "
        "| allreduce µs | same forces as 1 rank | load before → after |",
        "|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---|---|",
    ]
    F1 = runs[1]["F"]
    for p, r in runs.items():
        pred, imb = predict_rve(md, r)
        meas = max(d["rve_cpu"] for d in r["ranks_data"])
        d0 = r["ranks_data"][0]
        cons = " / ".join(f"{d['t_consol']:.2f}" for d in r["ranks_data"])
        same = (
            "yes"
            if r["F"] == F1
            else "no (max rel. diff {:.1g})".format(
                max(abs(a - b) / max(abs(b), 1e-300) for a, b in zip(r["F"], F1))
            )
        )
        cells = [
            p,
            r["iterations"],
            sum(d["updates"] for d in r["ranks_data"]),
            f"{pred:.2f}",
            f"{meas:.2f}",
            f"{imb:.2f}",
            f"{r['t_material']:.2f}",
            f"{md['fixed']:.1f}",
            f"{d0['t_import'] + d0['t_setup']:.1f}",
            cons,
            f"{r['t_total']:.1f}",
            f"{1e6 * r['alpha']:.0f}",
            same,
            r["load"],
        ]
        lines.append("| " + " | ".join(map(str, cells)) + " |")
    if md["n_c"] is not None:
        lines += [
            "",
            f"Extrapolation (model, not measured): the demo's "
            f"{md['U'] / runs[1]['ranks_data'][0]['points']:.0f} updates per RVE and {md['I']} Newton "
            "iterations, at 1000 x its RVEs "
            f"({1000 * runs[1]['ranks_data'][0]['points']} RVEs, FE work x 1000 too), perfect partition, "
            f"n_c = {md['n_c']:.0f} collectives per iteration (fitted to the 2-rank run) at the 2-rank "
            f"allreduce latency x log2(P) (a cluster's is higher); F = the 1-rank fixed cost:",
            "",
            "| ranks | RVE phase s | FE s | communication s | fixed s | total s | efficiency |",
            "|---:|---:|---:|---:|---:|---:|---:|",
        ]
        alpha = runs[2]["alpha"]
        big_u = 1000 * md["U"]
        t1 = None
        for p in EXTRAPOLATE:
            rve = big_u * md["t_u"] / p
            fe = md["I"] * 1000 * md["e_fe"] / p
            com = md["I"] * md["n_c"] * alpha * math.log2(p) if p > 1 else 0.0
            tot = rve + fe + com + md["fixed"]
            t1 = tot if t1 is None else t1
            lines.append(
                f"| {p} | {rve:.3g} | {fe:.3g} | {com:.3g} | {md['fixed']:.1f} | {tot:.3g} | "
                f"{100 * t1 / (p * tot):.0f} % |"
            )
    return "\n".join(lines)


def write_doc(block: str) -> None:
    """The block ``bench_cost`` of docs/performance.md becomes ``block``."""
    from rve.util.docblock import replace_doc_block

    path = replace_doc_block(os.path.join(ROOT, "docs", "performance.md"), "bench_cost", block)
    print(f"wrote {path}")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--worker", metavar="OUT", help=argparse.SUPPRESS)
    ap.add_argument("--cells", type=int, nargs=2, default=None, help="the demo's mesh (default its 3 x 6)")
    ap.add_argument("--ranks", type=int, nargs="+", default=RANKS, help="rank counts (1 first)")
    ap.add_argument("--write", action="store_true", help="rewrite the block of docs/performance.md")
    a = ap.parse_args(argv)
    if a.worker:
        worker(a.worker, a.cells)
        return
    import bench_batch as bb

    head = f"`python benchmarks/bench_cost.py`. Machine: {bb.machine()}."
    print(head, flush=True)
    mc = micro()
    runs = run_ranks(tuple(a.ranks), a.cells)
    md = model(mc, runs)
    block = head + "\n\n" + tables(mc, runs, md)
    print(block)
    if a.write:
        write_doc(block)


if __name__ == "__main__":
    main()
