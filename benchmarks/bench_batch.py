"""Batched RVEs (issue 14, goal 4): threads over a rank's RVEs, and what a trial costs in Python.

Three measures, each printed as a table with the machine, os.getloadavg() before and after every
timing, wall time and CPU time:

    handover   one 32-disc RVE of scenes/fe2_biaxial_band.toml (its "sand"), 60 DEM steps per
               trial (relax off, exactly 60 steps; and the scene's relax = true): CPU time of a
               whole trial (DEMModel.update, one thread) against the CPU time inside the compiled
               step loops, which release the GIL (rve.engine.lean.chunk_lean, servo.chunk_servo,
               step.chunk, step.forces, neighbors._build_pairs; timed by wrappers installed at
               their call sites). The rest is the Python hand-over (rollback, the relaxation
               checks, the response): it holds the GIL, so N threads run it one at a time, and
               Amdahl's law bounds the speed-up at 2 threads by 1 / ((1 - f) + f / 2), f the
               compiled fraction.
    update     DEMModel.update of 64 such points with threads = 1 and 2 (the same trials: each
               update is rolled back), interleaved, medians of --repeats: wall and CPU per update
               and the speed-up of the wall time.
    scene      the band scene, small (--cells, default 4 x 8 quadrilaterals = 128 RVEs, --steps
               load steps, default 3, to --final of the scene's load), run with every material's
               threads = 1 and 2: the RVE phase (the solver's t_material column, summed), the
               whole run, and whether the platen force history is bit-identical.

On a loaded machine (this one has 2 cores shared by several engineers) the speed-up of the wall
time is not measurable: the load average says how many runnable processes compete for the cores.
The script is then the one to rerun on an idle machine; the hand-over fraction (CPU time of one
thread) is measurable under load.

    python benchmarks/bench_batch.py                 # all three, ~5 min
    python benchmarks/bench_batch.py --only handover
    python benchmarks/bench_batch.py --write         # and the block of docs/performance.md
"""

from __future__ import annotations

import argparse
import math
import os
import statistics
import sys
import tempfile
import threading
import time

os.environ.setdefault("NUMBA_NUM_THREADS", "1")
HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.join(HERE, "..")
sys.path.insert(0, ROOT)
sys.path.insert(0, HERE)
sys.path.insert(0, os.path.join(ROOT, "examples"))
os.environ.setdefault("NUMBA_CACHE_DIR", os.path.join(ROOT, ".numba_cache"))

import numpy as np  # noqa: E402

# the "sand" of scenes/fe2_biaxial_band.toml
BAND_SAND = dict(
    n_grains=32,
    d_min=0.8e-3,
    d_max=1.2e-3,
    density=2650.0,
    kn=1.0e6,
    kt=1.0e6,
    mu=0.5,
    pressure=1.0e4,
    compaction_mu=0.1,
    steps_per_increment=60,
    relax=True,
    unbalanced_tol=0.005,
    tangent_update="broyden",
)
# a strain increment of the band scene's size: 6 % over 30 load steps, a few Newton iterates
INCREMENT = np.array([0.5e-3, -2.0e-3, 0.2e-3]) / 10


def load() -> str:
    return "{:.1f}/{:.1f}/{:.1f}".format(*os.getloadavg())


def _model(n_points, threads=1, **kw):
    from femdem.materials.dem import DEMModel

    p = {q.name: q.default for q in DEMModel.PARAMS}
    p.update(BAND_SAND)
    p.update(kw, threads=threads)
    return DEMModel(2, n_points, None, **p)


def _increments(n_points, scale=1.0):
    """A different increment per point (around INCREMENT), so that the clones diverge."""
    k = np.arange(n_points)[:, None]
    return scale * INCREMENT[None, :] * (1.0 + 0.05 * np.sin(1.0 + k * np.array([[1.0, 2.0, 3.0]])))


# ------------------------------------------------------------------------------------------------
# handover: the compiled fraction of a trial
# ------------------------------------------------------------------------------------------------
class KernelClock:
    """Wrappers at the call sites of the GIL-free kernels that add up their thread CPU time."""

    SITES = (
        ("rve.engine.lean", "chunk_lean"),
        ("rve.engine.servo", "chunk_servo"),
        ("rve.engine.step", "chunk"),
        ("rve.engine.step", "forces"),
        ("rve.engine.neighbors", "_build_pairs"),
    )

    def __init__(self):
        import importlib

        self.cpu = 0.0
        self.calls = 0
        self._saved = []
        for mod, name in self.SITES:
            m = importlib.import_module(mod)
            f = getattr(m, name)
            self._saved.append((m, name, f))
            setattr(m, name, self._wrap(f))

    def _wrap(self, f):
        clock = self

        def timed(*a):
            t = time.thread_time()
            try:
                return f(*a)
            finally:
                clock.cpu += time.thread_time() - t
                clock.calls += 1

        return timed

    def restore(self):
        for m, name, f in self._saved:
            setattr(m, name, f)


class MethodClock:
    """Thread CPU time inside some methods (totals: a method called inside another is in both)."""

    def __init__(self, methods):
        self.cpu = {name: 0.0 for name, _, _ in methods}
        self._saved = []
        for name, cls, attr in methods:
            f = getattr(cls, attr)
            self._saved.append((cls, attr, f))
            setattr(cls, attr, self._wrap(name, f))

    def _wrap(self, name, f):
        cpu = self.cpu

        def timed(*a, **k):
            t = time.thread_time()
            try:
                return f(*a, **k)
            finally:
                cpu[name] += time.thread_time() - t

        return timed

    def restore(self):
        for cls, attr, f in self._saved:
            setattr(cls, attr, f)


def breakdown(n_points=16, repeats=3):
    """Where a trial's CPU goes (relax on, the band scene's RVE): µs per trial."""
    from rve.cell import Cell
    from rve.engine import Simulation

    methods = [
        ("Cell.trial (the whole trial)", Cell, "trial"),
        ("Cell.rollback (the pending trial's restore)", Cell, "rollback"),
        ("Cell.steps_for (the inertial-number bound)", Cell, "steps_for"),
        ("Cell.relax (the relaxation loop, with its steps)", Cell, "relax"),
        ("Simulation.step (all steps, with the kernels)", Simulation, "step"),
        ("Simulation.unbalanced_force_ratio", Simulation, "unbalanced_force_ratio"),
        ("Simulation.unbalanced_torque_ratio", Simulation, "unbalanced_torque_ratio"),
        ("Cell.response (contacts, stress, tangent, energies, ratios)", Cell, "response"),
    ]
    kc = KernelClock()
    mc = MethodClock(methods)
    try:
        m = _model(n_points)
        de = _increments(n_points)
        m.update(de)
        m.rollback()
        m.update(de)  # a pending trial: the next update rolls it back, as Newton's iterates do
        for v in mc.cpu:
            mc.cpu[v] = 0.0
        kc.cpu = 0.0
        for _ in range(repeats):
            m.update(de)
    finally:
        kc.restore()
        mc.restore()
    n = n_points * repeats
    rows = [(name, 1e6 * v / n) for name, v in mc.cpu.items()]
    rows.append(("compiled, GIL-free kernels (inside the above)", 1e6 * kc.cpu / n))
    return rows


def breakdown_table(rows) -> str:
    out = [
        "Where a trial's CPU goes (relax on, one thread, an update that first rolls back the "
        "pending trial as a Newton iterate does; totals per method: a method called inside "
        "another is counted in both):",
        "",
        "| part | CPU µs per trial |",
        "|---|---:|",
    ]
    out += [f"| {name} | {v:.0f} |" for name, v in rows]
    return "\n".join(out)


def handover(n_points=16, repeats=5):
    rows = []
    for relax in (False, True):
        clock = KernelClock()  # before the model: Simulation picks step.forces when it is built
        try:
            m = _model(n_points, relax=relax)
            de = _increments(n_points)
            m.update(de)  # compiles, warms
            m.rollback()
            per = []
            for _ in range(repeats):
                clock.cpu, clock.calls = 0.0, 0
                s0 = m.dem_steps
                l0 = load()
                t = time.thread_time()
                w = time.perf_counter()
                m.update(de)
                cpu = time.thread_time() - t
                wall = time.perf_counter() - w
                m.rollback()
                per.append(
                    {
                        "cpu": cpu / n_points,
                        "wall": wall / n_points,
                        "kernel": clock.cpu / n_points,
                        "calls": clock.calls / n_points,
                        "steps": (m.dem_steps - s0) / n_points,
                        "load": f"{l0} → {load()}",
                    }
                )
        finally:
            clock.restore()
        med = {k: statistics.median(r[k] for r in per) for k in ("cpu", "wall", "kernel", "calls", "steps")}
        f = med["kernel"] / med["cpu"]
        rows.append(
            {
                "relax": relax,
                **med,
                "python": med["cpu"] - med["kernel"],
                "frac": 1.0 - f,
                "amdahl2": 1.0 / ((1.0 - f) + f / 2.0),
                "cpu_range": (min(r["cpu"] for r in per), max(r["cpu"] for r in per)),
                "loads": [r["load"] for r in per],
            }
        )
    return rows


def handover_table(rows, n_points, repeats) -> str:
    out = [
        f"Hand-over, one thread: 32-disc RVE of the band scene, {n_points} points, medians of "
        f"{repeats} updates (each rolled back), thread CPU time per trial:",
        "",
        "| relax | DEM steps / trial | trial CPU µs (range) | wall µs | compiled, GIL-free µs "
        "| Python hand-over µs | hand-over share | kernel calls / trial | Amdahl bound at 2 threads |",
        "|---|---:|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for r in rows:
        lo, hi = r["cpu_range"]
        out.append(
            f"| {'on (the scene)' if r['relax'] else 'off'} | {r['steps']:.0f} | {1e6 * r['cpu']:.0f} "
            f"({1e6 * lo:.0f}–{1e6 * hi:.0f}) | {1e6 * r['wall']:.0f} | {1e6 * r['kernel']:.0f} | "
            f"{1e6 * r['python']:.0f} | {100 * r['frac']:.0f} % | {r['calls']:.1f} | {r['amdahl2']:.2f}× |"
        )
    out.append("")
    out.append("Load average (1/5/15 min) before → after each timed update: " + "; ".join(rows[-1]["loads"]))
    return "\n".join(out)


# ------------------------------------------------------------------------------------------------
# update: threads = 1 against 2 on the same trials
# ------------------------------------------------------------------------------------------------
def update_speedup(n_points=64, threads=(1, 2), repeats=3):
    from femdem.materials.dem.batch import TrialBatch

    m = _model(n_points)
    de = _increments(n_points)
    m.update(de)
    m.rollback()
    batches = {t: TrialBatch(t) for t in threads}
    for t in threads:  # starts the pools, warms their threads
        m.batch = batches[t]
        m.update(de)
        m.rollback()
    res = {t: [] for t in threads}
    answers = {}
    for _ in range(repeats):
        for t in threads:
            m.batch = batches[t]
            l0 = load()
            c = time.process_time()
            w = time.perf_counter()
            s, _ = m.update(de)
            wall = time.perf_counter() - w
            cpu = time.process_time() - c
            answers.setdefault(t, s.copy())
            m.rollback()
            res[t].append({"wall": wall, "cpu": cpu, "load": f"{l0} → {load()}"})
    for b in batches.values():
        b.close()
    identical = all(np.array_equal(answers[threads[0]], answers[t]) for t in threads)
    return res, identical


def update_table(res, identical, n_points, repeats) -> str:
    t1 = min(res)
    w1 = statistics.median(r["wall"] for r in res[t1])
    out = [
        f"DEMModel.update of {n_points} band-scene points (32 discs, relax on), threads interleaved, "
        f"medians of {repeats}; stresses bit-identical across thread counts: {'yes' if identical else 'NO'}:",
        "",
        "| threads | wall s / update (range) | process CPU s | wall speed-up | load average before → after |",
        "|---:|---:|---:|---:|---|",
    ]
    for t, rs in res.items():
        w = statistics.median(r["wall"] for r in rs)
        c = statistics.median(r["cpu"] for r in rs)
        ws = [r["wall"] for r in rs]
        out.append(
            f"| {t} | {w:.3f} ({min(ws):.3f}–{max(ws):.3f}) | {c:.3f} | {w1 / w:.2f}× | "
            + "; ".join(r["load"] for r in rs)
            + " |"
        )
    return "\n".join(out)


# ------------------------------------------------------------------------------------------------
# scene: the band scene, small, threads = 1 against 2
# ------------------------------------------------------------------------------------------------
def band_scene(cells, steps, final, threads, out_dir):
    import fe2_biaxial_band

    sc = fe2_biaxial_band.setup(smoke=False, out_dir=out_dir)
    sc["mesh"]["cells"] = list(cells)
    sc["load"]["steps"] = int(steps)
    sc["load"]["final"] = float(final)
    # the imperfection holds at least one cell on a coarse mesh (as benchmarks/bench_band.py)
    nx, ny = (int(c) for c in cells)
    diag = math.hypot(
        (sc["mesh"]["max"][0] - sc["mesh"]["min"][0]) / nx, (sc["mesh"]["max"][1] - sc["mesh"]["min"][1]) / ny
    )
    where = sc["regions"][0]["where"]
    where["radius"] = max(float(where["radius"]), 0.6 * diag)
    sc["checkpoint"]["every"] = 0
    sc["output"].update({"fields": False, "plot": False, "csv": False})
    for m in sc["materials"].values():
        m["threads"] = int(threads)
    return sc


def time_updates():
    """Time ``DEMModel.update`` in process CPU seconds from now on: returns ``(clock, restore)``,
    ``clock["cpu"]`` the seconds summed over the calls, ``restore()`` the unpatched method back."""
    from femdem.materials.dem import DEMModel

    clock = {"cpu": 0.0}
    orig = DEMModel.update

    def timed(self, de):
        c = time.process_time()
        try:
            return orig(self, de)
        finally:
            clock["cpu"] += time.process_time() - c

    DEMModel.update = timed
    return clock, lambda: setattr(DEMModel, "update", orig)


def scene_run(cells, steps, final, threads):
    from femdem.scene import load_scene
    from femdem.solver import FE2Solver

    clock, restore = time_updates()
    try:
        with tempfile.TemporaryDirectory() as d:
            l0 = load()
            w = time.perf_counter()
            c = time.process_time()
            solver = FE2Solver(load_scene(band_scene(cells, steps, final, threads, d)))
            res = solver.run(progress=False)
            wall = time.perf_counter() - w
            cpu = time.process_time() - c
            l1 = load()
    finally:
        restore()
    rows = [h for h in res.history if "t_material" in h]
    return {
        "threads": threads,
        "t_material": sum(h["t_material"] for h in rows),
        "rve_cpu": clock["cpu"],
        "wall": wall,
        "cpu": cpu,
        "iterations": sum(h.get("iterations", 0) for h in rows),
        "F": np.array(res.reaction("top", "y")),
        "load": f"{l0} → {l1}",
    }


def scene_speedup(cells=(4, 8), steps=3, final=0.1, threads=(1, 2), repeats=1):
    runs = []
    for _ in range(repeats):
        for t in threads:
            runs.append(scene_run(cells, steps, final, t))
    return runs


def scene_table(runs, cells, steps, final) -> str:
    ref = [r for r in runs if r["threads"] == min(r["threads"] for r in runs)]
    t1 = statistics.median(r["t_material"] for r in ref)
    same = all(np.array_equal(r["F"], ref[0]["F"]) for r in runs)
    n_rve = 4 * cells[0] * cells[1]
    out = [
        f"Band scene, small: {cells[0]} x {cells[1]} quadrilaterals ({n_rve} RVEs of 32 discs), "
        f"{steps} load steps to {final:g} of the scene's 6 % axial strain; platen force history "
        f"bit-identical across thread counts: {'yes' if same else 'NO'}:",
        "",
        "| threads | RVE phase wall s (t_material) | RVE phase process CPU s | RVE-phase speed-up "
        "| whole run wall s | whole run CPU s | Newton iterations | load average before → after |",
        "|---:|---:|---:|---:|---:|---:|---:|---|",
    ]
    for r in runs:
        out.append(
            f"| {r['threads']} | {r['t_material']:.2f} | {r['rve_cpu']:.2f} | {t1 / r['t_material']:.2f}× | "
            f"{r['wall']:.1f} | {r['cpu']:.1f} | {r['iterations']} | {r['load']} |"
        )
    return "\n".join(out)


def machine() -> str:
    import platform

    import numba
    from machine import cpu_name

    cpu = cpu_name()
    return (
        f"{time.strftime('%Y-%m-%d')}, {cpu}, {os.cpu_count()} logical cores, Python "
        f"{platform.python_version()}, numba {numba.__version__} (threading layer "
        f"{_layer()}), NUMBA_NUM_THREADS={os.environ.get('NUMBA_NUM_THREADS')}, "
        f"{threading.active_count()} Python threads at start"
    )


def _layer() -> str:
    import numba

    try:
        return numba.threading_layer()
    except ValueError:  # no parallel kernel has run yet
        return "not started"


def write_doc(block: str) -> None:
    """The block ``bench_batch`` of docs/performance.md becomes ``block``."""
    from rve.util.docblock import replace_doc_block

    path = replace_doc_block(os.path.join(ROOT, "docs", "performance.md"), "bench_batch", block)
    print(f"wrote {path}")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--only", choices=("handover", "breakdown", "update", "scene"), action="append")
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--points", type=int, default=64, help="points of the update measure")
    ap.add_argument("--cells", type=int, nargs=2, default=(4, 8), help="the small band scene's mesh")
    ap.add_argument("--steps", type=int, default=3, help="the small band scene's load steps")
    ap.add_argument("--final", type=float, default=0.1, help="its final load factor")
    ap.add_argument("--threads", type=int, nargs="+", default=(1, 2))
    ap.add_argument("--write", action="store_true", help="rewrite the block of docs/performance.md")
    a = ap.parse_args(argv)
    only = a.only or ["handover", "breakdown", "update", "scene"]
    parts = [f"`python benchmarks/bench_batch.py {' '.join(argv or sys.argv[1:])}`".replace(" `", "`"), ""]
    parts.append("Machine: " + machine() + ".")
    print(parts[-1], flush=True)
    if "handover" in only:
        n = 16
        parts += ["", handover_table(handover(n, max(a.repeats, 3)), n, max(a.repeats, 3))]
        print(parts[-1], flush=True)
    if "breakdown" in only:
        parts += ["", breakdown_table(breakdown())]
        print(parts[-1], flush=True)
    if "update" in only:
        res, same = update_speedup(a.points, tuple(a.threads), a.repeats)
        parts += ["", update_table(res, same, a.points, a.repeats)]
        print(parts[-1], flush=True)
    if "scene" in only:
        runs = scene_speedup(tuple(a.cells), a.steps, a.final, tuple(a.threads), 1)
        parts += ["", scene_table(runs, a.cells, a.steps, a.final)]
        print(parts[-1], flush=True)
    if a.write:
        write_doc("\n".join(parts))


if __name__ == "__main__":
    main()
