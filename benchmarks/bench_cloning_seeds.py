"""Mutation errors of both cloning methods over several seeds, in 2D or 3D (thesis Ch. 4).

For each seed s: SYNTHETIC parents (:func:`rve.parents.synthetic_parents`, seed s), the DNA on the
method's mesh, clones with seed 1000 + s, and :func:`rve.cloning.mutation_report`. Printed per
method: the mean +- standard deviation over the seeds of the *signed* relative errors
(clone - parent) / parent of the mean and of the standard deviation of each quantity, of C_u and
C_c, and of the radius-field power per degree (:func:`rve.cloning.radius_spectrum`), each
labelled with what the method does to it:

* ``imposed``: sampled per clone and mapped onto the finished clone (PCA v3: D and the
  proportions I/L, S/L, so the aspect ratio), so its error is small by construction;
* ``embryo``: sampled per clone but only for its embryo (the thesis method: the aspect ratio and
  the minimum dimension, each from its own histogram); the development noise and the polishing
  change it afterwards;
* ``matched``: roundness, polished towards sampled targets (both methods; polishing only raises
  roundness, so embryos rounder than their target stay too round);
* ``via D``: C_u and C_c, functions of the diameter distribution (imposed by v3, free otherwise);
* ``free``: not used by the method; the test of what it reproduces.

    python benchmarks/bench_cloning_seeds.py --dim 2 --seeds 5 [--parents 300 --clones 1000 --cells 24]
    python benchmarks/bench_cloning_seeds.py --dim 3 --seeds 4 [--parents 120 --clones 240 --cells 16]
    (--methods thesis pca, --roundness-smoothing S: the corner smoothing of every roundness)
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from rve.cloning import REPORT_QUANTITIES, CloningKnobs, clone, extract_dna, mutation_report
from rve.parents import synthetic_parents

FULL = {2: (300, 1000, 24), 3: (120, 240, 16)}


def role(method: str, model: str | None, q: str) -> str:
    if q == "roundness":
        return "matched"
    if method == "thesis":
        return "embryo" if q == "aspect_ratio" else "free"
    if model == "v3":
        if q in ("aspect_ratio", "equivalent_diameter"):
            return "imposed"
        if q in ("cu", "cc"):
            return "via D"
    return "free"


def one(dim, seed, method, n_parents, n_clones, cells, smoothing):
    parents = synthetic_parents(
        n_parents, dim=dim, seed=seed, cells_across=cells, size=1.0, size_cv=0.25, rounding=(0.2, 0.8)
    )
    knobs = CloningKnobs(cells_across=cells, roundness_smoothing=smoothing)
    dna = extract_dna(parents, mesh=knobs.mesh_for(dim, method), smoothing=smoothing)
    t0 = time.perf_counter()
    cs = clone(dna, n_clones, method=method, knobs=knobs, seed=1000 + seed)
    rep = mutation_report(dna, cs)
    out = {}
    for q in REPORT_QUANTITIES:
        r = rep.rows[q]
        out[q + ".mean"] = (r["clone_mean"] - r["parent_mean"]) / r["parent_mean"]
        out[q + ".std"] = (r["clone_std"] - r["parent_std"]) / r["parent_std"]
    gp, gc = rep.gradation["parents"], rep.gradation["clones"]
    out["cu"] = (gc[3] - gp[3]) / gp[3]
    out["cc"] = (gc[4] - gp[4]) / gp[4]
    sp, sc = rep.spectrum["parents"], rep.spectrum["clones"]
    for k in range(len(sp)):
        out[f"power.{k + 1}"] = (sc[k] - sp[k]) / sp[k]
    reach = cs.embryo_roundness < cs.target_roundness
    out["embryos rounder than target"] = float(np.mean(~reach))
    return out, time.perf_counter() - t0, knobs.pca_model_for(dim) if method == "pca" else None


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--dim", type=int, default=2)
    ap.add_argument("--seeds", type=int, default=5)
    ap.add_argument("--parents", type=int, default=None)
    ap.add_argument("--clones", type=int, default=None)
    ap.add_argument("--cells", type=int, default=None)
    ap.add_argument("--methods", nargs="+", default=["thesis", "pca"])
    ap.add_argument("--roundness-smoothing", type=float, default=None)
    a = ap.parse_args(argv)
    n_p, n_c, cells = FULL[a.dim]
    n_p = a.parents or n_p
    n_c = a.clones or n_c
    cells = a.cells or cells
    print(
        f"{a.dim}D, {n_p} parents, {n_c} clones, {cells} cells, {a.seeds} seeds, roundness smoothing "
        f"{a.roundness_smoothing if a.roundness_smoothing is not None else 'default'}",
        flush=True,
    )
    for method in a.methods:
        rows, secs = [], []
        model = None
        for seed in range(a.seeds):
            r, t, model = one(a.dim, seed, method, n_p, n_c, cells, a.roundness_smoothing)
            rows.append(r)
            secs.append(t)
            print(
                f"  {method} seed {seed}: {t:.0f} s; "
                + ", ".join(f"{k} {100 * v:+.2f}%" for k, v in r.items() if not k.startswith("power")),
                flush=True,
            )
        keys = list(rows[0])
        print(
            f"\n{a.dim}D, method {method!r}"
            + (f" (model {model})" if model else "")
            + f": signed relative error, % (mean +- std over {a.seeds} seeds)"
        )
        print("| quantity | role | mean error | std error |")
        print("|---|---|---|---|")
        for q in REPORT_QUANTITIES:
            m = np.array([x[q + ".mean"] for x in rows]) * 100
            s = np.array([x[q + ".std"] for x in rows]) * 100
            print(
                f"| {q} | {role(method, model, q)} | {m.mean():+.2f} +- {m.std(ddof=1):.2f} | "
                f"{s.mean():+.2f} +- {s.std(ddof=1):.2f} |"
            )
        for q in ("cu", "cc"):
            v = np.array([x[q] for x in rows]) * 100
            print(
                f"| {q.upper()[0]}_{q[1]} | {role(method, model, q)} | {v.mean():+.2f} +- "
                f"{v.std(ddof=1):.2f} | |"
            )
        pk = [k for k in keys if k.startswith("power.")]
        power = [np.array([x[k] for x in rows]) * 100 for k in pk]
        print(
            "| radius power, degree "
            + " / ".join(k.split(".")[1] for k in pk)
            + " | free | "
            + " / ".join(f"{v.mean():+.0f}+-{v.std(ddof=1):.0f}" for v in power)
            + " | |"
        )
        e = np.array([x["embryos rounder than target"] for x in rows]) * 100
        print(
            f"embryos rounder than their target: {e.mean():.0f} +- {e.std(ddof=1):.0f} %; "
            f"{np.mean(secs):.0f} +- {np.std(secs, ddof=1):.0f} s per seed (clone + report)\n",
            flush=True,
        )


if __name__ == "__main__":
    main()
