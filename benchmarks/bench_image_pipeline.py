"""The CT image pipeline of examples/image_pipeline.py over several seeds: grains recovered and
descriptor errors against the true grains (mean +- std over seeds, and the worst grain).

    python benchmarks/bench_image_pipeline.py [--seeds 5] [--dim 2] [--smoke]

Per seed: the counts (scanned, recovered, true grains matched by exactly one label) and, over the
matched grains, the mean absolute error of the equivalent diameter (relative), sphericity,
aspect ratio and roundness; the worst grain's errors in pixels of the scan (error times r_in / g,
relative errors times S or AR) are what the tolerances of tests/examples/test_image_pipeline.py bound.
"""

from __future__ import annotations

import argparse
import os
import sys
import time

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "examples"))
import image_pipeline as E  # noqa: E402


def pixel_errors(res):
    """Per matched grain (D, S, AR, R) errors in pixels: |dD/D| r_in/g, |dS|/S r_in/g, |dAR|/AR r_in/g,
    |dR| r_in/g (a corner radius error in pixels)."""
    h = res["pixel"]
    out = []
    for g, t in res["pairs"]:
        k = g.inscribed_radius / h
        out.append(
            (
                abs(g.equivalent_diameter / t.equivalent_diameter - 1) * k,
                abs(g.sphericity - t.sphericity) / t.sphericity * k,
                abs(g.aspect_ratio - t.aspect_ratio) / t.aspect_ratio * k,
                abs(g.roundness - t.roundness) * k,
            )
        )
    return np.array(out)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--seeds", type=int, default=5)
    ap.add_argument("--dim", type=int, default=2)
    ap.add_argument("--smoke", action="store_true")
    a = ap.parse_args(argv)
    t0 = time.perf_counter()
    rows, worst = [], []
    for seed in range(a.seeds):
        cfg = E.setup(smoke=a.smoke, dim=a.dim, seed=seed)
        cfg["n_clones"] = 4  # the clones are not what this measures
        res = E.run(cfg)
        m = [x for x in res["matched"] if x >= 0]
        one = sum(1 for k in set(m) if m.count(k) == 1)
        e = res["errors"]
        rows.append(
            [res["n_scanned"], res["n_recovered"], one]
            + [float(e[k].mean()) for k in ("equivalent_diameter", "sphericity", "aspect_ratio", "roundness")]
            + [abs(res["mean_roundness"][1] - res["mean_roundness"][0]), res["mean_r_in_px"]]
        )
        px = pixel_errors(res)
        worst.append(px.max(axis=0))
        print(
            f"seed {seed}: scanned {rows[-1][0]}, recovered {rows[-1][1]}, matched one-to-one {one}; "
            "mean |err| "
            f"D {rows[-1][3]:.4f} S {rows[-1][4]:.4f} AR {rows[-1][5]:.4f} R {rows[-1][6]:.4f}; "
            f"|mean R error| {rows[-1][7]:.4f}; worst grain in px: D {px[:, 0].max():.2f} "
            f"S {px[:, 1].max():.2f} AR {px[:, 2].max():.2f} R {px[:, 3].max():.2f}; "
            f"mean r_in {rows[-1][8]:.1f} px",
            flush=True,
        )
    r = np.array(rows)
    w = np.array(worst)
    names = [
        "scanned",
        "recovered",
        "matched one-to-one",
        "mean |dD/D|",
        "mean |dS|",
        "mean |dAR|",
        "mean |dR|",
        "|mean R error|",
        "mean r_in [px]",
    ]
    print(f"\n{a.dim}D, {'smoke' if a.smoke else 'full'} size, {a.seeds} seeds (mean +- std):")
    for k, n in enumerate(names):
        print(f"  {n:22s} {r[:, k].mean():.4f} +- {r[:, k].std(ddof=1):.4f}")
    for k, n in enumerate(("D", "S", "AR", "R")):
        print(
            f"  worst grain {n} [px]     {w[:, k].mean():.2f} +- {w[:, k].std(ddof=1):.2f} "
            f"(max {w[:, k].max():.2f})"
        )
    print(f"{time.perf_counter() - t0:.0f} s")


if __name__ == "__main__":
    main()
