"""The bare level-set lookup (phi and grad phi at a point, thesis Eq. B.1-B.2) against plain C.

Goal P2 of issue 14: the 3D lookup at least as fast as plain C built with ``-O3 -march=native``.
The C twin is ``benchmarks/lookup_c/lookup.c``: the arithmetic of
:func:`rve.geometry.levelset._bank_interp3` / ``_bank_interp2`` in the same order, in a loop that
sums every output. This script builds it twice with the C compiler on the PATH (``cc``; ``-O3``
and ``-O3 -march=native``), loads both with ctypes and times them beside the numba kernel the
engine uses (numba compiles for the host CPU, i.e. what ``-march=native`` means to gcc) and two
variants of the same kernel:

* ``numba, float32 grid``: the same function on a float32 copy of the grid (half the bytes per
  corner; the arithmetic is still float64, so phi differs from the float64 grid's by the
  rounding of the stored values, ~1e-7 relative);
* ``numba, contract``: the loop compiled with ``fastmath={"contract"}`` (fused multiply-adds,
  which gcc's ``-march=native`` also uses by default: ``-ffp-contract=fast``).

Grid: the ellipsoid 0.5 x 0.4 x 0.35 at 20 cells across (2D: the ellipse 0.5 x 0.35 at 30), in
cache; points: ``--points`` random directions at radius 0.45, i.e. near the surface. Every
variant runs ``--repeats`` times, interleaved, CPU time (``time.process_time``) per call; the
table gives the median and the range in ns per lookup, the ratio to C -O3 -march=native, the
largest difference of the summed outputs from the numba float64 kernel, and the load average.

    python benchmarks/bench_lookup.py                # 3D and 2D, 2e6 points, 7 repeats
    python benchmarks/bench_lookup.py --dims 3 --points 500000 --repeats 3
"""

from __future__ import annotations

import argparse
import ctypes
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numba as nb
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from rve.geometry import analytic as shapes  # noqa: E402
from rve.geometry.levelset import _bank_interp2, _bank_interp3  # noqa: E402

C_SOURCE = Path(__file__).with_name("lookup_c") / "lookup.c"
C_BUILDS = {"C -O3": ["-O3"], "C -O3 -march=native": ["-O3", "-march=native"]}


@nb.njit(cache=True)
def _loop3(phi_flat, nx, ny, nz, ox, oy, oz, g, pts):
    acc = 0.0
    for n in range(pts.shape[0]):
        v, gx, gy, gz = _bank_interp3(phi_flat, 0, nx, ny, nz, ox, oy, oz, g, pts[n, 0], pts[n, 1], pts[n, 2])
        acc += v + gx + gy + gz
    return acc


@nb.njit(cache=True)
def _loop2(phi_flat, nx, ny, ox, oy, g, pts):
    acc = 0.0
    for n in range(pts.shape[0]):
        v, gx, gy = _bank_interp2(phi_flat, 0, nx, ny, ox, oy, g, pts[n, 0], pts[n, 1])
        acc += v + gx + gy
    return acc


# the same loops with fused multiply-adds allowed (not cached: one function, two sets of flags)
_loop3_contract = nb.njit(fastmath={"contract"})(_loop3.py_func)
_loop2_contract = nb.njit(fastmath={"contract"})(_loop2.py_func)


def build_c(workdir: Path) -> dict:
    """The C twin built with each flag set; {} when no C compiler is on the PATH."""
    cc = shutil.which("cc") or shutil.which("gcc")
    if cc is None:
        return {}
    out = {}
    for name, flags in C_BUILDS.items():
        so = workdir / (name.replace(" ", "_").replace("=", "").replace("-", "") + ".so")
        subprocess.run([cc, *flags, "-shared", "-fPIC", "-o", str(so), str(C_SOURCE)], check=True)
        lib = ctypes.CDLL(str(so))
        i64, dbl, ptr = ctypes.c_int64, ctypes.c_double, ctypes.c_void_p
        lib.lookup_loop3.restype = dbl
        lib.lookup_loop3.argtypes = [ptr, i64, i64, i64, dbl, dbl, dbl, dbl, ptr, i64]
        lib.lookup_loop2.restype = dbl
        lib.lookup_loop2.argtypes = [ptr, i64, i64, dbl, dbl, dbl, ptr, i64]
        out[name] = lib
    return out


def scene(dim: int, n: int):
    ls = (
        shapes.ellipse(0.5, 0.35, cells_across=30)
        if dim == 2
        else shapes.ellipsoid(0.5, 0.4, 0.35, cells_across=20)
    )
    rng = np.random.default_rng(0)
    d = rng.normal(size=(n, dim))
    pts = np.ascontiguousarray(0.45 * d / np.linalg.norm(d, axis=1)[:, None])
    return ls, np.ascontiguousarray(ls.phi, dtype=np.float64).reshape(-1), pts


def variants(dim: int, ls, flat, pts, clibs: dict) -> dict:
    """name -> a call returning the summed outputs over every point."""
    o, g, shape = ls.origin, float(ls.spacing), ls.shape
    flat32 = flat.astype(np.float32)
    if dim == 3:
        grid = (shape[0], shape[1], shape[2], o[0], o[1], o[2], g)
        calls = {
            "numba (the engine's kernel)": lambda: _loop3(flat, *grid, pts),
            "numba, float32 grid": lambda: _loop3(flat32, *grid, pts),
            "numba, contract": lambda: _loop3_contract(flat, *grid, pts),
        }
        for name, lib in clibs.items():
            calls[name] = lambda lib=lib: lib.lookup_loop3(flat.ctypes.data, *grid, pts.ctypes.data, len(pts))
    else:
        grid = (shape[0], shape[1], o[0], o[1], g)
        calls = {
            "numba (the engine's kernel)": lambda: _loop2(flat, *grid, pts),
            "numba, float32 grid": lambda: _loop2(flat32, *grid, pts),
            "numba, contract": lambda: _loop2_contract(flat, *grid, pts),
        }
        for name, lib in clibs.items():
            calls[name] = lambda lib=lib: lib.lookup_loop2(flat.ctypes.data, *grid, pts.ctypes.data, len(pts))
    return calls


def measure(dim: int, n: int, repeats: int, clibs: dict) -> tuple[list, list]:
    ls, flat, pts = scene(dim, n)
    calls = variants(dim, ls, flat, pts, clibs)
    for call in calls.values():  # compile and warm the caches
        call()
    times = {k: [] for k in calls}
    sums = {}
    loads = []
    for _ in range(repeats):
        loads.append(os.getloadavg()[0])
        for name, call in calls.items():
            t0 = time.process_time()
            sums[name] = call()
            times[name].append(time.process_time() - t0)
    ref = sums["numba (the engine's kernel)"]
    native = "C -O3 -march=native"
    rows = []
    for name, ts in times.items():
        ns = 1e9 * np.asarray(ts) / n
        rows.append(
            {
                "dim": dim,
                "variant": name,
                "median": float(np.median(ns)),
                "lo": float(ns.min()),
                "hi": float(ns.max()),
                "sum_diff": abs(sums[name] - ref) / abs(ref),
            }
        )
    if native in times:
        nat = np.median(times[native])
        for r, ts in zip(rows, times.values()):
            r["ratio"] = float(np.median(ts) / nat)
    return rows, loads


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--dims", type=int, nargs="+", default=[3, 2], choices=[2, 3])
    ap.add_argument("--points", type=int, default=2_000_000)
    ap.add_argument("--repeats", type=int, default=7)
    a = ap.parse_args(argv)
    if a.points < 1000 or a.repeats < 1:
        ap.error(f"--points = {a.points}, --repeats = {a.repeats}; allowed: points >= 1000, repeats >= 1")
    with tempfile.TemporaryDirectory() as tmp:
        clibs = build_c(Path(tmp))
        from machine import cpu_name

        cpu = cpu_name()
        print(
            f"Machine: {cpu}, {os.cpu_count()} cores; numba {nb.__version__}; "
            f"C: {shutil.which('cc') or 'none (numba alone)'}; {a.points} points, {a.repeats} interleaved "
            "repeats, CPU time per call\n"
        )
        print(
            "| dim | variant | ns / lookup, median (range) | / C -O3 -march=native | rel. diff of the sum "
            "| load |"
        )
        print("|---:|---|---:|---:|---:|---:|")
        for dim in a.dims:
            rows, loads = measure(dim, a.points, a.repeats, clibs)
            load = f"{min(loads):.1f}-{max(loads):.1f}"
            for r in rows:
                ratio = f"{r['ratio']:.2f}" if "ratio" in r else "-"
                print(
                    f"| {dim} | {r['variant']} | {r['median']:.1f} ({r['lo']:.1f}-{r['hi']:.1f}) | {ratio} | "
                    f"{r['sum_diff']:.1e} | {load} |"
                )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
