"""Rank count against round-off: where do 1- and 2-rank FE2 runs of a softening scene part?

Runs the band study's smoke scene (examples/fe2_band_study.py SMOKE: 2 x 4 quadrilaterals, 32
RVEs of 32 discs, dynamic relaxation) and records, at every dynamic-relaxation macro step, the
out-of-balance norm ||R_free||, the strain increment handed to every RVE and the stress it
returned, both by the Gauss point's global id, and the load curve. ``--perturb EPS`` multiplies the
strain increment handed to one RVE (``--point``, global id) at the first macro step by (1 + EPS):
a serial run perturbed at round-off level. ``--compare A B`` prints, for two recordings, the
largest relative difference of each quantity per load step and the first macro step where it
exceeds ``--tol``.

    python benchmarks/bench_rank_divergence.py --save results/rank/serial.npz
    mpiexec -n 2 python benchmarks/bench_rank_divergence.py --save results/rank/two.npz
    python benchmarks/bench_rank_divergence.py --perturb 1e-15 --save results/rank/pert.npz
    python benchmarks/bench_rank_divergence.py --compare results/rank/serial.npz results/rank/two.npz
"""

from __future__ import annotations

import argparse
import os
import sys

if __name__ == "__main__":
    os.environ.setdefault("NUMBA_NUM_THREADS", "1")
HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.join(HERE, "..")
sys.path.insert(0, ROOT)
sys.path.insert(0, os.path.join(ROOT, "examples"))
os.environ.setdefault("NUMBA_CACHE_DIR", os.path.join(ROOT, ".numba_cache"))

import numpy as np  # noqa: E402


def _by_gid(pb, arr):
    """(points, nv) array of the owned Gauss points -> gathered on every rank, ordered by global id."""
    orig = np.asarray(pb.msh.topology.original_cell_index[: pb.n_cells], dtype=np.int64)
    gids = (orig[:, None] * pb.nqp + np.arange(pb.nqp)[None, :]).ravel()
    g = np.concatenate(pb.comm.allgather(gids))
    a = np.concatenate(pb.comm.allgather(np.asarray(arr).reshape(gids.size, -1)), axis=0)
    out = np.empty_like(a)
    out[g] = a
    return out


def record_run(sc: dict, perturb: float = 0.0, point: int = 0, comm=None, positions: float = 0.0) -> dict:
    """Run ``sc`` (dynamic relaxation) with per-macro-step recording; see the module docstring.
    ``perturb``: the first strain increment of point ``point`` times (1 + perturb); ``positions``:
    that point's initial grain positions times (1 + positions)."""
    from femdem.relaxation import DynamicRelaxation
    from femdem.scene import load_scene
    from femdem.solver import ConvergenceError, FE2Solver

    solver = FE2Solver(load_scene(sc), comm)
    pb = solver.problem
    rec = {"step": [], "res": [], "deps": [], "sig": []}
    orig = np.asarray(pb.msh.topology.original_cell_index[: pb.n_cells], dtype=np.int64)
    gids = (orig[:, None] * pb.nqp + np.arange(pb.nqp)[None, :]).ravel()
    if positions:
        if not pb.comm.allreduce(int(np.count_nonzero(gids == point))):
            raise SystemExit(f"--point {point}: no Gauss point has this global id")
        for reg in pb.regions:
            rg = (orig[reg.cells][:, None] * pb.nqp + np.arange(pb.nqp)[None, :]).ravel()
            for k in np.flatnonzero(rg == point):
                cell = reg.model.cells[k]
                cell.sim.state.pos[:] *= 1.0 + positions
                cell.commit()
    calls = [0]
    strain_increments = pb.strain_increments

    def perturbed():
        de = strain_increments()
        calls[0] += 1
        if perturb and calls[0] == 1:
            de = de.copy()
            de[gids == point] *= 1.0 + perturb
        return de

    pb.strain_increments = perturbed
    macro_step = DynamicRelaxation.macro_step
    drv = solver.relaxation

    def keep(step, r):
        rec["step"].append(step)
        rec["res"].append(r)
        rec["deps"].append(_by_gid(pb, pb.last_deps))
        rec["sig"].append(_by_gid(pb, pb.sig.x.array.reshape(-1, pb.nv)[pb.q_blocks.ravel()]))

    def recorded(lam, timers, *rest):  # every dynamic-relaxation macro step
        ok, who, r = macro_step(drv, lam, timers, *rest)
        keep(solver.step + 1, r)
        rec.setdefault("omega0", []).append(drv.omega0)  # the viscous damping's frequency estimate
        return ok, who, r

    record = solver._record

    def recorded_step(stats, timers):  # Newton: every converged load step
        row = record(stats, timers)
        if stats:
            keep(solver.step, pb.residual_norm())
            rec["iterations"].append(int(stats.get("iterations", 0)))
        return row

    if drv is not None:
        drv.macro_step = recorded
    else:
        rec["iterations"] = []
        solver._record = recorded_step
    why = "end of the load path"
    try:
        solver.run(progress=False)
    except ConvergenceError as exc:
        why = str(exc).splitlines()[0]
    if sc["scene"]["name"].startswith("fe2_footing"):  # the footing pressure (kPa) on the half width
        q = -np.array([r["F_footing_y"] for r in solver.history]) / 0.5 / 1e3
        ea = -np.array([r["u_footing_y"] for r in solver.history])
    else:
        from fe2_band_study import _curves

        ea, _, s1, p_c = _curves(solver.history, sc)
        q = (s1 - p_c) / 1e3
    return {
        "why": np.array(why),
        "ranks": np.array(pb.comm.size),
        "q": q,
        "axial_strain": 100 * ea,
        "substeps": np.array([r.get("substeps", 0) for r in solver.history]),
        **{k: np.array(v) for k, v in rec.items()},
    }


def scene(name: str, out: str, steps: int | None = None, comm=None) -> dict:
    """The smoke scene ``name`` ("band": examples/fe2_band_study.py SMOKE, its first ``steps``
    load steps; "footing": examples/fe2_footing.py at its smoke size, the mesh written by rank 0)."""
    if name == "footing":
        import fe2_footing as ff

        from femdem._fenics import MPI

        cfg = ff.setup(smoke=True, out_dir=os.path.join(out, "footing"))
        comm = comm or MPI.COMM_WORLD
        if comm.rank == 0:
            os.makedirs(cfg["out_dir"], exist_ok=True)
            ff.footing_mesh(cfg["scene"]["mesh"]["path"], cfg["geometry"])
        comm.barrier()
        return cfg["scene"]
    import fe2_band_study as fbs

    size = dict(fbs.SMOKE)
    if steps:
        size["strain"] = size["strain"] * steps / size["steps"]
        size["steps"] = steps
    return fbs.setup_size(size, out)


def _rel(a, b):
    scale = max(float(np.max(np.abs(a), initial=0.0)), 1e-300)
    return float(np.max(np.abs(a - b), initial=0.0)) / scale


def compare(a: dict, b: dict, tol: float = 1e-12) -> list[str]:
    """Lines of a table: per load step the largest relative difference of q, ||R_free||, the
    strain increments and the stresses (each scaled by the step's largest entry), and the number of
    macro steps."""
    lines = [
        "| load step | q A (kPa) | q B (kPa) | rel. diff q | ||R|| | strain incr. | stress "
        "| macro steps A / B |",
        "|---|---|---|---|---|---|---|---|",
    ]
    n = min(len(a["q"]), len(b["q"]))
    na, nb = len(a["res"]), len(b["res"])
    m = min(na, nb)
    first = nonzero = None
    for k in range(m):
        if a["step"][k] != b["step"][k]:
            first = first or (k, "macro-step count")
            break
        d = max(_rel(a["deps"][k], b["deps"][k]), _rel(a["sig"][k], b["sig"][k]))
        if nonzero is None and d > 0:
            nonzero = (k, d)
        if first is None and d > tol:
            first = (k, f"{d:.1e}")
    for s in range(1, n):
        ia, ib = a["step"][:m] == s, b["step"][:m] == s
        both = ia & ib
        dr = _rel(a["res"][:m][both], b["res"][:m][both]) if both.any() else float("nan")
        de = max((_rel(a["deps"][k], b["deps"][k]) for k in np.flatnonzero(both)), default=float("nan"))
        ds = max((_rel(a["sig"][k], b["sig"][k]) for k in np.flatnonzero(both)), default=float("nan"))
        lines.append(
            f"| {s} | {a['q'][s]:.4f} | {b['q'][s]:.4f} | {abs(a['q'][s] - b['q'][s]) / abs(a['q'][s]):.1e} "
            f"| {dr:.1e} | {de:.1e} | {ds:.1e} "
            f"| {int(np.sum(a['step'] == s))} / {int(np.sum(b['step'] == s))} |"
        )
    if nonzero is not None:
        k, d = nonzero
        lines.append(
            f"first macro step that differs at all: #{k + 1} (load step {int(a['step'][k])}), "
            f"largest relative difference of the strain increments and stresses {d:.1e}"
        )
    if first is None:
        lines.append(f"no macro step differs by more than {tol:g} (relative)")
    else:
        k, what = first
        lines.append(
            f"first macro step beyond {tol:g}: #{k + 1} (load step {int(a['step'][k])}), difference {what}"
        )
    return lines


#: global ids of the RVEs whose initial positions the study scales by (1 + 1e-15), one run each
STUDY_POINTS = (0, 13, 22)
STUDY_EPS = 1e-15


def _step_rel(a, b, key):
    """Per load step: the largest relative difference of the recorded ``key`` over its macro
    steps (nan where the two runs' macro-step counts part)."""
    out = []
    for s in range(1, min(len(a["q"]), len(b["q"]))):
        ka, kb = np.flatnonzero(a["step"] == s), np.flatnonzero(b["step"] == s)
        m = min(ka.size, kb.size)
        out.append(max((_rel(a[key][i], b[key][j]) for i, j in zip(ka[:m], kb[:m])), default=np.nan))
    return np.array(out)


def study(name: str, out: str) -> str | None:
    """Under 2 ranks: the scene on both ranks, then on COMM_SELF the serial run (rank 0) and the
    serial runs with one RVE's positions scaled by (1 + STUDY_EPS) (STUDY_POINTS, shared out over
    the ranks). Returns the report on rank 0."""
    from femdem.solver import MPI

    world = MPI.COMM_WORLD
    two = record_run(scene(name, out, comm=world), comm=world)
    jobs = [None, *STUDY_POINTS]  # None: the unperturbed serial run
    mine = {}
    for i, g in enumerate(jobs):
        if i % world.size == world.rank:
            sc = scene(name, os.path.join(out, f"self{world.rank}"), comm=MPI.COMM_SELF)
            mine[g] = record_run(
                sc, comm=MPI.COMM_SELF, point=g or 0, positions=STUDY_EPS if g is not None else 0.0
            )
    gathered = world.gather(mine)
    if world.rank != 0:
        return None
    runs = {}
    for d in gathered:
        runs.update(d)
    ser = runs[None]
    perts = [runs[g] for g in STUDY_POINTS]
    n = len(ser["q"])
    q_of = lambda r: np.array([r["q"][k] if k < len(r["q"]) else np.nan for k in range(n)])  # noqa: E731
    k_pk = int(np.argmax(ser["q"]))
    d2 = _step_rel(ser, two, "sig")
    dp = np.nanmax([_step_rel(ser, p, "sig") for p in perts], axis=0)
    allq = np.array([q_of(ser), q_of(two), *[q_of(p) for p in perts]])
    what = "band study smoke (2 x 4 quadrilaterals, 32 RVEs of 32 discs, dynamic relaxation)"
    if name == "footing":
        what = "footing smoke (examples/fe2_footing.py --smoke, Newton)"
    lines = [
        f"{what}; {world.size} ranks against serial runs; perturbed: serial runs whose RVE g "
        f"(global id {', '.join(map(str, STUDY_POINTS))}; one run each) starts from its grain positions "
        f"times (1 + {STUDY_EPS:g}); load average {os.getloadavg()[0]:.1f}",
        "",
        "| load step | q serial (kPa) | q 2 ranks | q perturbed serial | rel. diff of q, 2 ranks | "
        "RVE stresses: rel. diff 2 ranks | RVE stresses: rel. diff perturbed (largest of "
        f"{len(perts)}) | q of all {len(allq)} runs: mean ± std |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for s in range(1, n):
        qp = " / ".join(f"{q_of(p)[s]:.2f}" for p in perts)
        rq = abs(q_of(two)[s] - ser["q"][s]) / abs(ser["q"][s])
        mark = " (peak)" if s == k_pk else ""
        lines.append(
            f"| {s}{mark} | {ser['q'][s]:.4f} | {q_of(two)[s]:.4f} | {qp} | {rq:.1e} | {d2[s - 1]:.1e} | "
            f"{dp[s - 1]:.1e} | {np.nanmean(allq[:, s]):.2f} ± {np.nanstd(allq[:, s], ddof=1):.2f} |"
        )
    lines += [
        "",
        f"stopped by: serial {ser['why']}; 2 ranks {two['why']}; "
        + "; ".join(f"perturbed {g} {runs[g]['why']}" for g in STUDY_POINTS),
    ]
    if name == "band":  # the strain spikes of the macro steps (issue 13: the RVE OverlapError)
        import fe2_band_study as fbs

        sm = fbs.SMOKE
        mean = sm["strain"] / sm["steps"] / sm["relaxation_steps"]
        big = np.abs(ser["deps"]).max(axis=(1, 2))
        first = np.r_[True, np.diff(ser["step"]) != 0]
        lines.append(
            f"largest strain increment of one RVE in one macro step (serial run): {big.max():.1e}, "
            f"{big.max() / mean:.1f} x the specimen's mean axial increment per ramp macro step ({mean:.0e}); "
            f"median over the macro steps {np.median(big) / mean:.1f} x, over the first macro steps of "
            f"the load steps {np.median(big[first]) / mean:.1f} x"
        )
    return "\n".join(lines)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--save", default=None, help="write the recording (.npz) here")
    ap.add_argument("--perturb", type=float, default=0.0)
    ap.add_argument(
        "--perturb-positions",
        type=float,
        default=0.0,
        help="initial grain positions of --point times (1 + this)",
    )
    ap.add_argument("--point", type=int, default=0, help="global id of the perturbed Gauss point")
    ap.add_argument("--compare", nargs=2, default=None, metavar=("A", "B"))
    ap.add_argument("--out", default=os.path.join(ROOT, "results", "rank_divergence"), help="output folder")
    ap.add_argument("--max-splits", type=int, default=0, help="solver.relaxation_max_splits of the run")
    ap.add_argument("--scene", default="band", choices=("band", "footing"))
    ap.add_argument("--tol", type=float, default=1e-12)
    ap.add_argument("--steps", type=int, default=None, help="load steps (default: the smoke's)")
    ap.add_argument(
        "--study",
        action="store_true",
        help="under mpiexec -n 2: 2 ranks against serial and perturbed serial runs, one table",
    )
    ap.add_argument(
        "--write", action="store_true", help="with --study: write the table into docs/localization.md"
    )
    args = ap.parse_args(argv)
    if args.study:
        text = study(args.scene, os.path.join(ROOT, "results", "rank_divergence", "study"))
        if text is not None:
            print(text)
            if args.write:
                from rve.util.docblock import replace_doc_block

                replace_doc_block(
                    os.path.join(ROOT, "docs", "localization.md"), f"rank_divergence_{args.scene}", text
                )
        return 0
    if args.compare:
        a, b = (dict(np.load(p)) for p in args.compare)
        print(f"A = {args.compare[0]} ({int(a['ranks'])} rank(s)), B = {args.compare[1]} ({int(b['ranks'])})")
        print("\n".join(compare(a, b, args.tol)))
        return 0
    out = args.out
    sc = scene(args.scene, out, args.steps)
    if args.max_splits:
        sc["solver"]["relaxation_max_splits"] = args.max_splits
    r = record_run(sc, args.perturb, args.point, positions=args.perturb_positions)
    from femdem.solver import MPI

    if MPI.COMM_WORLD.rank == 0:
        print(f"{int(r['ranks'])} rank(s), stopped by: {r['why']}")
        if "omega0" in r:
            big = np.abs(r["deps"]).max(axis=(1, 2))
            print(
                f"macro steps {r['step'].size}, of which with omega0 = 0 (no damping): "
                f"{int(np.sum(r['omega0'] == 0))}; largest strain increment of one RVE in one macro "
                f"step {big.max():.2e} (load step {int(r['step'][np.argmax(big)])})"
            )
        print("q (kPa):", " ".join(f"{x:.4f}" for x in r["q"]))
        if args.save:
            os.makedirs(os.path.dirname(os.path.abspath(args.save)), exist_ok=True)
            np.savez(args.save, **r)
    return 0


if __name__ == "__main__":
    sys.exit(main())
