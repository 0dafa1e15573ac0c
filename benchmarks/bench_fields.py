"""Cost of the crash-safe field output against one XDMF file kept open (the old writer).

Writes the same fields (P1 displacement, DG0 stress and strain, three scalars) for N steps of a
rectangle mesh, with (a) one ``XDMFFile`` open for the whole run (not readable after a kill) and
(b) ``femdem.io.fields.FieldWriter`` (one HDF5 file per step, closed, plus the atomic index).
Prints seconds per step and bytes per step of each; the machine may be shared, so compare the
ratio from one run rather than the absolute numbers.

    python benchmarks/bench_fields.py [--cells 64] [--steps 20]
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--cells", type=int, default=64)
    ap.add_argument("--steps", type=int, default=20)
    a = ap.parse_args(argv)
    import numpy as np

    from femdem._fenics import MPI, fem, io, mesh
    from femdem.io.fields import FieldWriter

    msh = mesh.create_rectangle(MPI.COMM_WORLD, [np.zeros(2), np.ones(2)], [a.cells, a.cells])
    V = fem.functionspace(msh, ("Lagrange", 1, (2,)))
    u = fem.Function(V, name="displacement")
    n = msh.topology.index_map(2).size_local
    stress = np.random.default_rng(0).normal(size=(n, 3))
    diags = {k: np.ones(n) for k in ("a", "b", "c")}
    with tempfile.TemporaryDirectory() as tmp:
        w = FieldWriter(os.path.join(tmp, "new"), u)
        t0 = time.perf_counter()
        for k in range(a.steps):
            w.write(k, k / a.steps, stress, stress, diags)
        t_new = (time.perf_counter() - t0) / a.steps
        size_new = sum(
            os.path.getsize(os.path.join(r, f)) for r, _, fs in os.walk(os.path.join(tmp, "new")) for f in fs
        )
        T = fem.functionspace(msh, ("DG", 0, (2, 2)))
        S = fem.functionspace(msh, ("DG", 0))
        fs = [fem.Function(T, name="stress"), fem.Function(T, name="strain")] + [
            fem.Function(S, name=k) for k in diags
        ]
        t0 = time.perf_counter()
        with io.XDMFFile(msh.comm, os.path.join(tmp, "old.xdmf"), "w") as f:
            f.write_mesh(msh)
            for k in range(a.steps):
                f.write_function(u, k / a.steps)
                for g in fs:
                    f.write_function(g, k / a.steps)
        t_old = (time.perf_counter() - t0) / a.steps
        size_old = os.path.getsize(os.path.join(tmp, "old.h5")) + os.path.getsize(
            os.path.join(tmp, "old.xdmf")
        )
    if msh.comm.rank == 0:
        print(f"{2 * a.cells**2} triangles, {a.steps} steps, {msh.comm.size} rank(s)")
        print(
            f"one open XDMF file:        {1e3 * t_old:8.2f} ms/step  {size_old / a.steps / 1e3:8.1f} kB/step"
        )
        print(
            f"file per step + index:     {1e3 * t_new:8.2f} ms/step  {size_new / a.steps / 1e3:8.1f} kB/step"
        )
        print(f"ratio (new / old):         {t_new / t_old:8.2f}        {size_new / size_old:8.2f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
