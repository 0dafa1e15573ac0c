"""Seed scatter of the Chapter 3 / Chapter 4 examples at their smoke sizes: where the test bounds
of tests/examples/test_ch3_morphology_study.py come from (``ch3-json``), and those that
tests/examples/test_rve_clones_3d.py still lacks (``clones3d``: written for it, but its seed 0
did not finish in 24 minutes on the loaded machine, so its 15-60 degree range is unchanged).

A test of a smoke run asserts the run's number within a band; the band is the smoke size's own
seed scatter (mean +- k standard deviations over seeds 0 .. N-1), not a range picked by eye. This
script runs the smoke size at each seed and prints, per example, the numbers the tests assert:

- ``ch3``: examples/ch3_morphology_study.py at its smoke size (the least and the most regular
  shape, 2 pressures, 80 grains) at packing seeds 0 .. N-1 (one run with ``seeds=range(N)``: each
  seed is its own sample of each shape): per seed phi_cs_drop, Phi_cs and e_cs at p = 100 of
  both shapes, and their difference;
- ``clones3d``: examples/rve_clones_3d.py at its smoke size (24 grains, 3 % axial strain) with
  ``seed`` = 0 .. N-1 (parents, clones and packing all change with it): per seed phi_peak, the
  friction angle after the first increment, the lateral-stress error.

- ``ch3-json``: the ch3 smoke numbers of each seed read from a saved full run that contains the
  smoke's configuration (no new run; see :func:`ch3_from_json`).

Run: ``python benchmarks/smoke_seed_scatter.py ch3 --seeds 6``, ``... ch3-json --json
RUN/ch3_morphology_study.json`` or ``... clones3d --seeds 4``.
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile

import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, os.path.join(ROOT, "tests", "examples"))
from example_runs import load_example  # noqa: E402


def _stats(name, v):
    v = np.asarray(v, float)
    sd = float(v.std(ddof=1)) if len(v) > 1 else float("nan")
    print(
        f"{name}: mean {v.mean():.4g}, sd {sd:.3g}, min {v.min():.4g}, max {v.max():.4g} "
        f"({len(v)} seeds: {', '.join(f'{x:.4g}' for x in v)})"
    )


def ch3(n_seeds: int):
    mod = load_example("ch3_morphology_study")
    out = mod.run(mod.setup(smoke=True, seeds=range(n_seeds)))
    least, most = out["rows"][0]["per_seed"], out["rows"][-1]["per_seed"]
    print(f"ch3_morphology_study smoke, seeds 0..{n_seeds - 1}; {out['seconds']['total']:.0f} s")
    _stats("phi_cs_drop [deg]", out["number_each_seed"])
    _stats("Phi_cs least regular [deg]", [o["Phi_cs"] for o in least])
    _stats("Phi_cs disc [deg]", [o["Phi_cs"] for o in most])
    _stats("e_100 least regular", [o["e_100"] for o in least])
    _stats("e_100 disc", [o["e_100"] for o in most])
    _stats("e_100 least regular - disc", [a["e_100"] - b["e_100"] for a, b in zip(least, most)])
    _stats("lambda least regular", [o["lambda"] for o in least])
    _stats("lambda disc", [o["lambda"] for o in most])
    f, t = out["cs_found"]
    print(f"critical-state window found in {f} of {t} tests")


def ch3_from_json(path: str):
    """The smoke-size numbers of seeds 0 .. N-1 read from a saved full run of
    ch3_morphology_study whose configuration contains the smoke's (80 grains, 20 % axial strain in
    20 increments, inertial number 4e-3, the pressures 50 and 200 among its pressures): each test
    starts from the sample's restored p_ref state, so the smoke's tests are these tests (checked:
    seeds 0 and 1 of shape 0 at p = 50 give the smoke's numbers to the last digit)."""
    import json
    import math

    from rve import diagnostics as D

    mod = load_example("ch3_morphology_study")
    smoke = mod.setup(smoke=True)
    with open(path) as f:
        out = json.load(f)
    c = out["config"]
    for key in ("n", "axial_strain", "increments", "inertial_number", "mu", "stiffness_ratio", "p_ref"):
        assert c[key] == smoke[key], (key, c[key], smoke[key])
    press = [float(p) for p in c["pressures"]]
    idx = [press.index(p) for p in smoke["pressures"]]
    rows = {(r["S_target"], r["R_target"]): r for r in out["rows"]}
    least, most = (rows[tuple(sh)]["per_seed"] for sh in smoke["shapes"])

    def smoke_numbers(o):
        pcs = np.asarray(o["p_cs"])[idx]
        ecs = np.asarray(o["e_cs"])[idx]
        fit = D.fit_csl(pcs, ecs, mod.THESIS_P_REF)
        e100 = fit["Gamma"] - fit["lambda"] * math.log10(mod.P_REF / mod.THESIS_P_REF)
        return float(np.mean(np.asarray(o["phi_cs_each"])[idx])), e100

    a = [smoke_numbers(o) for o in least]
    b = [smoke_numbers(o) for o in most]
    print(f"ch3_morphology_study smoke numbers from {path}, seeds {[o['seed'] for o in least]}")
    _stats("phi_cs_drop [deg]", [x[0] - y[0] for x, y in zip(a, b)])
    _stats("Phi_cs least regular [deg]", [x[0] for x in a])
    _stats("Phi_cs disc [deg]", [y[0] for y in b])
    _stats("e_100 least regular", [x[1] for x in a])
    _stats("e_100 disc", [y[1] for y in b])
    _stats("e_100 least regular - disc", [x[1] - y[1] for x, y in zip(a, b)])


def clones3d(n_seeds: int):
    mod = load_example("rve_clones_3d")
    peak, first, lat, secs = [], [], [], []
    for s in range(n_seeds):
        with tempfile.TemporaryDirectory() as d:
            cfg = {**mod.setup(smoke=True, out_dir=d), "seed": s}
            out = mod.run(cfg)
        fa = out["shear"]["friction_angle"]
        peak.append(out["phi_peak"])
        first.append(fa[1])
        lat.append(out["lateral_stress_error"])
        secs.append(out["seconds"]["total"])
        print(
            f"  seed {s}: phi_peak {out['phi_peak']:.2f}, friction angle per increment "
            f"{np.round(fa, 2).tolist()}, lateral stress error {out['lateral_stress_error']:.4f}, "
            f"{secs[-1]:.0f} s",
            flush=True,
        )
    print(f"rve_clones_3d smoke, seeds 0..{n_seeds - 1}")
    _stats("phi_peak [deg]", peak)
    _stats("friction angle after the first increment [deg]", first)
    _stats("lateral stress error", lat)


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("which", choices=("ch3", "ch3-json", "clones3d"))
    ap.add_argument("--seeds", type=int, default=6)
    ap.add_argument("--json", help="ch3-json: a full run's ch3_morphology_study.json")
    a = ap.parse_args()
    if a.which == "ch3-json":
        ch3_from_json(a.json)
    else:
        (ch3 if a.which == "ch3" else clones3d)(a.seeds)
