"""Peak strength, maximum dilation and residual strength versus inter-particle friction
(thesis Fig. 2.11 and Table 2.1, Eq. 2.9-2.10).

One dense sample of the Chapter 2 recipe (polydisperse discs, mean diameter 0.6, +/-66.74 %,
k_n = k_t = 7.5e4, isotropic pressure 100; a periodic cell, or the thesis' wall-bounded box with
``FEMDEM_CH2_MODE=box``) is sheared in drained biaxial
compression (lateral stress held at 100) once for each inter-particle friction coefficient
mu = 0.1, 0.2, ..., 0.9: the same grains, the same consolidated state, only mu changes (after a
short isotropic hold at the new mu). From each test's series (``rve.diagnostics.summarize_test``):

* Phi_peak, the maximum mobilized friction angle (Eq. 2.2);
* psi_max, the maximum dilation angle from a closed-connected boundary of the contact graph
  (Eq. 2.10; 3-sample moving average), and the macro one from the applied strain (Eq. 2.9);
* Phi_cv, the residual friction: the mean friction angle from the critical-state onset
  (``detect_critical_state``) on, or over the last quarter of the test when no onset is found.

Table 2.1 then checks the plane-strain stress-dilatancy relations (sawtooth, Taylor, Bolton)
against the measured Phi_peak; the thesis finds Bolton's the most accurate and the residual
strength independent of mu above ~0.4.

**The documented number**: Phi_peak(mu = 0.9) - Phi_peak(mu = 0.1), the gain of peak strength over
the sweep. docs/diagnostics.md gives it, the sweep's table and Table 2.1 beside the thesis' two
rows as means over seeds from ``--seeds`` (400 discs; the same tests also give the doc's
critical-state and sliding tables; ``--write`` rewrites those blocks). The 1438-disc
single-seed numbers this text quoted were measured before the RVE-response fix of issue 12 and
were not rerun. The smoke size (``FEMDEM_SMOKE=1``: 100 discs, mu = 0.1 and 0.5, 4 % axial
strain) only runs end to end; the suite's Chapter 2 outcomes are tested on
tests/examples/test_ch2_critical_state.py's sample, which reaches critical state.

Run it: ``python examples/ch2_friction_sweep.py [out_dir]`` (writes ch2_friction_sweep.png), or
``python examples/ch2_friction_sweep.py --seeds 0 1 2 --mus 0.1 0.3 0.5 0.7 0.9 [--mode box --aspect
thesis] [--write]`` for the seed tables.
"""

from __future__ import annotations

import os
import sys
import time

import numpy as np

try:
    import rve  # noqa: F401
except ImportError:  # a checkout without `pip install -e .`
    sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
from rve import diagnostics as D
from rve.util.docblock import replace_doc_block

NAMES = D.CHAPTER2_NAMES + ("dilation_angle",)
#: --seeds: also the Fig. 2.14 diagnostics and the sliding thresholds (docs/diagnostics.md's
#: critical-state and sliding-gap tables come from the same tests)
SEEDS_NAMES = D.CHAPTER2_NAMES + D.CHAPTER2_CCB_NAMES + ("sliding_thresholds",)
EXTRA_CS = (
    "percentage_sliding",
    "percentage_rolling",
    "percentage_rotation",
    "cs_criterion_residual",
    "ccb_rate_error",
    "sliding_eps00",
    "sliding_eps01",
    "sliding_eps05",
    "sliding_eps10",
    "sliding_force_weighted",
)
_SEEDS: dict = {}  # seed -> consolidated sample, for run_seeds' forked workers
_BASE: dict = {}  # the consolidated sample, shared with forked workers
MODE = os.environ.get("FEMDEM_CH2_MODE", "periodic")  # or "box": the thesis' wall-bounded container
THESIS_ASPECT = D.THESIS_ASPECT  # the thesis' Fig. 2.10 core (width x height), for --aspect thesis
#: the size of the seed study of docs/diagnostics.md (``--seeds``): what two shared cores finish
SEEDS_SIZE = {"n": 400, "increments": 50, "names": SEEDS_NAMES}


def setup(smoke: bool | None = None) -> dict:
    from rve.util.smoke import smoke_requested

    if smoke_requested(smoke):
        return {
            "n": 100,
            "mus": (0.1, 0.5),
            "axial_strain": 0.04,
            "increments": 8,
            "strain_rate": 0.05,
            "pressure": 100.0,
            "mode": MODE,
            "seed": 1,
            "hold_steps": 500,
            "workers": 1,
        }
    return {
        "n": 1438,
        "mus": tuple(round(0.1 * k, 1) for k in range(1, 10)),
        "axial_strain": 0.25,
        "increments": 100,
        "strain_rate": 0.02,
        "pressure": 100.0,
        "mode": MODE,
        "seed": 0,
        "hold_steps": 2000,
        "workers": 2,
    }


def _shear(mu: float) -> dict:
    """One drained biaxial test of the shared sample at friction mu (run in a worker)."""
    cfg, cell = _BASE["cfg"], _BASE["cell"]
    cell.restore(_BASE["snap"])
    cell.sim.state.mu[:] = mu
    p = cfg["pressure"]
    # a hold at the new friction (axial strain fixed, lateral stress servoed as in the test):
    # tangential forces above mu f_n relax first
    cell.deform(np.zeros(3), stress_target=np.array([-p, np.nan, np.nan]), steps=cfg["hold_steps"])
    t = time.perf_counter()
    s = D.run_biaxial(
        cell,
        p,
        cfg["axial_strain"],
        cfg["increments"],
        strain_rate=cfg["strain_rate"],
        names=cfg.get("names", NAMES),
    )
    s.pop("tracker")
    s.pop("fields")
    summ = D.summarize_test(s, psi_key="dilation_angle_micro")
    # the critical-state means (Fig. 2.14) of whatever else was evaluated: from the onset on
    es = s["equivalent_strain"]
    cs = summ["strain_at_cs"]
    after = es >= cs if np.isfinite(cs) else es >= es[int(0.75 * es.shape[0])]
    for k in EXTRA_CS:
        if k in s:
            summ[k + "_cs"] = float(np.nanmean(s[k][after]))
    if "cs_criterion_residual" in s:
        res = s["cs_criterion_residual"]
        summ["cs_criterion_residual_pre"] = float(np.nanmean(res[~after]))
        summ["cs_criterion_abs_pre"] = float(np.nanmean(np.abs(res[~after])))
        summ["cs_criterion_abs_cs"] = float(np.nanmean(np.abs(res[after])))
    summ["psi_max_macro"] = D.summarize_test(s, psi_key="dilation_angle_macro")["psi_max"]
    summ["taylor_error_tan"] = D.stress_dilatancy(summ["phi_peak"], summ["phi_cv"], summ["psi_max"])[
        "taylor"
    ]["error_percent_tan"]
    summ["mu"] = mu
    summ["seconds"] = time.perf_counter() - t
    return {"summary": summ, "series": s}


def run(cfg: dict) -> dict:
    t0 = time.perf_counter()
    cell, consolidation = D.chapter2_sample(cfg)
    _BASE.update({"cfg": cfg, "cell": cell, "snap": cell.snapshot()})
    t1 = time.perf_counter()
    tests = D.parallel_map(_shear, cfg["mus"], cfg["workers"])
    t2 = time.perf_counter()
    rows = [t["summary"] for t in tests]
    recs, table = D.stress_dilatancy_table(rows)
    mus = np.array([r["mu"] for r in rows])
    cv = np.array([r["phi_cv"] for r in rows])
    hi = mus >= 0.4 - 1e-9
    return {
        "number": rows[-1]["phi_peak"] - rows[0]["phi_peak"],
        "rows": recs,
        "table": table,
        "phi_cv_spread_mu_ge_0.4": float(np.ptp(cv[hi])) if hi.sum() > 1 else float("nan"),
        "series": [t["series"] for t in tests],
        "config": cfg,
        "consolidation": consolidation,
        "seconds": {"consolidation": t1 - t0, "tests": t2 - t1},
    }


def plot(out: dict, path: str):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rows = out["rows"]
    mu = [r["mu"] for r in rows]
    fig, axs = plt.subplots(1, 2, figsize=(11, 4.5))
    axs[0].plot(mu, [r["phi_peak"] for r in rows], "r-o", label="peak friction Phi_peak")
    axs[0].plot(mu, [r["psi_max"] for r in rows], "b-o", label="max dilation psi_max (Eq. 2.10)")
    axs[0].plot(mu, [r["psi_max_macro"] for r in rows], "b--", label="max dilation (applied strain, Eq. 2.9)")
    axs[0].plot(mu, [r["phi_cv"] for r in rows], "g-o", label="residual friction Phi_cv")
    axs[0].set_xlabel("inter-particle friction mu")
    axs[0].set_ylabel("angle [deg]")
    axs[0].set_title("Fig. 2.11")
    axs[0].legend(fontsize="small")
    for s, r in zip(out["series"], rows):
        axs[1].plot(s["equivalent_strain"], s["friction_angle"], lw=0.8, label=f"mu={r['mu']}")
    axs[1].set_xlabel("equivalent strain eps_s")
    axs[1].set_ylabel("Phi [deg]")
    axs[1].legend(fontsize="x-small", ncol=3)
    fig.tight_layout()
    fig.savefig(path, dpi=120)


def _shear_seed(job):
    seed, mu = job
    _BASE.update(_SEEDS[seed])
    out = _shear(mu)
    out["summary"]["seed"] = seed
    return out


def run_seeds(cfg: dict, seeds) -> dict:
    """One fresh sample per seed, consolidated here, then every (seed, mu) test in
    ``cfg["workers"]`` forked processes."""
    t0 = time.perf_counter()
    cons = {}
    for sd in seeds:
        c = {**cfg, "seed": int(sd)}
        cell, cons[int(sd)] = D.chapter2_sample(c)
        _SEEDS[int(sd)] = {"cfg": c, "cell": cell, "snap": cell.snapshot()}
        print(f"  seed {sd} consolidated: {cons[int(sd)]}", flush=True)
    t1 = time.perf_counter()
    jobs = [(int(sd), mu) for sd in seeds for mu in cfg["mus"]]
    tests = D.parallel_map(_shear_seed, jobs, cfg["workers"])
    t2 = time.perf_counter()
    runs = []
    for sd in seeds:
        rows = [t["summary"] for t in tests if t["summary"]["seed"] == int(sd)]
        recs, _ = D.stress_dilatancy_table(rows)
        mus = np.array([r["mu"] for r in rows])
        cv = np.array([r["phi_cv"] for r in rows])
        hi = mus >= 0.4 - 1e-9
        runs.append(
            {
                "seed": int(sd),
                "number": rows[-1]["phi_peak"] - rows[0]["phi_peak"],
                "rows": recs,
                "phi_cv_spread_mu_ge_0.4": float(np.ptp(cv[hi])) if hi.sum() > 1 else float("nan"),
                "consolidation": cons[int(sd)],
            }
        )
    return {
        "seeds": [int(s) for s in seeds],
        "runs": runs,
        "config": cfg,
        "series": [t["series"] for t in tests],
        "seconds": {"consolidation": t1 - t0, "tests": t2 - t1},
    }


def seeds_table(res: dict) -> str:
    """Fig. 2.11 / Table 2.1 over seeds: mean +/- std by mu, then the thesis' two rows beside ours."""
    cfg, runs = res["config"], res["runs"]
    mus = [r["mu"] for r in runs[0]["rows"]]
    cols = (
        ("phi_peak", "Phi_peak"),
        ("phi_cv", "Phi_cv"),
        ("psi_max", "psi_max (Eq. 2.10)"),
        ("psi_max_macro", "psi_max (Eq. 2.9)"),
        ("sawtooth_error", "sawtooth err [%]"),
        ("taylor_error_tan", "Taylor err, tangents [%]"),
        ("bolton_error", "Bolton err [%]"),
    )
    lines = ["| mu | " + " | ".join(h for _, h in cols) + " | CS found |", "|---" * (len(cols) + 2) + "|"]
    for k, mu in enumerate(mus):
        rr = [run["rows"][k] for run in runs]
        lines.append(
            f"| {mu} | "
            + " | ".join(D.format_mean_std([r[key] for r in rr], 2) for key, _ in cols)
            + f" | {sum(bool(r['cs_found']) for r in rr)}/{len(rr)} |"
        )
    means = {
        m: [float(np.mean([r[m + "_error"] for r in run["rows"]])) for run in runs]
        for m in ("sawtooth", "bolton")
    }
    means["taylor_tan"] = [float(np.mean([r["taylor_error_tan"] for r in run["rows"]])) for run in runs]
    lines.append(
        "| mean over mu | | | | | "
        + " | ".join(D.format_mean_std(means[m], 1) for m in ("sawtooth", "taylor_tan", "bolton"))
        + " | |"
    )
    num = [run["number"] for run in runs]
    spread = [run["phi_cv_spread_mu_ge_0.4"] for run in runs]
    cv_std = (
        [float(np.std([run["rows"][k]["phi_cv"] for run in runs], ddof=1)) for k in range(len(mus))]
        if len(runs) > 1
        else [float("nan")]
    )
    secs = res["seconds"]["consolidation"] + res["seconds"]["tests"]
    lines += [
        "",
        f"Phi_peak(mu = {mus[-1]}) - Phi_peak(mu = {mus[0]}) = **{D.format_mean_std(num, 1)} deg**; "
        f"max - min of Phi_cv over mu >= 0.4 within a seed: {D.format_mean_std(spread, 2)} deg, against a "
        f"seed-to-seed std of Phi_cv at one mu of {np.nanmean(cv_std):.2f} deg (mean over mu). "
        f"{D.seeds_note(res['seeds'])}; {cfg['n']} discs, "
        f"{cfg['mode']} cell, {100 * cfg['axial_strain']:.0f} % axial strain in {cfg['increments']} "
        f"increments "
        f"at an axial strain rate of {cfg['strain_rate']}; {D.cost_note(secs, res.get('loadavg'))}. "
        + D.printed_by("ch2_friction_sweep.py", res["seeds"], cfg, f" --mus {' '.join(map(str, mus))}"),
        "",
        "Beside the thesis' Table 2.1 (its rows attributed as in the text above):",
        "",
        "| mu | | Phi_peak | Phi_cv | psi_max | Phi_cv / Phi_peak | sawtooth | Taylor (tangents) | Bolton |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for mu, th in D.THESIS_TABLE_2_1.items():
        pk, cv, psi = th["angles"]
        e = th["errors"]
        lines.append(
            f"| {mu} | thesis | {pk} | {cv} | {psi} | {cv / pk:.2f} | {e[0]} % | {e[1]} % | {e[2]} % |"
        )
        if mu in mus:
            k = mus.index(mu)
            rr = [run["rows"][k] for run in runs]
            f = lambda key, d=2, rr=rr: D.format_mean_std([r[key] for r in rr], d)  # noqa: E731
            lines.append(
                f"| {mu} | femdem | {f('phi_peak')} | {f('phi_cv')} | {f('psi_max')} | "
                f"{D.format_mean_std([r['phi_cv'] / r['phi_peak'] for r in rr], 2)} | "
                f"{f('sawtooth_error', 1)} % | {f('taylor_error_tan', 1)} % | {f('bolton_error', 1)} % |"
            )
    return "\n".join(lines)


#: the columns of the critical-state table (Fig. 2.14): (key in a row, heading, digits)
CS_COLUMNS = (
    ("strain_at_cs", "CS onset eps_s", 3),
    ("phi_cv", "Phi_cv [deg]", 2),
    ("e_cs", "e_cs", 4),
    ("sliding_cs", "sliding at CS [%]", 1),
    ("sliding_force_weighted_cs", "force-weighted [%]", 1),
    ("sliding_max", "max sliding [%]", 1),
    ("percentage_rolling_cs", "rolling / rotation at CS [%]", 1),
    ("cs_criterion_residual_pre", "Eq. 2.12 residual before / after the onset", 2),
    ("cs_criterion_abs_pre", "mean \\|residual\\| before / after", 2),
    ("ccb_rate_error_cs", "CCB rate error at CS", 2),
)
THESIS_SLIDING = {0.1: "~22", 0.5: "~4", 0.9: "~2"}


def critical_state_table(res: dict, mus=(0.1, 0.5, 0.9)) -> str:
    """Fig. 2.14's numbers at critical state from the same tests (rows for ``mus``)."""
    runs = res["runs"]
    all_mus = [r["mu"] for r in runs[0]["rows"]]
    f = D.format_mean_std
    lines = [
        "| mu | " + " | ".join(h for _, h, _ in CS_COLUMNS) + " | CS found | thesis sliding |",
        "|---" * (len(CS_COLUMNS) + 3) + "|",
    ]
    nums = []
    for mu in mus:
        if mu not in all_mus:
            continue
        k = all_mus.index(mu)
        rr = [run["rows"][k] for run in runs]
        cells = []
        for key, _, d in CS_COLUMNS:
            if key == "percentage_rolling_cs":
                cells.append(
                    f"{f([r[key] for r in rr], d)} / {f([r['percentage_rotation_cs'] for r in rr], d)}"
                )
            elif key == "cs_criterion_residual_pre":
                cells.append(
                    f"{f([r[key] for r in rr], d)} / {f([r['cs_criterion_residual_cs'] for r in rr], d)}"
                )
            elif key == "cs_criterion_abs_pre":
                pre = [r.get(key, float("nan")) for r in rr]
                post = [r.get("cs_criterion_abs_cs", float("nan")) for r in rr]
                cells.append(f"{f(pre, d)} / {f(post, d)}")
            else:
                cells.append(f([r.get(key, float("nan")) for r in rr], d))
        lines.append(
            f"| {mu} | " + " | ".join(cells) + f" | {sum(bool(r['cs_found']) for r in rr)}/{len(rr)} | "
            f"{THESIS_SLIDING.get(mu, '')} % |"
        )
    if mus[0] in all_mus and mus[-1] in all_mus:
        a, b = all_mus.index(mus[0]), all_mus.index(mus[-1])
        nums = [run["rows"][a]["sliding_cs"] - run["rows"][b]["sliding_cs"] for run in runs]
        lines += [
            "",
            f"Sliding at CS, mu = {mus[0]} minus mu = {mus[-1]}: **{f(nums, 1)}** percentage points "
            f"(thesis ~20); the same tests as the table above.",
        ]
    return "\n".join(lines)


def main(argv=None):
    import argparse

    ap = argparse.ArgumentParser(description="thesis Fig. 2.11 and Table 2.1")
    ap.add_argument("out_dir", nargs="?", default=".")
    ap.add_argument("--seeds", type=int, nargs="+", help="one run per seed; prints mean +/- std")
    ap.add_argument("--n", type=int, help="discs (default 1438; 400 with --seeds)")
    ap.add_argument("--mus", type=float, nargs="+", help="friction coefficients (default 0.1 ... 0.9)")
    ap.add_argument("--mode", choices=("periodic", "box"), default=MODE)
    ap.add_argument(
        "--aspect",
        choices=("square", "thesis"),
        default="square",
        help="box side ratio: square or the thesis' 25.3 x 22.15",
    )
    ap.add_argument("--from-json", help="print (and --write) the tables of a saved --seeds run")
    ap.add_argument("--write", action="store_true", help="rewrite the blocks in docs/diagnostics.md")
    ap.add_argument(
        "--block", help="with --write: the friction-sweep block's name (default ch2_friction_sweep[_box])"
    )
    a = ap.parse_args(argv)
    cfg = setup()
    cfg["mode"] = a.mode
    cfg["aspect"] = THESIS_ASPECT if a.aspect == "thesis" else (1.0, 1.0)
    if a.mus:
        cfg["mus"] = tuple(a.mus)
    if a.seeds or a.from_json:
        cfg.update(SEEDS_SIZE)
        if a.n:
            cfg["n"] = a.n
        if a.from_json:
            import json

            with open(a.from_json) as fh:
                res = json.load(fh)
            cfg = res["config"]
        else:
            res = run_seeds(cfg, a.seeds)
            res["loadavg"] = os.getloadavg()
        text = seeds_table(res)
        print(text)
        cs_text = critical_state_table(res)
        print()
        print(cs_text)
        if not a.from_json:
            D.save_run(res, a.out_dir, "ch2_friction_sweep_seeds")
        if a.write:
            suffix = "_box" if cfg["mode"] == "box" else ""
            doc = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "docs", "diagnostics.md")
            replace_doc_block(doc, a.block or ("ch2_friction_sweep" + suffix), text)
            if any(m in cfg["mus"] for m in (0.1, 0.5, 0.9)):
                replace_doc_block(
                    doc, (a.block + "_cs") if a.block else ("ch2_critical_state" + suffix), cs_text
                )
        return
    if a.n:
        cfg["n"] = a.n
    out = run(cfg)
    print(out["table"])
    for r in out["rows"]:
        print(
            f"mu={r['mu']:.1f}: Phi_peak {r['phi_peak']:.2f}, Phi_cv {r['phi_cv']:.2f} "
            f"(cs found: {r['cs_found']}), "
            f"psi_max {r['psi_max']:.2f} (applied strain {r['psi_max_macro']:.2f}), {r['seconds']:.0f} s"
        )
    print(
        f"Phi_peak(mu max) - Phi_peak(mu min) = {out['number']:.2f} deg; spread of Phi_cv for mu >= 0.4: "
        f"{out['phi_cv_spread_mu_ge_0.4']:.2f} deg"
    )
    print("seconds:", {k: round(v, 1) for k, v in out["seconds"].items()})
    d = a.out_dir
    D.save_run(out, d, "ch2_friction_sweep")
    plot(out, os.path.join(d, "ch2_friction_sweep.png"))


if __name__ == "__main__":
    main()
