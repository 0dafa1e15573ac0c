"""Seed scatter of the RVE examples' smoke numbers: the bounds the tests derive from it.

    python tools/seed_scatter.py [--seeds 0-7] [--examples rve_biaxial_2d,rve_triaxial_3d,rve_clones_3d]
    python tools/seed_scatter.py --seeds 0-7 --json tests/examples/seed_scatter.json
    python tools/seed_scatter.py --examples rve_clones_3d --from-log RUN.log --json FILE

Runs each example at its smoke size (``setup(smoke=True)``) once per seed and prints, per example,
the peak friction angle (``phi_peak`` in rve_clones_3d) and the servo's largest lateral stress
error: every seed's value, their mean, sample standard deviation (ddof = 1) and the seed count; a
seed whose run stops is printed as FAILED and left out of the statistics. ``--json`` merges the
per-seed results into a file (seeds run at different times add up) and prints the statistics of
all it holds; ``--from-log`` takes them from the lines an earlier run printed instead of running.

tests/examples/test_rve_scene_examples.py and test_rve_clones_3d.py read tests/examples/
seed_scatter.json (``example_runs.seed_scatter``) and bound seed 0's peak by mean +- 3.5 sd and its
lateral error by mean + 3.5 sd (a seed outside that band would be a 1-in-2000 draw of a normal
scatter: a changed response, not a seed). In rve_clones_3d the seed draws the parents, the clones
(seed + 1) and the packing. cloning_synthetic (``NUMBER_ONLY``) records its documented number over
the parents' seed; test_cloning_synthetic.py reads it. docs/testing.md lists the runs.
"""

from __future__ import annotations

import argparse
import json
import os
import re
import sys
import tempfile
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, os.path.join(ROOT, "tests"))  # tests/example_runs.py
sys.path.insert(0, ROOT)


def seeds_of(text: str) -> list[int]:
    out = []
    for part in text.split(","):
        lo, _, hi = part.partition("-")
        out += list(range(int(lo), int(hi or lo) + 1))
    return out


#: examples whose documented number alone is scattered (no peak, no servo): cloning_synthetic's
#: aspect_ratio_mean_error_pca over the parents' seed
NUMBER_ONLY = ("cloning_synthetic",)

LINE = re.compile(r"^(\S+) seed (\d+): (?:peak (\S+) deg, lateral error (\S+)|FAILED (.*?))(?: \(\d+ s\))?$")


def statistics(name: str, runs: dict) -> dict:
    """mean, sample sd (ddof = 1) and count of the peak and the lateral error over the seeds that
    ran, and the seeds that failed, from ``{seed: {"peak", "lateral"} or {"failed"}}``."""
    import numpy as np

    ok = {int(k): v for k, v in runs.items() if "failed" not in v}
    p = np.array([v["peak"] for v in ok.values()])
    e = np.array([v["lateral"] for v in ok.values()])
    return {
        "peak": (float(p.mean()), float(p.std(ddof=1))),
        "lateral": (float(e.mean()), float(e.std(ddof=1)), float(e.max())),
        "seeds": sorted(ok),
        "failed": sorted(int(k) for k, v in runs.items() if "failed" in v),
    }


def report(name: str, runs: dict) -> None:
    if name in NUMBER_ONLY:
        import numpy as np

        x = np.array([v["number"] for v in runs.values()])
        print(f"{name}: number {x.mean():.5f} +- {x.std(ddof=1):.5f} over {len(x)} seeds {sorted(runs)}")
        return
    st = statistics(name, runs)
    (pm, ps), (em, es, emax) = st["peak"], st["lateral"]
    print(
        f"{name}: peak friction angle {pm:.2f} +- {ps:.2f} deg, lateral error {em:.4f} +- {es:.4f} "
        f"(max {emax:.4f}) over {len(st['seeds'])} seeds {st['seeds']}"
        + (f"; seeds {st['failed']} failed" if st["failed"] else ""),
        flush=True,
    )


def run_seeds(name: str, seeds: list[int]) -> dict:
    from example_runs import load_example

    mod = load_example(name)
    runs = {}
    for s in seeds:
        t0 = time.perf_counter()
        with tempfile.TemporaryDirectory() as d:
            if name in NUMBER_ONLY:  # its parents are drawn in setup(seed=...): the documented number
                out = mod.run(mod.setup(smoke=True, seed=s, out_dir=d))
                runs[s] = {"number": float(out["number"])}
                print(f"{name} seed {s}: number {runs[s]['number']:.5f} ({time.perf_counter() - t0:.0f} s)")
                continue
            cfg = mod.setup(smoke=True, out_dir=d)
            if "rve" in cfg:  # the scene examples: the packing seed
                cfg["rve"]["seed"] = s
            else:  # rve_clones_3d: one seed for parents, clones (seed + 1) and packing
                cfg["seed"] = s
            try:
                out = mod.run(cfg)
            except Exception as e:  # a seed whose run stops is reported, not dropped silently
                runs[s] = {"failed": f"{type(e).__name__}: {e}"}
                print(f"{name} seed {s}: FAILED {runs[s]['failed']}", flush=True)
                continue
        runs[s] = {
            "peak": out.get("peak_friction_angle", out.get("phi_peak")),
            "lateral": out["lateral_stress_error"],
        }
        print(
            f"{name} seed {s}: peak {runs[s]['peak']:.3f} deg, lateral error {runs[s]['lateral']:.4f} "
            f"({time.perf_counter() - t0:.0f} s)",
            flush=True,
        )
    return runs


def read_log(path: str) -> dict:
    """{example: {seed: record}} from the per-seed lines an earlier run printed."""
    out: dict = {}
    with open(path) as f:
        for ln in f:
            m = LINE.match(ln.strip())
            if m:
                name, seed, peak, lat, fail = m.groups()
                rec = {"failed": fail} if fail is not None else {"peak": float(peak), "lateral": float(lat)}
                out.setdefault(name, {})[int(seed)] = rec
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--seeds", default="0-7")
    ap.add_argument("--examples", default="rve_biaxial_2d,rve_triaxial_3d,rve_clones_3d")
    ap.add_argument(
        "--json", help="merge the per-seed results into this file; print the statistics of all it holds"
    )
    ap.add_argument(
        "--from-log", help="take the per-seed results from an earlier run's printed output (no run)"
    )
    a = ap.parse_args(argv)
    names = a.examples.split(",")
    if a.from_log:
        new = {k: v for k, v in read_log(a.from_log).items() if k in names}
    else:
        seeds = seeds_of(a.seeds)
        print(f"# load {os.getloadavg()[0]:.1f} at start; seeds {seeds}", flush=True)
        new = {name: run_seeds(name, seeds) for name in names}
    runs = new
    if a.json:
        runs = {}
        if os.path.exists(a.json):
            with open(a.json) as f:
                runs = {k: {int(s): r for s, r in v.items()} for k, v in json.load(f).items()}
        for name, rec in new.items():
            runs.setdefault(name, {}).update(rec)
        with open(a.json, "w") as f:
            json.dump({k: {str(s): v[s] for s in sorted(v)} for k, v in sorted(runs.items())}, f, indent=1)
            f.write("\n")
    for name in names:
        if name in runs:
            report(name, runs[name])
    return 0


if __name__ == "__main__":
    sys.exit(main())
