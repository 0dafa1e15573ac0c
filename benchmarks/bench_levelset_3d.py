"""3D level-set grains in a consolidated periodic packing: grain-steps per second on one core.

Goal P3 of issue 14: grains of about 500 surface nodes at >= 1.5e5 grain-steps/s on one core in a
consolidated periodic packing (the first benchmark measured 5.3e4 at 936 nodes on a lattice,
``benchmarks/bench_engine.py``; the published LS-DEM code of Tan & Sitar runs about 190 grain-steps/s
per core on 42 k real grains).

The scene: ``--grains`` ellipsoids 1 : 0.8 : 0.65 of 0.8-1.2 mm (uniform sizes, random
orientations), the volumetric level-set law with k_n = k_t = 4000 p / d = 4e11 N/m^3 (the force is
k_n times the overlap volume; examples/rve_clones_3d.py's rule), mu = 0.5, local damping 0.3,
dt = 0.2 of the critical step, consolidated isotropically to 100 kPa by the cell's servo
(``rve.scene.builder.build_cell``; the node spacing is chosen so that a grain carries about
``--nodes`` surface nodes). Then the
consolidated cell is sheared under strain control (axial compression 1e-4 per increment,
``--steps`` steps per increment, ``--repeats`` increments), and the CPU time of each increment
(``time.process_time``) gives grain-steps/s. The table prints the nodes per grain, the
coordination, the median and range over the increments, and the load average.

    python benchmarks/bench_levelset_3d.py                        # 64 grains, ~500 nodes
    python benchmarks/bench_levelset_3d.py --grains 32 --repeats 3
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

os.environ.setdefault("NUMBA_NUM_THREADS", "1")  # one core, as the goal says (set before numba starts)

import numpy as np  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

GOAL = 1.5e5  # grain-steps per second per core (issue 14, P3)


def spec(n: int, spacing_fraction: float, seed: int):
    from rve.scene.spec import read_rve_spec

    data = {
        "grains": {
            "n": n,
            "density": 2650.0,
            "sizes": {"kind": "uniform", "low": 0.8e-3, "high": 1.2e-3},
            "templates": [
                {
                    "shape": "ellipsoid",
                    "a": 1.0,
                    "b": 0.8,
                    "c": 0.65,
                    "cells_across": 32,
                    "node_spacing_fraction": spacing_fraction,
                }
            ],
        },
        "contact": {"law": "volumetric", "kn": 4.0e11, "kt": 4.0e11, "mu": 0.5, "restitution": 0.5},
        "engine": {"dt_safety": 0.2, "local_damping": 0.3},
        "packing": {"pressure": 100.0e3, "compaction_mu": 0.1, "initial_solid_fraction": 0.15},
        "cell": {"steps_per_increment": 100},
    }
    return read_rve_spec(data, 3, seed=seed)


def node_count(spacing_fraction: float) -> int:
    from rve.scene.builder import build_bank

    return int(build_bank(spec(2, spacing_fraction, 0)).node_count.max())


def spacing_for(nodes: int) -> tuple[float, int]:
    """The node spacing fraction giving about ``nodes`` nodes (nodes ~ 1 / fraction^2)."""
    f = 0.08
    n = node_count(f)
    for _ in range(4):
        f *= float(np.sqrt(n / nodes))
        n = node_count(f)
    return f, n


def run(a) -> dict:
    from rve.scene.builder import build_cell

    frac, nodes = spacing_for(a.nodes)
    t0 = time.process_time()
    cell, summary = build_cell(spec(a.grains, frac, a.seed))
    consolidation = time.process_time() - t0
    de = np.zeros(6)
    de[2] = -1e-4
    rates = []
    loads = []
    coord = []
    cell.deform(de, steps=20)  # compile the shear path
    for _ in range(a.repeats):
        loads.append(os.getloadavg()[0])
        t = time.process_time()
        r = cell.deform(de, steps=a.steps)
        dt = time.process_time() - t
        rates.append(cell.sim.state.n * a.steps / dt)
        coord.append(r.diagnostics.get("coordination", np.nan))
    return {
        "grains": cell.sim.state.n,
        "nodes": nodes,
        "fraction": frac,
        "p": summary.get("p", np.nan),
        "consolidation_s": consolidation,
        "rates": np.array(rates),
        "coordination": float(np.nanmean(coord)),
        "loads": loads,
    }


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--grains", type=int, default=64)
    ap.add_argument("--nodes", type=int, default=500)
    ap.add_argument("--steps", type=int, default=200)
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--seed", type=int, default=0)
    a = ap.parse_args(argv)
    for name in ("grains", "nodes", "steps", "repeats"):
        if getattr(a, name) < (8 if name == "grains" else 1):
            ap.error(f"--{name} = {getattr(a, name)}; allowed: an integer >= {8 if name == 'grains' else 1}")
    r = run(a)
    from machine import cpu_name

    cpu = cpu_name()
    rates = r["rates"]
    print(
        f"Machine: {cpu}, {os.cpu_count()} cores; one numba thread; seed {a.seed}; consolidated to "
        f"p = {r['p']:.4g} Pa in {r['consolidation_s']:.0f} CPU s; {a.repeats} increments of {a.steps} "
        "steps, CPU time\n"
    )
    print("| grains | nodes / grain | coordination | grain-steps/s, median (range) | goal P3 | load |")
    print("|---:|---:|---:|---:|---:|---:|")
    print(
        f"| {r['grains']} | {r['nodes']} | {r['coordination']:.2f} | {np.median(rates):.3g} "
        f"({rates.min():.3g}-{rates.max():.3g}) | {GOAL:.3g} ({np.median(rates) / GOAL:.2f} of it) | "
        f"{min(r['loads']):.1f}-{max(r['loads']):.1f} |"
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
