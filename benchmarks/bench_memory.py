"""Memory of an RVE: bytes per grain of a snapshot and of the live simulation (issue 14, P6).

Two cells: the trade study's reference (benchmarks/bench_tradeoffs.py: 64 level-set grains,
nodes at 0.04 d, 40 cells across, consolidated to p = 100) and a 32-disc Chapter 2 RVE
(rve.packing.chapter2_recipe, p = 100). For each: the snapshot (``Cell.snapshot()``: every array
that defines the future of the run; the template bank is shared and counted apart), the live
simulation (its arrays: state, Verlet list, both history buffers, per-pair outputs) and the shear
history's share of each, after consolidation and after one drained increment.

    python benchmarks/bench_memory.py
"""

from __future__ import annotations

import os
import sys

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))


def nbytes(obj) -> int:
    import dataclasses

    if isinstance(obj, np.ndarray):
        return obj.nbytes
    if isinstance(obj, dict):
        return sum(nbytes(v) for v in obj.values())
    if isinstance(obj, (list, tuple)):
        return sum(nbytes(v) for v in obj)
    if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        return sum(nbytes(getattr(obj, f.name)) for f in dataclasses.fields(obj))
    return 0


def live_bytes(sim) -> dict:
    hist = nbytes(sim._hist) + nbytes(sim._whist)
    # the grain -> pair CSR only where it was built (the general kernels; the lean path does not)
    csr = getattr(sim, "_csr_cache", None)
    other = nbytes(sim.state) + nbytes(sim._pairs) + nbytes(sim._pout) + nbytes(sim._wout) + nbytes(csr)
    other += sum(a.nbytes for a in (sim.force, sim.torque, sim._rot, sim._build_pos, sim.mass, sim.radius))
    return {"total": hist + other, "hist": hist}


def row(name, cell, bank_bytes):
    n = cell.sim.state.n
    snap = cell.snapshot()
    s = nbytes(snap)
    sh = nbytes(snap["sim"]["hist"]) + nbytes(snap["sim"]["whist"])
    live = live_bytes(cell.sim)
    contacts = int((cell.sim._hist[0]["n"] > 0).sum())
    print(
        f"| {name} | {n} | {contacts} | {s / n:.0f} | {100 * sh / s:.0f} % | {live['total'] / n:.0f} | "
        f"{live['total'] / s:.2f} | {bank_bytes / 1e3:.0f} |",
        flush=True,
    )


def main():
    import bench_tradeoffs as bt

    from rve.packing import chapter2_recipe

    print(
        "| cell | grains | pairs in contact | snapshot, B/grain | of it history | live, B/grain "
        "| live / snapshot | bank (shared), kB |"
    )
    print("|---|---:|---:|---:|---:|---:|---:|---:|")
    cell, _ = chapter2_recipe(n=32, mode="periodic", seed=0, pressure=100.0, mu=0.5)
    row("32 discs, consolidated", cell, nbytes(cell.sim.bank))
    cell.deform(np.array([0.0, -1e-3, 0.0]), stress_target=np.array([-100.0, np.nan, np.nan]), steps=200)
    row("32 discs, after a drained increment", cell, nbytes(cell.sim.bank))
    pk = bt.packing(dict(bt.REF), 0, {})
    cell = pk["cell"]
    row("trade-study reference (64 level-set grains), consolidated", cell, nbytes(pk["bank"]))
    cell.deform(np.array([0.0, -1e-3, 0.0]), stress_target=np.array([-bt.P, np.nan, np.nan]), steps=200)
    row("trade-study reference, after a drained increment", cell, nbytes(pk["bank"]))


if __name__ == "__main__":
    main()
