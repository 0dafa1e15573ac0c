"""Seed scatter of the RVE examples' smoke numbers: the bounds the tests derive from it.

    python tools/seed_scatter.py [--seeds 0-7] [--examples rve_biaxial_2d,rve_triaxial_3d,rve_clones_3d]

Runs each example at its smoke size (``setup(smoke=True)``) once per seed and prints, per example,
the peak friction angle (``phi_peak`` in rve_clones_3d) and the servo's largest lateral stress
error: every seed's value, their mean, sample standard deviation (ddof = 1) and the seed count; a
seed whose run stops is printed as FAILED and left out of the statistics.
tests/examples/test_rve_scene_examples.py bounds seed 0's peak by mean +- 3.5 sd of this table and
its lateral error by mean + 3.5 sd (a seed outside that band would be a 1-in-2000 draw of a normal
scatter: a changed response, not a seed); its SCATTER table holds the numbers this prints, and
tests/examples/test_rve_clones_3d.py's SCATTER those of rve_clones_3d (whose seed draws the
parents, the clones (seed + 1) and the packing). docs/testing.md lists the runs.
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, os.path.join(ROOT, "tests", "examples"))
sys.path.insert(0, ROOT)


def seeds_of(text: str) -> list[int]:
    out = []
    for part in text.split(","):
        lo, _, hi = part.partition("-")
        out += list(range(int(lo), int(hi or lo) + 1))
    return out


def main(argv=None) -> int:
    import numpy as np

    from example_runs import load_example

    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--seeds", default="0-7")
    ap.add_argument("--examples", default="rve_biaxial_2d,rve_triaxial_3d,rve_clones_3d")
    a = ap.parse_args(argv)
    seeds = seeds_of(a.seeds)
    print(f"# load {os.getloadavg()[0]:.1f} at start; seeds {seeds}", flush=True)
    for name in a.examples.split(","):
        mod = load_example(name)
        peaks, errs, failed = [], [], []
        for s in seeds:
            t0 = time.perf_counter()
            with tempfile.TemporaryDirectory() as d:
                cfg = mod.setup(smoke=True, out_dir=d)
                if "rve" in cfg:  # the scene examples: the packing seed
                    cfg["rve"]["seed"] = s
                else:  # rve_clones_3d: one seed for parents, clones (seed + 1) and packing
                    cfg["seed"] = s
                try:
                    out = mod.run(cfg)
                except Exception as e:  # a seed whose run stops is reported, not dropped silently
                    failed.append(s)
                    print(f"{name} seed {s}: FAILED {type(e).__name__}: {e}", flush=True)
                    continue
            peaks.append(out.get("peak_friction_angle", out.get("phi_peak")))
            errs.append(out["lateral_stress_error"])
            print(
                f"{name} seed {s}: peak {peaks[-1]:.3f} deg, lateral error {errs[-1]:.4f} "
                f"({time.perf_counter() - t0:.0f} s)",
                flush=True,
            )
        p, e = np.array(peaks), np.array(errs)
        print(
            f"{name}: peak friction angle {p.mean():.2f} +- {p.std(ddof=1):.2f} deg, lateral error "
            f"{e.mean():.4f} +- {e.std(ddof=1):.4f} (max {e.max():.4f}) over {len(peaks)} seeds"
            + (f"; seeds {failed} failed" if failed else ""),
            flush=True,
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
