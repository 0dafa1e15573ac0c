"""What the lean sphere kernel pays per pair beyond the physics (issue 14, P1): variants in isolation.

On the state of ``bench_peers``' drained triaxial after 50 steps, CPU ns per Verlet pair of one
force evaluation (medians of ``--rounds`` interleaved rounds of compiled loops of ~2e6 pair
evaluations each, the state restored between them) of:

* ``lean``: :func:`rve.engine.lean.disc_pairs_3d` as ``chunk_lean`` runs it (no per-pair output);
* ``probe``: a copy of it written here with switches, all off: it must cost what ``lean`` costs;
* ``old dashpot``: the dashpot coefficient from the grains' masses per pair and step (what the
  kernel did before the per-list cache of ``lean.materials``);
* ``old shift``: the image shift h S computed for every pair (before: only for shifted pairs);
* ``old stores``: the history's count and key written for every pair and step (before: only
  when they change);
* ``no twist``: the shear force not turned about the normal (no sin/cos; not the physics: it
  measures what the twist costs);
* ``all three old``: the three together (the kernel before this round);
* ``minimal``: the normal spring alone (distance, normal, k_n delta, the force sums): the floor
  of loads and stores a pair costs;
* the same on the grains renumbered along a Morton curve of the cell (``--morton``: what a
  spatial sort would give the kernel's loads of grain data; it changes the order of every sum).

    python benchmarks/probe_lean.py                  # N = 1000, 10000
    python benchmarks/probe_lean.py --sizes 500 --morton
"""

from __future__ import annotations

import argparse
import os
import sys
import time

for _v in ("NUMBA_NUM_THREADS", "OMP_NUM_THREADS"):
    os.environ.setdefault(_v, "1")

import numba as nb  # noqa: E402
import numpy as np  # noqa: E402

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

import bench_peers as B  # noqa: E402

from rve.engine import laws, lean  # noqa: E402
from rve.engine.laws.common import coulomb, damping, dashpot, shear_force  # noqa: E402


def make(old_damp=False, old_shift=False, old_stores=False, no_twist=False, minimal=False):
    """The lean 3D sphere kernel (OUT_NONE, one shared material) with switches (compile-time)."""

    @nb.njit
    def kern(g, pr, cell, kb, rdisc, mat, bound, hist):
        pos = g.pos
        vel = g.vel
        omg = g.omega
        mass = g.mass
        radius = g.radius
        force = g.force
        torque = g.torque
        pi = pr.i
        pj = pr.j
        ps = pr.shift
        h = cell.h
        L = cell.L_last
        spin0 = 0.5 * (L[2, 1] - L[1, 2])
        spin1 = 0.5 * (L[0, 2] - L[2, 0])
        spin2 = 0.5 * (L[1, 0] - L[0, 1])
        law = kb.law
        zeta = kb.zeta
        dt = kb.dt
        hn = hist.n
        hkey = hist.key
        hft = hist.ft
        const, kn_c, kt_c, mu_c, cdamp = mat
        over = False
        for k in range(force.shape[0]):
            for a in range(3):
                force[k, a] = 0.0
                torque[k, a] = 0.0
        for p in range(pi.shape[0]):
            i = pi[p]
            j = pj[p]
            s0 = ps[p, 0]
            s1 = ps[p, 1]
            s2 = ps[p, 2]
            if old_shift or s0 != 0 or s1 != 0 or s2 != 0:
                xj0 = pos[j, 0] + (h[0, 0] * s0 + h[0, 1] * s1 + h[0, 2] * s2)
                xj1 = pos[j, 1] + (h[1, 0] * s0 + h[1, 1] * s1 + h[1, 2] * s2)
                xj2 = pos[j, 2] + (h[2, 0] * s0 + h[2, 1] * s1 + h[2, 2] * s2)
            else:
                xj0 = pos[j, 0] + 0.0
                xj1 = pos[j, 1] + 0.0
                xj2 = pos[j, 2] + 0.0
            xi0 = pos[i, 0]
            xi1 = pos[i, 1]
            xi2 = pos[i, 2]
            bx = xj0 - xi0
            by = xj1 - xi1
            bz = xj2 - xi2
            ri = rdisc[i]
            rj = rdisc[j]
            dist = np.sqrt(bx * bx + by * by + bz * bz)
            if dist < ri + rj and dist > 0.0:
                nx = bx / dist
                ny = by / dist
                nz = bz / dist
                delta = ri + rj - dist
                if delta > bound * min(radius[i], radius[j]):
                    over = True
                fn, ka = laws.pair_normal(law, kn_c, ri, rj, dist, 3)
                if minimal:
                    force[i, 0] -= fn * nx
                    force[i, 1] -= fn * ny
                    force[i, 2] -= fn * nz
                    force[j, 0] += fn * nx
                    force[j, 1] += fn * ny
                    force[j, 2] += fn * nz
                    continue
                kta = laws.tangential_stiffness(law, kt_c, ka, kn_c)
                c = ri - 0.5 * delta
                px = xi0 + c * nx
                py = xi1 + c * ny
                pz = xi2 + c * nz
                rix = px - xi0
                riy = py - xi1
                riz = pz - xi2
                rjx = px - xj0
                rjy = py - xj1
                rjz = pz - xj2
                wi0 = omg[i, 0] + spin0
                wi1 = omg[i, 1] + spin1
                wi2 = omg[i, 2] + spin2
                wj0 = omg[j, 0] + spin0
                wj1 = omg[j, 1] + spin1
                wj2 = omg[j, 2] + spin2
                vrx = (
                    (vel[j, 0] + wj1 * rjz - wj2 * rjy)
                    - (vel[i, 0] + wi1 * riz - wi2 * riy)
                    + L[0, 0] * bx
                    + L[0, 1] * by
                    + L[0, 2] * bz
                )
                vry = (
                    (vel[j, 1] + wj2 * rjx - wj0 * rjz)
                    - (vel[i, 1] + wi2 * rix - wi0 * riz)
                    + L[1, 0] * bx
                    + L[1, 1] * by
                    + L[1, 2] * bz
                )
                vrz = (
                    (vel[j, 2] + wj0 * rjy - wj1 * rjx)
                    - (vel[i, 2] + wi0 * riy - wi1 * rix)
                    + L[2, 0] * bx
                    + L[2, 1] * by
                    + L[2, 2] * bz
                )
                vn = vrx * nx + vry * ny + vrz * nz
                found = hn[p] > 0 and hkey[p, 0] == 0
                ox = hft[p, 0, 0] if found else 0.0
                oy = hft[p, 0, 1] if found else 0.0
                oz = hft[p, 0, 2] if found else 0.0
                wn = 0.0 if no_twist else 0.5 * ((wi0 + wj0) * nx + (wi1 + wj1) * ny + (wi2 + wj2) * nz)
                ftx, fty, ftz = shear_force(found, ox, oy, oz, nx, ny, nz, vrx, vry, vrz, vn, kta, dt, wn)
                ftx, fty, ftz, sl = coulomb(ftx, fty, ftz, mu_c * fn)
                if old_damp:
                    cn = damping(zeta, mass[i] * mass[j] / (mass[i] + mass[j]), ka)
                else:
                    cn = cdamp[p]
                fnd = dashpot(fn, cn, vn)
                if old_stores or not found:
                    hn[p] = 1
                    hkey[p, 0] = 0
                hft[p, 0, 0] = ftx
                hft[p, 0, 1] = fty
                hft[p, 0, 2] = ftz
                f0 = fnd * nx + ftx
                f1 = fnd * ny + fty
                f2 = fnd * nz + ftz
                force[i, 0] -= f0
                force[i, 1] -= f1
                force[i, 2] -= f2
                torque[i, 0] -= riy * f2 - riz * f1
                torque[i, 1] -= riz * f0 - rix * f2
                torque[i, 2] -= rix * f1 - riy * f0
                force[j, 0] += f0
                force[j, 1] += f1
                force[j, 2] += f2
                torque[j, 0] += rjy * f2 - rjz * f1
                torque[j, 1] += rjz * f0 - rjx * f2
                torque[j, 2] += rjx * f1 - rjy * f0
            elif old_stores or hn[p] != 0:
                hn[p] = 0
        return over

    @nb.njit
    def loop(k, g, pr, c, kb, rd, hist):
        mat = lean.materials(g, pr, kb)
        for _ in range(k):
            kern(g, pr, c, kb, rd, mat, 0.25, hist)

    return loop


@nb.njit
def lean_loop(k, g, pr, c, kb, rd, hist, out):
    mat = lean.materials(g, pr, kb)
    acc = np.zeros((0, 0))
    for _ in range(k):
        lean.disc_pairs_3d(g, pr, c, kb, rd, mat, 0.25, hist, out, lean.OUT_NONE, acc)


VARIANTS = {
    "probe": {},
    "old dashpot": dict(old_damp=True),
    "old shift": dict(old_shift=True),
    "old stores": dict(old_stores=True),
    "no twist": dict(no_twist=True),
    "minimal": dict(minimal=True),
    "all three old": dict(old_damp=True, old_shift=True, old_stores=True),
}


def morton(p: dict) -> dict:
    """Packing p with its grains renumbered along a Morton curve of cells about a diameter wide."""
    side = p["side"]
    nc = np.maximum(1, np.floor(side / (2 * p["radius"].mean()))).astype(np.int64)
    q = np.minimum(np.floor(p["pos"] / side * nc).astype(np.int64), nc - 1)
    key = np.zeros(len(q), np.int64)
    for b in range(20):
        for a in range(3):
            key |= ((q[:, a] >> b) & 1) << (3 * b + a)
    o = np.argsort(key, kind="stable")
    return {"side": side, "pos": p["pos"][o], "radius": p["radius"][o]}


def measure(p: dict, fns: dict, rounds: int) -> dict:
    cell = B.femdem_cell(p)
    target = np.array([-B.PRESSURE, -B.PRESSURE, np.nan, np.nan, np.nan, np.nan])
    de = np.zeros(6)
    de[2] = -B.RATE * B.DT * 50
    cell.deform(de, stress_target=target, steps=50)
    sim = cell.sim
    sim._ensure_forces(False)
    g, _, pr, c, kb, out, _, _, _, (A, _), _ = sim._records()
    st = sim.state
    P = pr.i.shape[0]
    K = max(20, int(2e6 // P))
    arrays = (st.pos, st.vel, st.orient, st.angmom, st.omega, A.n, A.key, A.ft, c.h)
    saved = [a.copy() for a in arrays]
    res = {"pairs": P, "contacts": int((out.nc > 0).sum())}
    ij = np.abs(pr.i - pr.j)
    res["|i-j| < 64"] = float(np.mean(ij < 64))
    runs = {"lean": (lean_loop, (g, pr, c, kb, sim._rdisc, A, out))}
    runs.update({k: (f, (g, pr, c, kb, sim._rdisc, A)) for k, f in fns.items()})
    for f, args in runs.values():
        f(1, *args)
    ts = {name: [] for name in runs}
    for _ in range(rounds):  # the variants interleaved, so that all see the same load
        for name, (f, args) in runs.items():
            t0 = time.process_time()
            f(K, *args)
            ts[name].append(time.process_time() - t0)
            for a, b in zip(arrays, saved):
                a[...] = b
    for name, v in ts.items():
        res[name] = 1e9 * np.median(v) / K / P
    return res


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--sizes", default="1000,10000")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--cache", default=B.default_cache())
    ap.add_argument("--morton", action="store_true", help="also on the grains in Morton order")
    ap.add_argument("--rounds", type=int, default=7, help="interleaved rounds; medians")
    a = ap.parse_args(argv)
    fns = {k: make(**v) for k, v in VARIANTS.items()}
    names = ["lean", *VARIANTS]
    print(f"Machine: {B._cpu()}, {os.cpu_count()} cores; one numba thread; load {os.getloadavg()[0]:.1f}\n")
    print("| N | grain order | pairs | contacts | pairs with abs(i - j) < 64 | " + " | ".join(names) + " |")
    print("|---:|---|---:|---:|---:|" + "---:|" * len(names))
    for n in [int(s) for s in a.sizes.split(",")]:
        p = B.packing(n, a.seed, a.cache)
        orders = [("as packed", p)] + ([("Morton", morton(p))] if a.morton else [])
        for label, q in orders:
            r = measure(q, fns, a.rounds)
            print(
                f"| {n} | {label} | {r['pairs']} | {r['contacts']} | {r['|i-j| < 64']:.2f} | "
                + " | ".join(f"{r[k]:.1f}" for k in names)
                + " |",
                flush=True,
            )
    print(
        f"\n(CPU ns per Verlet pair, medians of {a.rounds} interleaved rounds; "
        f"load at the end: {os.getloadavg()[0]:.1f})"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
