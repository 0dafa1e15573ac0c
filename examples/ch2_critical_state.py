"""Critical state and micro-kinematics (thesis Figs. 2.12, 2.14, 2.15; Eq. 2.8-2.12, App. A).

The Chapter 2 sample (polydisperse discs, mean diameter 0.6, +/-66.74 %, k_n = k_t = 7.5e4,
isotropic pressure 100; a periodic cell, or the thesis' wall-bounded box with
``FEMDEM_CH2_MODE=box``) is sheared in drained biaxial compression far into
the critical-state regime for mu = 0.1, 0.5 and 0.9 (the same consolidated grains for each).
After every increment the tracker evaluates, besides friction and porosity:

* a closed-connected boundary (CCB) of the contact graph (``rve.ccb``: the outer loop of the
  contacting grains in the central 80 % of the periodic cell, or of the whole box -- the role the
  thesis gives to its boundary belt), its strain rate (Eq. 2.8) against the applied one;
* the dilation angle from the CCB (Eq. 2.10) beside the macro one from the applied strain
  (Eq. 2.9);
* the critical-state criterion (Eq. 2.11-2.12): sum |d| u_t_dot against sum |d| delta_dot u_r
  over the CCB; their difference is V eps_v_dot, so they converge as the volume stops changing
  (u_t_dot -> its rotational part: the tangential motion on the chain comes from branch rotation);
* the percentage of sliding contacts and the sliding / rolling / rotation split of all contacts
  (Fig. 2.13, Table 2.2).

The critical-state onset (green line in the plots) is ``detect_critical_state``: a window of
equivalent strain over which the friction angle no longer drifts and the volume no longer
changes. Fig. 2.15's fluctuating velocity field (Reynolds decomposition with space averaging) is
drawn from the grain displacements over two late increments of the mu = 0.5 test.

The thesis reports sliding percentages at critical state of about 22 %, 4 % and 2 % for
mu = 0.1, 0.5, 0.9, and concludes that below ~10 % sliding the residual strength no longer
depends on mu.

**The documented number**: sliding percentage at critical state for mu = 0.1 minus that for
mu = 0.9 (percentage points; the thesis' is ~20). docs/diagnostics.md gives it as a mean over
seeds (``--seeds``; its table there comes from the friction sweep's ``--seeds`` run, the same
tests with the same diagnostics). The 1438-disc single-seed numbers this text quoted were
measured before the RVE-response fix of issue 12 and were not rerun. The smoke size
(``FEMDEM_SMOKE=1``: 100 discs, mu = 0.1, 0.5, 0.9, 25 % axial strain at a rate of 0.05) is
sheared far into the residual regime: tests/examples/test_ch2_critical_state.py checks on it the
outcomes this size resolves, within bands from ``--smoke --seeds`` runs (its critical-state onset
is detected in only about half the tests at this size).

Run it: ``python examples/ch2_critical_state.py [out_dir]`` (writes ch2_critical_state.png and
ch2_fluctuations.png), or ``python examples/ch2_critical_state.py --seeds 0 1 2 [--smoke]`` for a
seed table.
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

NAMES = D.CHAPTER2_NAMES + D.CHAPTER2_CCB_NAMES
_BASE: dict = {}
MODE = os.environ.get("FEMDEM_CH2_MODE", "periodic")  # or "box": the thesis' wall-bounded container
THESIS_ASPECT = D.THESIS_ASPECT  # the thesis' Fig. 2.10 core (width x height), for --aspect thesis
#: the size of the seed study of docs/diagnostics.md (``--seeds``): what two shared cores finish
SEEDS_SIZE = {"n": 400, "increments": 50, "field_mu": None}


def setup(smoke: bool | None = None) -> dict:
    from rve.util.smoke import smoke_requested

    if smoke_requested(smoke):
        # the suite's sample, sheared far into the residual regime at each mu
        # (tests/examples/test_ch2_critical_state.py; its bands come from --smoke --seeds runs;
        # at this size the critical-state onset is detected in only about half the tests)
        return {
            "n": 100,
            "mus": (0.1, 0.5, 0.9),
            "axial_strain": 0.25,
            "increments": 25,
            "strain_rate": 0.05,
            "pressure": 100.0,
            "mode": MODE,
            "seed": 1,
            "hold_steps": 500,
            "workers": 1,
            "field_mu": None,
        }
    return {
        "n": 1438,
        "mus": (0.1, 0.5, 0.9),
        "axial_strain": 0.25,
        "increments": 100,
        "strain_rate": 0.02,
        "pressure": 100.0,
        "mode": MODE,
        "seed": 0,
        "hold_steps": 2000,
        "workers": 2,
        "field_mu": 0.5,
    }


def _shear(mu: float) -> dict:
    cfg, cell = _BASE["cfg"], _BASE["cell"]
    cell.restore(_BASE["snap"])
    cell.sim.state.mu[:] = mu
    p = cfg["pressure"]
    cell.deform(np.zeros(3), stress_target=np.array([-p, np.nan, np.nan]), steps=cfg["hold_steps"])
    n = cfg["increments"]
    rec = (int(0.85 * n), int(0.95 * n)) if mu == cfg["field_mu"] else ()
    t = time.perf_counter()
    s = D.run_biaxial(
        cell, p, cfg["axial_strain"], n, strain_rate=cfg["strain_rate"], names=NAMES, record_fields=rec
    )
    s.pop("tracker")
    summ = D.summarize_test(s)
    es = s["equivalent_strain"]
    cs = summ["strain_at_cs"]
    after = es >= cs if np.isfinite(cs) else es >= es[int(0.75 * es.shape[0])]
    for k in (
        "percentage_sliding",
        "percentage_rolling",
        "percentage_rotation",
        "percentage_static",
        "cs_criterion_residual",
        "ccb_rate_error",
        "coordination",
        "mechanical_coordination",
    ):
        summ[k + "_cs"] = float(np.nanmean(s[k][after]))
    # before the onset (from the first evaluation with a CCB interval): the Eq. 2.12 residual's mean
    before = ~after
    res = s["cs_criterion_residual"]
    summ["cs_criterion_residual_pre"] = float(np.nanmean(res[before])) if before.any() else float("nan")
    # the criterion's distance from A = B: mean |A - B| / (|A| + |B|) before and after the onset
    summ["cs_criterion_abs_pre"] = float(np.nanmean(np.abs(res[before]))) if before.any() else float("nan")
    summ["cs_criterion_abs_cs"] = float(np.nanmean(np.abs(res[after])))
    summ["equivalent_strain_final"] = float(es[-1])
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
    return {
        "number": rows[0]["sliding_cs"] - rows[-1]["sliding_cs"],
        "rows": rows,
        "series": [t["series"] for t in tests],
        "config": cfg,
        "consolidation": consolidation,
        "seconds": {"consolidation": t1 - t0, "tests": t2 - t1},
    }


def plot(out: dict, path: str, path_fields: str | None = None):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rows, series = out["rows"], out["series"]
    m = len(rows)
    fig, axs = plt.subplots(5, m, figsize=(4.2 * m, 14), squeeze=False)
    for c, (r, s) in enumerate(zip(rows, series)):
        es = s["equivalent_strain"]
        cs = r["strain_at_cs"]
        a = axs[0, c]
        a.plot(es, s["friction_angle"], label="Phi")
        a.plot(es, D.moving_average(s["dilation_angle_micro"], 3), label="psi (CCB, Eq. 2.10)")
        a.plot(
            es,
            D.moving_average(s["dilation_angle_macro"], 3),
            "--",
            lw=0.8,
            label="psi (applied strain, Eq. 2.9)",
        )
        a.set_title(f"mu = {r['mu']}")
        a.set_ylabel("angle [deg]")
        axs[1, c].plot(es, s["porosity"])
        axs[1, c].set_ylabel("porosity")
        axs[2, c].plot(es, D.moving_average(s["cs_sum_d_ut_rate"], 3), "b", label="sum |d| u_t_dot")
        axs[2, c].plot(es, D.moving_average(s["cs_sum_d_ddelta_ur"], 3), "r", label="sum |d| delta_dot u_r")
        axs[2, c].set_ylabel("Eq. 2.11-2.12")
        axs[3, c].plot(es, s["sliding_percentage"])
        axs[3, c].set_ylabel("sliding contacts [%]")
        for k, lab in (
            ("percentage_rolling", "rolling"),
            ("percentage_rotation", "rotation"),
            ("percentage_sliding", "sliding"),
        ):
            axs[4, c].plot(es, s[k], label=lab)
        axs[4, c].set_ylabel("mechanisms [%] (Fig. 2.13)")
        for a in axs[:, c]:
            if np.isfinite(cs):
                a.axvline(cs, color="g", lw=1)
            a.set_xlabel("equivalent strain eps_s")
        for a in (axs[0, c], axs[2, c], axs[4, c]):
            a.legend(fontsize="x-small")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    if path_fields:
        fl = [(r, s) for r, s in zip(rows, series) if s.get("fields")]
        if fl:
            r, s = fl[0]
            keys = sorted(s["fields"])
            fig, axs = plt.subplots(1, len(keys), figsize=(7 * len(keys), 6), squeeze=False)
            for a, k in zip(axs[0], keys):
                f = s["fields"][k]
                vel = f["dx"] / f["dt"]
                fluct, _ = D.fluctuating_velocity(
                    f["pos"], vel, mode="strips", bins=8, weights=f["radius"] ** 2
                )
                D.plot_fluctuating_velocity(
                    a,
                    f["pos"],
                    fluct,
                    radius=f["radius"],
                    title=f"mu = {r['mu']}, increment {k + 1}, eps_s = {s['equivalent_strain'][k + 1]:.3f}",
                )
            fig.tight_layout()
            fig.savefig(path_fields, dpi=110)


def run_seeds(cfg: dict, seeds) -> dict:
    """``run`` once per seed (a fresh sample each); rows by mu with mean +/- std over the seeds."""
    outs = [run({**cfg, "seed": int(s)}) for s in seeds]
    return {"seeds": [int(s) for s in seeds], "runs": outs, "config": cfg}


#: the columns of the seeds table: (key in a row, heading, digits)
COLUMNS = (
    ("strain_at_cs", "CS onset eps_s", 3),
    ("phi_peak", "Phi_peak [deg]", 2),
    ("phi_cv", "Phi_cv [deg]", 2),
    ("e_cs", "e_cs", 4),
    ("sliding_cs", "sliding at CS [%]", 1),
    ("sliding_max", "max sliding [%]", 1),
    ("percentage_rolling_cs", "rolling at CS [%]", 1),
    ("percentage_rotation_cs", "rotation at CS [%]", 1),
    ("cs_criterion_residual_pre", "Eq. 2.12 residual before onset", 2),
    ("cs_criterion_residual_cs", "Eq. 2.12 residual at CS", 2),
    ("cs_criterion_abs_pre", "mean \\|residual\\| before onset", 2),
    ("cs_criterion_abs_cs", "mean \\|residual\\| at CS", 2),
    ("ccb_rate_error_cs", "CCB rate error at CS", 2),
)


def seeds_table(res: dict) -> str:
    cfg, runs = res["config"], res["runs"]
    mus = [r["mu"] for r in runs[0]["rows"]]
    lines = [
        "| mu | " + " | ".join(h for _, h, _ in COLUMNS) + " | CS found |",
        "|---" * (len(COLUMNS) + 2) + "|",
    ]
    for k, mu in enumerate(mus):
        rr = [run["rows"][k] for run in runs]
        cells = [D.format_mean_std([r[key] for r in rr], d) for key, _, d in COLUMNS]
        lines.append(
            f"| {mu} | " + " | ".join(cells) + f" | {sum(bool(r['cs_found']) for r in rr)}/{len(rr)} |"
        )
    num = [run["number"] for run in runs]
    secs = sum(run["seconds"]["consolidation"] + run["seconds"]["tests"] for run in runs)
    lines += [
        "",
        f"Sliding at CS, mu = {mus[0]} minus mu = {mus[-1]}: **{D.format_mean_std(num, 1)}** "
        f"percentage points. {D.seeds_note(res['seeds'])}; "
        f"{cfg['n']} discs, {cfg['mode']} cell, {100 * cfg['axial_strain']:.0f} % axial strain in "
        f"{cfg['increments']} increments at an axial strain rate of {cfg['strain_rate']}; "
        f"{D.cost_note(secs)}. "
        + D.printed_by(
            "ch2_critical_state.py",
            res["seeds"],
            cfg,
            " --smoke" if cfg["n"] == 100 and cfg["increments"] == 25 else "",
        ),
    ]
    return "\n".join(lines)


def main(argv=None):
    import argparse

    ap = argparse.ArgumentParser(description="thesis Figs. 2.12, 2.14, 2.15")
    ap.add_argument("out_dir", nargs="?", default=".")
    ap.add_argument("--seeds", type=int, nargs="+", help="one run per seed; prints mean +/- std")
    ap.add_argument("--n", type=int, help="discs (default 1438; 400 with --seeds)")
    ap.add_argument("--mode", choices=("periodic", "box"), default=MODE)
    ap.add_argument(
        "--aspect",
        choices=("square", "thesis"),
        default="square",
        help="box side ratio: square or the thesis' 25.3 x 22.15",
    )
    ap.add_argument("--smoke", action="store_true", help="the suite's size (with --seeds: its bands)")
    ap.add_argument("--write", action="store_true", help="rewrite the block in docs/diagnostics.md")
    a = ap.parse_args(argv)
    cfg = setup(smoke=a.smoke or None)
    cfg["mode"] = a.mode
    cfg["aspect"] = THESIS_ASPECT if a.aspect == "thesis" else (1.0, 1.0)
    if a.seeds:
        if not a.smoke:
            cfg.update(SEEDS_SIZE)
        if a.n:
            cfg["n"] = a.n
        res = run_seeds(cfg, a.seeds)
        text = seeds_table(res)
        print(text)
        D.save_run(
            {
                "runs": [{k: v for k, v in r.items() if k != "series"} for r in res["runs"]],
                "series": [s for r in res["runs"] for s in r["series"]],
            },
            a.out_dir,
            "ch2_critical_state_seeds",
        )
        if a.write:
            block = (
                "ch2_critical_state"
                + ("_box" if cfg["mode"] == "box" else "")
                + ("_smoke" if a.smoke else "")
            )
            replace_doc_block(
                os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "docs", "diagnostics.md"),
                block,
                text,
            )
        return
    if a.n:
        cfg["n"] = a.n
    out = run(cfg)
    for r in out["rows"]:
        print(
            f"mu={r['mu']}: Phi_peak {r['phi_peak']:.2f}, Phi_cv {r['phi_cv']:.2f}, "
            f"psi_max {r['psi_max']:.2f}, CS onset eps_s {r['strain_at_cs']:.3f} (found {r['cs_found']}), "
            f"sliding at CS {r['sliding_cs']:.2f} % "
            f"(max {r['sliding_max']:.2f} %), rolling {r['percentage_rolling_cs']:.1f} %, rotation "
            f"{r['percentage_rotation_cs']:.1f} %, Eq. 2.12 residual {r['cs_criterion_residual_cs']:.3f} "
            f"(before the onset {r['cs_criterion_residual_pre']:.3f}), "
            f"CCB rate error {r['ccb_rate_error_cs']:.3f}, e_cs {r['e_cs']:.4f}, {r['seconds']:.0f} s"
        )
    print(f"sliding at CS, mu min - mu max: {out['number']:.2f} percentage points")
    print("seconds:", {k: round(v, 1) for k, v in out["seconds"].items()})
    d = a.out_dir
    D.save_run(out, d, "ch2_critical_state")
    plot(out, os.path.join(d, "ch2_critical_state.png"), os.path.join(d, "ch2_fluctuations.png"))


if __name__ == "__main__":
    main()
