"""Engine throughput: particle-steps per second and level-set node checks per second.

Periodic lattices squeezed so that every grain touches its lattice neighbours (coordination about
4 in 2D and 6 in 3D, overlaps about 1 %; friction 0.5; linear law for discs/spheres, volumetric law
for level-set grains), whose grains move with small prescribed random velocities so that the contact
network stays put while every step does the full work (neighbour list, contacts, history,
integration) of 2D discs, 2D level-set grains (ellipses 1 : 0.7, aligned), 3D spheres and 3D
level-set grains (ellipsoids 1 : 0.8 : 0.7, aligned), at ~500, ~1k and ~10k grains. One core unless
--threads is given (NUMBA_NUM_THREADS must be set before numba starts, so this script re-executes
itself with it set).

    python benchmarks/bench_engine.py            # full table (a few minutes)
    python benchmarks/bench_engine.py --quick    # 500 grains only
    python benchmarks/bench_engine.py --control  # the cost of a servo: strain vs mixed control

Prints a markdown table with the machine and settings; docs/performance.md quotes it.
"""

from __future__ import annotations

import argparse
import os
import platform
import subprocess
import sys
import time

if "NUMBA_NUM_THREADS" not in os.environ:
    ap = argparse.ArgumentParser()
    ap.add_argument("--threads", type=int, default=1)
    a, _ = ap.parse_known_args()
    os.environ["NUMBA_NUM_THREADS"] = str(a.threads)
    sys.exit(subprocess.call([sys.executable] + sys.argv, env=os.environ))

import numpy as np  # noqa: E402

sys.path.insert(0, os.path.join(os.path.dirname(__file__), ".."))
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from rve import shapes  # noqa: E402
from rve.boundaries import PeriodicCell  # noqa: E402
from rve.contact import ContactLaw  # noqa: E402
from rve.engine import Simulation, State, disc_bank  # noqa: E402
from rve.template import GrainTemplate, pack_templates  # noqa: E402


def lattice(n, dim, spacing, rng):
    k = int(np.ceil(n ** (1.0 / dim)))
    idx = np.indices((k,) * dim).reshape(dim, -1).T[:n]
    pos = (idx + 0.5) * spacing + rng.normal(scale=0.003 * spacing, size=(len(idx), dim))
    return pos, k * np.broadcast_to(spacing, (dim,))


def case(kind, n, seed=0):
    rng = np.random.default_rng(seed)
    if kind == "disc2d":
        bank, dim, law = disc_bank([0.5]), 2, ContactLaw("linear", kn=1e5, kt=1e5, mu=0.5)
        spacing = 0.99
    elif kind == "sphere3d":
        bank, dim, law = disc_bank([0.5], dim=3), 3, ContactLaw("linear", kn=1e5, kt=1e5, mu=0.5)
        spacing = 0.99
    elif kind == "ls2d":
        tpl = GrainTemplate.from_levelset(
            shapes.ellipse(0.5, 0.35, cells_across=30), max_node_spacing_fraction=0.1
        )
        bank, dim, law = pack_templates([tpl]), 2, ContactLaw("volumetric", kn=1e6, kt=1e6, mu=0.5)
        spacing = 0.99 * np.array([1.0, 0.7])  # aligned ellipses, 1 % overlap along both axes
    else:
        tpl = GrainTemplate.from_levelset(
            shapes.ellipsoid(0.5, 0.4, 0.35, cells_across=20), max_node_spacing_fraction=0.1
        )
        bank, dim, law = pack_templates([tpl]), 3, ContactLaw("volumetric", kn=1e6, kt=1e6, mu=0.5)
        spacing = 0.99 * np.array([1.0, 0.8, 0.7])  # aligned ellipsoids, 1 % overlap along the axes
    pos, side = lattice(n, dim, spacing, rng)
    st = State.create(pos, law=law)
    st.vel[:] = rng.normal(scale=1e-4, size=st.vel.shape)
    # prescribed (slow, random) velocities: the lattice keeps its contact network, so every step
    # does the full contact work at a fixed coordination, and the integrator still runs
    st.dof_free[:] = False
    # default kernel choice: serial fused chunks below 2000 grains, threaded kernels above
    sim = Simulation(bank, st, law, cell=PeriodicCell(np.diag(side)), dt_safety=0.2, max_overlap=1.0)
    return sim, bank


def measure(kind, n, min_seconds=2.0):
    sim, bank = case(kind, n)
    sim.step(2)  # compile / warm up, first Verlet list
    steps, t0 = 0, time.perf_counter()
    checks = 0
    chunk = 1
    while time.perf_counter() - t0 < min_seconds or steps < 3:
        sim.step(chunk)
        checks += sim.node_checks() * chunk  # the network is fixed: every step checks the same nodes
        steps += chunk
        chunk = min(2 * chunk, 64)
    dt = time.perf_counter() - t0
    c = sim.contacts()
    z = 2 * c.n / sim.state.n
    nodes = int(bank.node_count.max()) if not np.all(bank.is_disc) else 0
    return {
        "kind": kind,
        "n": sim.state.n,
        "nodes": nodes,
        "z": z,
        "steps": steps,
        "pps": sim.state.n * steps / dt,
        "checks": checks / dt if checks else 0.0,
        "us_step": 1e6 * dt / steps,
    }


def _cpu() -> str:
    from machine import cpu_name

    return cpu_name()


def control_cost(n, steps=4000, spheres=False, repeats=3):
    """us per DEM step of a drained increment: 2D, the Chapter 2 disc packing (periodic, n discs,
    consolidated to p = 100), a biaxial; ``spheres``, bench_peers' drained triaxial packing of n
    spheres (100 kPa). Pure strain control (one compiled call per increment) against mixed control
    (the lateral stresses servoed every step: in the compiled loop for discs/spheres, its model
    refreshed every 20 steps). Medians of ``repeats`` interleaved runs."""
    if spheres:
        import bench_peers

        cell = bench_peers.femdem_cell(bench_peers.packing(n, 0, bench_peers.default_cache()))
        de = np.zeros(6)
        de[2] = -bench_peers.RATE * bench_peers.DT * steps
        mixed = np.array([-bench_peers.PRESSURE, -bench_peers.PRESSURE] + [np.nan] * 4)
    else:
        from rve.packing import chapter2_recipe

        cell, _ = chapter2_recipe(n=n, mode="periodic", seed=0, pressure=100.0, mu=0.5)
        de = np.array([0.0, -1e-3, 0.0])
        mixed = np.array([-100.0, np.nan, np.nan])
    snap = cell.snapshot()
    out = {"n": n, "kind": "spheres" if spheres else "discs", "load": os.getloadavg()[0]}
    times = {"strain": [], "mixed": []}
    for _ in range(repeats):
        for label, target in (("strain", None), ("mixed", mixed)):
            cell.restore(snap)
            cell.deform(de * 50 / steps, stress_target=target, steps=50)  # warm up
            t0 = time.process_time()
            cell.deform(de, stress_target=target, steps=steps)
            times[label].append(1e6 * (time.process_time() - t0) / steps)
    out.update({k: float(np.median(v)) for k, v in times.items()})
    out["ratios"] = np.array(times["mixed"]) / np.array(times["strain"])
    return out


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--kinds", default="disc2d,ls2d,sphere3d,ls3d")
    ap.add_argument(
        "--control",
        action="store_true",
        help="only the strain- vs mixed-control table (Cell.deform on 64 and 400 discs)",
    )
    a = ap.parse_args()
    if a.control:
        print(
            f"Machine: {_cpu()}, {os.cpu_count()} cores; numba threads: {os.environ['NUMBA_NUM_THREADS']}; "
            f"python {platform.python_version()}; discs: Chapter 2 packing, periodic biaxial, dt = 0.2 "
            "dt_crit, "
            "4000 steps; spheres: bench_peers' drained triaxial, 400 steps; medians of 3 interleaved "
            "runs, CPU time "
            "(process_time)\n"
        )
        print(
            "| grains | kind | strain control, us/step | mixed control, us/step | mixed / strain "
            "(range) | load |"
        )
        print("|---:|---|---:|---:|---:|---:|")
        for n, sph, steps in ((64, False, 4000), (400, False, 4000), (10000, True, 400)):
            r = control_cost(n, steps=steps, spheres=sph)
            q = r["ratios"]
            print(
                f"| {n} | {r['kind']} | {r['strain']:.0f} | {r['mixed']:.0f} | {np.median(q):.2f} "
                f"({q.min():.2f}-{q.max():.2f}) | {r['load']:.1f} |",
                flush=True,
            )
        return
    sizes = [500] if a.quick else [500, 1000, 10000]
    rows = []
    for kind in a.kinds.split(","):
        for n in sizes:
            rows.append(measure(kind, n, min_seconds=1.0 if a.quick else 3.0))
            r = rows[-1]
            print(f"  {r['kind']:9s} n={r['n']:6d} {r['pps'] / 1e6:7.3f} M particle-steps/s", file=sys.stderr)
    print(
        f"\nMachine: {_cpu()}, {os.cpu_count()} cores; numba threads: {os.environ['NUMBA_NUM_THREADS']}; "
        f"python {platform.python_version()}; periodic cell, mu = 0.5, dt = 0.2 dt_crit\n"
    )
    print("| grains | kind | nodes/grain | coordination | M particle-steps/s | us/step | M node checks/s |")
    print("|---:|---|---:|---:|---:|---:|---:|")
    for r in rows:
        print(
            f"| {r['n']} | {r['kind']} | {r['nodes']} | {r['z']:.2f} | {r['pps'] / 1e6:.3f} | "
            f"{r['us_step']:.0f} | {r['checks'] / 1e6:.1f} |"
        )
    print("\nThe bare level-set lookup against plain C: benchmarks/bench_lookup.py")


if __name__ == "__main__":
    main()
