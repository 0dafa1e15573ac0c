"""Why is femdem's sliding percentage at critical state above the thesis' (Fig. 2.14)?

The thesis reports about 22 / 4 / 2 % of contacts sliding at critical state for mu = 0.1 / 0.5 /
0.9 (2314 discs, implicit contact dynamics with theta = 1, a boundary belt in a box with
quasi-frictionless walls). This study measures, over several seeds, the candidate causes that
docs/diagnostics.md had not measured:

* **boundaries**: the periodic cell against the wall-bounded box (in the thesis' side ratio
  25.3 x 22.15 when ``--aspect thesis``);
* **the sliding threshold**: a contact counts as sliding when |f_t| >= (1 - eps) mu f_n, for
  eps = 0 (at the Coulomb limit; the engine's flag), 0.01, 0.05 and 0.10, and force-weighted
  (sum f_n of sliding contacts / sum f_n) instead of counted;
* **contact stiffness** toward the thesis' rigid contacts: k_n = k_t = 7.5e4 x 1, 4, 16 (the
  time step shrinks as 1/sqrt(k), so a stiffer test costs sqrt(k) more steps).

Every variant is a drained biaxial test (lateral stress 100, 25 % axial strain in 50 increments
at an axial strain rate of 0.02) of the Chapter 2 recipe (``rve.packing.chapter2_recipe``)
consolidated once per (variant, seed) and sheared at each mu from the same consolidated state.
"At critical state" is the mean from the detected onset (``detect_critical_state``), or over the
last quarter of the test when none is found (the table says in how many tests it was found).

Run: ``python benchmarks/ch2_sliding_gap.py [--seeds 0 1 2] [--n 400] [--variants periodic box
stiff4 stiff16] [--workers 2] [--json out.json]``; prints one table, mean +/- std over seeds.
``--write`` replaces the block between ``<!-- ch2_sliding_gap:begin -->`` and ``:end`` in
docs/diagnostics.md with the table.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time

import numpy as np

try:
    import rve  # noqa: F401
except ImportError:  # a checkout without `pip install -e .`
    sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
from rve import diagnostics as D
from rve.diagnostics.measures import SLIDING_EPS as EPS
from rve.diagnostics.measures import SLIDING_THRESHOLD_KEYS as SLIDING_KEYS
from rve.packing import chapter2_recipe
from rve.util.docblock import replace_doc_block

THESIS = {0.1: 22.0, 0.5: 4.0, 0.9: 2.0}
THESIS_ASPECT = (25.3, 22.15)
KN = 7.5e4
VARIANTS = {
    # name: (mode, stiffness factor)
    "periodic": ("periodic", 1.0),
    "box": ("box", 1.0),
    "stiff4": ("periodic", 4.0),
    "stiff16": ("periodic", 16.0),
    "box_stiff4": ("box", 4.0),
}


def _key(eps: float) -> str:
    return f"sliding_eps{int(round(100 * eps)):02d}"


NAMES = ("friction_angle", "strain", "void_ratio", "sliding", "sliding_thresholds")


def one(job) -> list[dict]:
    variant, seed, cfg = job
    mode, kfac = VARIANTS[variant]
    aspect = THESIS_ASPECT if (mode == "box" and cfg["aspect"] == "thesis") else (1.0, 1.0)
    t0 = time.perf_counter()
    cell, _ = chapter2_recipe(
        n=cfg["n"], mode=mode, seed=seed, pressure=100.0, mu=0.5, kn=KN * kfac, kt=KN * kfac, aspect=aspect
    )
    snap = cell.snapshot()
    t_cons = time.perf_counter() - t0
    rows = []
    for mu in cfg["mus"]:
        t = time.perf_counter()
        cell.restore(snap)
        cell.sim.state.mu[:] = mu
        cell.deform(np.zeros(3), stress_target=np.array([-100.0, np.nan, np.nan]), steps=cfg["hold_steps"])
        s = D.run_biaxial(
            cell, 100.0, cfg["axial_strain"], cfg["increments"], strain_rate=cfg["rate"], names=NAMES
        )
        s.pop("tracker", None)
        s.pop("fields", None)
        summ = D.summarize_test(s)
        es = s["equivalent_strain"]
        cs = summ["strain_at_cs"]
        after = es >= cs if np.isfinite(cs) else es >= es[int(0.75 * es.shape[0])]
        row = {
            "variant": f"{variant} ({cfg['n']} discs, rate {cfg['rate']})",
            "seed": seed,
            "mu": mu,
            "cs_found": bool(summ["cs_found"]),
            "phi_cv": summ["phi_cv"],
            "phi_peak": summ["phi_peak"],
            "flag": float(np.nanmean(s["sliding_percentage"][after])),
            "seconds": time.perf_counter() - t,
            "consolidation_s": t_cons,
        }
        for k in SLIDING_KEYS:
            row[k] = float(np.nanmean(s[k][after]))
        rows.append(row)
        print(
            f"  {variant} seed {seed} mu {mu}: flag {row['flag']:.2f} %, "
            f"eps.05 {row['sliding_eps05']:.2f} %, "
            f"fw {row['sliding_force_weighted']:.2f} %, Phi_cv {row['phi_cv']:.2f}, cs {row['cs_found']}, "
            f"{row['seconds']:.0f} s",
            flush=True,
        )
    return rows


def sweep_rows(path: str, mus) -> list[dict]:
    """The periodic variant's rows from a ``ch2_friction_sweep.py --seeds`` run: the same tests
    (recipe, seeds, strain, increments, rate, hold) with the sliding thresholds evaluated."""
    data = json.load(open(path))
    c = data["config"]
    where = "box 25.3 x 22.15" if c["mode"] == "box" else "periodic"
    variant = f"sweep {where} ({c['n']} discs, rate {c['strain_rate']})"
    rows = []
    for run in data["runs"]:
        for r in run["rows"]:
            if not any(abs(r["mu"] - m) < 1e-9 for m in mus):
                continue
            row = {
                "variant": variant,
                "seed": run["seed"],
                "mu": r["mu"],
                "cs_found": r["cs_found"],
                "phi_cv": r["phi_cv"],
                "phi_peak": r["phi_peak"],
                "flag": r["sliding_cs"],
            }
            for k in SLIDING_KEYS:
                row[k] = r[k + "_cs"]
            rows.append(row)
    return rows


def ms(x) -> str:
    x = np.asarray(x, float)
    x = x[np.isfinite(x)]
    if x.size == 0:
        return "n/a"
    return f"{x.mean():.1f} +/- {x.std(ddof=1):.1f}" if x.size > 1 else f"{x.mean():.1f}"


def table(rows: list[dict], cfg: dict) -> str:
    head = (
        "| variant | mu | at the limit (eps = 0) | eps = 0.01 | eps = 0.05 | eps = 0.10 | force-weighted | "
        "Phi_cv [deg] | CS found | thesis |\n|---|---|---|---|---|---|---|---|---|---|"
    )
    lines = [head]
    variants = list(dict.fromkeys(r["variant"] for r in rows))
    for v in variants:
        for mu in sorted({r["mu"] for r in rows if r["variant"] == v}):
            rr = [r for r in rows if r["variant"] == v and r["mu"] == mu]
            if not rr:
                continue
            cells = [ms([r[_key(e)] for r in rr]) for e in EPS]
            lines.append(
                f"| {v} | {mu} | "
                + " | ".join(f"{c} %" for c in cells)
                + f" | {ms([r['sliding_force_weighted'] for r in rr])} % | {ms([r['phi_cv'] for r in rr])} | "
                f"{sum(r['cs_found'] for r in rr)}/{len(rr)} | ~{THESIS.get(mu, float('nan')):.0f} % |"
            )
    seeds = sorted({r["seed"] for r in rows})
    lines.append("")
    lines.append(
        f"Mean +/- std over the seeds of each row (CS found: x of the row's seed count; seeds "
        f"{', '.join(map(str, seeds))}). This script's rows: {100 * cfg['axial_strain']:.0f} % axial "
        f"strain in {cfg['increments']} increments, hold {cfg['hold_steps']} steps, box aspect "
        f"{'25.3 x 22.15' if cfg['aspect'] == 'thesis' else 'square'}; stiffN: "
        "k_n = k_t = N x 7.5e4 (periodic cell). The sweep rows are the friction sweep's "
        f"tests (`--add-sweep`). Printed by `python benchmarks/ch2_sliding_gap.py {' '.join(sys.argv[1:])}`."
    )
    return "\n".join(lines)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    ap.add_argument("--n", type=int, default=400)
    ap.add_argument("--mus", type=float, nargs="+", default=[0.1, 0.5, 0.9])
    ap.add_argument(
        "--variants", nargs="*", default=["periodic", "box", "stiff4", "stiff16"], choices=list(VARIANTS)
    )
    ap.add_argument("--aspect", choices=("thesis", "square"), default="thesis")
    ap.add_argument("--axial-strain", type=float, default=0.25)
    ap.add_argument("--increments", type=int, default=50)
    ap.add_argument("--rate", type=float, default=0.02)
    ap.add_argument("--hold-steps", type=int, default=2000)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--json", default=None, help="write the rows here")
    ap.add_argument("--from-json", nargs="+", default=None, help="print the table of rows written before")
    ap.add_argument(
        "--add-sweep",
        nargs="+",
        default=None,
        help="also the rows of `ch2_friction_sweep.py --seeds` runs (their ch2_friction_sweep_seeds.json)",
    )
    ap.add_argument("--write", action="store_true", help="rewrite the block in docs/diagnostics.md")
    a = ap.parse_args(argv)
    cfg = {
        "n": a.n,
        "mus": tuple(a.mus),
        "axial_strain": a.axial_strain,
        "increments": a.increments,
        "rate": a.rate,
        "hold_steps": a.hold_steps,
        "aspect": a.aspect,
    }
    if a.from_json:
        rows = []
        for path in a.from_json:
            data = json.load(open(path))
            rows += data["rows"]
            cfg = data["config"]
    else:
        t = time.perf_counter()
        jobs = [(v, s, cfg) for v in a.variants for s in a.seeds]
        rows = [r for rr in D.parallel_map(one, jobs, a.workers) for r in rr]
        cfg["wall_s"] = time.perf_counter() - t
        cfg["loadavg"] = os.getloadavg()
        if a.json:
            json.dump({"rows": rows, "config": cfg}, open(a.json, "w"), indent=1)
    if a.add_sweep:
        swept = [r for path in a.add_sweep for r in sweep_rows(path, tuple(THESIS))]
        rows = swept + rows
    text = table(rows, cfg)
    print(text)
    if a.write:
        replace_doc_block(
            os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "docs", "diagnostics.md"),
            "ch2_sliding_gap",
            text,
        )


if __name__ == "__main__":
    main()
