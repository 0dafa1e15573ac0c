"""femdem against LAMMPS on the peers' own test: a periodic drained triaxial of polydisperse spheres.

The scene (issue 14): spheres of radius 1 mm +- 30 % (uniform), density 2650, linear contacts
k_n = 2e5 N/m, k_t = 1e5 N/m, mu = 0.5, a normal dashpot of damping ratio 0.2 / pi, dt = 1.276e-6 s,
one thread. A seeded gas (solid fraction 0.4) is consolidated isotropically to p = 100 kPa by
femdem's servo (``rve.packing.consolidate``; cached under ``--cache``); its positions, mapped
into the orthogonal box of the cell's diagonal, are the start of both peers (at rest, no shear
history). N = 10000 is the N = 1250 packing tiled 2 x 2 x 2 (a periodic packing stays one when
tiled), so that the benchmark does not need an hour of consolidation. Then the drained shear:
axial true strain rate 1/s (compression along z), the lateral stresses held at 100 kPa:

* femdem: ``Cell.deform`` with the lateral normal stresses servo-controlled (mixed control) and
  every other component strain-controlled;
* LAMMPS (``lmp``, Debian's ``lammps`` package, only when it is on the PATH: never a
  dependency of femdem or its tests): ``pair_style gran/hooke/history`` with the same k_n, k_t,
  mu, no tangential damping, gamma_n = 2 zeta sqrt(k_n / m_eff) of two mean spheres (LAMMPS'
  dashpot is per unit effective mass: the damping ratio is the reference pair's), ``fix
  nve/sphere``, ``fix deform`` (z, trate -1, remap x) and ``fix press/berendsen`` on x and y
  (Pdamp = 100 dt, modulus 3e6 Pa: tuned so that it holds the lateral stress as femdem's servo does),
  the same skin (``--skin`` x the smallest radius, 0.1 as femdem's default) with a check every
  step. The input is written by this script into the cache folder. Its time is LAMMPS' own "Loop time".

The two peers run interleaved (femdem, LAMMPS, femdem, ...) ``--repeats`` times so that both see
the same load of the shared machine; the table prints the medians and the ranges of particle-
steps per second, their ratio, and os.getloadavg() before each run.

    python benchmarks/bench_peers.py                 # N = 500, 1000, 10000
    python benchmarks/bench_peers.py --sizes 500 --steps 1000
    python benchmarks/bench_peers.py --sizes 1000 --skin 0.3   # both peers with a larger skin
"""

from __future__ import annotations

import argparse
import os
import platform
import re
import shutil
import subprocess
import sys
import tempfile
import time

for _v in ("NUMBA_NUM_THREADS", "OMP_NUM_THREADS"):
    os.environ.setdefault(_v, "1")

import numpy as np  # noqa: E402

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))

from rve.cell import Cell, CellKnobs  # noqa: E402
from rve.engine import ContactLaw, PeriodicCell, Simulation, State, disc_bank  # noqa: E402
from rve.engine.laws.damping import restitution  # noqa: E402
from rve.packing import PackingSpec, SizeDistribution, consolidate, generate  # noqa: E402

R_MEAN = 1.0e-3
R_SPREAD = 0.3
RHO = 2650.0
KN, KT, MU = 2.0e5, 1.0e5, 0.5
ZETA = 0.2 / np.pi
DT = 1.276e-6
PRESSURE = 1.0e5
RATE = 1.0  # axial true strain rate, 1/s
GAS_FRACTION = 0.4


def law() -> ContactLaw:
    return ContactLaw("linear", kn=KN, kt=KT, mu=MU, restitution=float(restitution(ZETA, 1.0)))


def _consolidated(n: int, seed: int, cache: str) -> dict:
    """(side (3,), positions (n, 3) in [0, side), radii (n,)) of the consolidated packing."""
    path = os.path.join(cache, f"peers_n{n}_s{seed}.npz")
    if os.path.exists(path):
        with np.load(path) as z:
            return {k: z[k] for k in z.files}
    bank = disc_bank([0.5], dim=3)
    spec = PackingSpec(
        n=n,
        sizes=SizeDistribution("uniform", low=2 * R_MEAN * (1 - R_SPREAD), high=2 * R_MEAN * (1 + R_SPREAD)),
        seed=seed,
        initial_solid_fraction=GAS_FRACTION,
    )
    cell = generate(bank, spec, law(), density=RHO, dt=DT)
    t0 = time.perf_counter()
    s = consolidate(
        cell, PRESSURE, compaction_mu=None, tol=0.03, unbalanced_tol=0.05, check_every=500, max_steps=200000
    )
    print(
        f"  consolidated N = {n} (seed {seed}) in {s['steps']} steps, {time.perf_counter() - t0:.0f} s: "
        f"p = {s['p']:.4g}, e = {s['void_ratio']:.3f}, z = {s['coordination']:.2f}",
        file=sys.stderr,
    )
    sim = cell.sim
    h = sim.cell.h
    frac = np.mod(sim.state.pos @ np.linalg.inv(h).T, 1.0)
    side = np.diag(h).copy()
    data = {"side": side, "pos": frac * side, "radius": sim.radius.copy()}
    os.makedirs(cache, exist_ok=True)
    np.savez(path, **data)
    return data


def packing(n: int, seed: int, cache: str) -> dict:
    if n == 10000:
        base = _consolidated(1250, seed, cache)
        shifts = np.array(np.meshgrid([0, 1], [0, 1], [0, 1], indexing="ij")).reshape(3, -1).T
        pos = np.concatenate([base["pos"] + s * base["side"] for s in shifts])
        return {"side": 2 * base["side"], "pos": pos, "radius": np.tile(base["radius"], 8)}
    return _consolidated(n, seed, cache)


def femdem_cell(p: dict, skin: float = 0.1, orientation: bool = True) -> Cell:
    """The cell of packing p; skin: the Verlet skin as a fraction of the smallest radius;
    orientation: Simulation's sphere_orientation (LAMMPS' atom_style sphere has none)."""
    bank = disc_bank([0.5], dim=3)
    st = State.create(p["pos"], scale=2.0 * p["radius"], density=RHO, law=law())
    sim = Simulation(
        bank,
        st,
        law(),
        cell=PeriodicCell(np.diag(p["side"])),
        dt=DT,
        skin=skin * float(p["radius"].min()),
        sphere_orientation=orientation,
    )
    return Cell(sim, CellKnobs(), mode="periodic")


def femdem_run(p: dict, steps: int, skin: float = 0.1, orientation: bool = True):
    """(wall and CPU seconds of ``steps`` drained-triaxial steps after a short warm-up run, the
    normal stresses at the end, compression positive)."""
    cell = femdem_cell(p, skin, orientation)
    target = np.array([-PRESSURE, -PRESSURE, np.nan, np.nan, np.nan, np.nan])
    de = np.zeros(6)
    de[2] = -RATE * DT * 20
    cell.deform(de, stress_target=target, steps=20)  # compile / warm up
    de[2] = -RATE * DT * steps
    t0, c0 = time.perf_counter(), time.process_time()
    r = cell.deform(de, stress_target=target, steps=steps)
    return time.perf_counter() - t0, time.process_time() - c0, -r.stress[:3]


def _r(v) -> str:
    """A float as LAMMPS reads it back exactly."""
    return repr(float(v))


def lammps_input(p: dict, folder: str, steps: int, skin: float = 0.1) -> str:
    n = p["pos"].shape[0]
    data = os.path.join(folder, "gas.data")
    with open(data, "w") as f:
        f.write(f"femdem bench_peers packing\n\n{n} atoms\n1 atom types\n\n")
        for a, ax in enumerate("xyz"):
            f.write(f"0.0 {_r(p['side'][a])} {ax}lo {ax}hi\n")
        f.write("\nAtoms # sphere\n\n")
        for k in range(n):
            x = p["pos"][k]
            f.write(f"{k + 1} 1 {_r(2 * p['radius'][k])} {_r(RHO)} {_r(x[0])} {_r(x[1])} {_r(x[2])}\n")
    m = RHO * 4.0 / 3.0 * np.pi * R_MEAN**3
    gamma_n = 2.0 * ZETA * np.sqrt(KN / (0.5 * m))
    skin = skin * float(p["radius"].min())
    # the lateral servo: Berendsen on x and y with a time constant of 100 steps and a modulus that
    # holds 100 kPa as femdem's servo does (the same volume after 1000 steps within 0.01 %)
    pt, pdamp = _r(PRESSURE), _r(100 * DT)
    inp = os.path.join(folder, "triax.in")
    with open(inp, "w") as f:
        f.write(f"""# written by femdem benchmarks/bench_peers.py
units si
atom_style sphere
atom_modify map array
boundary p p p
comm_modify vel yes
newton off
read_data {data}
pair_style gran/hooke/history {_r(KN)} {_r(KT)} {_r(gamma_n)} 0.0 {_r(MU)} 0
pair_coeff * *
neighbor {_r(skin)} bin
neigh_modify delay 0 every 1 check yes
timestep {_r(DT)}
fix integ all nve/sphere
fix axial all deform 1 z trate {_r(-RATE)} remap x
fix lateral all press/berendsen x {pt} {pt} {pdamp} y {pt} {pt} {pdamp} couple none modulus 3.0e6 dilate all
thermo {steps}
thermo_style custom step pxx pyy pzz vol
run 20
run {steps}
""")
    return inp


def lammps_run(lmp: str, inp: str, folder: str):
    """(LAMMPS' loop time of the timed run, that times its "% CPU use", its pxx, pyy, pzz at the
    end)."""
    log = os.path.join(folder, "log.lammps")
    env = dict(os.environ, OMP_NUM_THREADS="1")
    r = subprocess.run(
        [lmp, "-in", inp, "-log", log, "-screen", "none"], env=env, capture_output=True, text=True
    )
    with open(log) as f:
        text = f.read()
    times = re.findall(r"Loop time of ([0-9.eE+-]+) on 1 procs for (\d+) steps", text)
    if r.returncode != 0 or len(times) < 2:
        err = [line for line in text.splitlines() if "ERROR" in line]
        raise RuntimeError(f"lmp failed (rc {r.returncode}): {err or r.stderr[-500:]}")
    last = text.split("Loop time")[-2].strip().splitlines()[-1].split()
    cpu = re.findall(r"([0-9.]+)% CPU use", text)
    wall = float(times[-1][0])
    return wall, wall * float(cpu[-1]) / 100.0, np.array([float(v) for v in last[1:4]])


def breakdown(p: dict, steps: int = 200, skin: float = 0.1) -> dict:
    """CPU us per step of the parts of a drained-triaxial step (compiled loops of ``steps`` calls on the
    state after a short run): the lean pair kernel alone and as the servo's step runs it (forces
    written, the stress of the last evaluation summed in the same loop), the integration, the
    rebuild check, the servo's model; one neighbour-list rebuild (Simulation._rebuild, CPU us
    each); and the whole mixed-control step."""
    import numba as nb

    from rve.engine import lean, servo
    from rve.engine import step as S
    from rve.engine.records import BuildRef

    cell = femdem_cell(p, skin)
    target = np.array([-PRESSURE, -PRESSURE, np.nan, np.nan, np.nan, np.nan])
    de = np.zeros(6)
    de[2] = -RATE * DT * 50
    cell.deform(de, stress_target=target, steps=50)
    sim = cell.sim
    sim._ensure_forces(False)
    g, _, pr, c, kb, out, _, _, _, (A, _), _ = sim._records()
    ref = BuildRef(sim._build_pos, sim._build_hinv, sim.skin, sim._cutoff, sim.max_overlap)

    @nb.njit
    def pairs(k, g, pr, c, kb, rd, hist, out):
        # as chunk_lean runs it: the materials (and the linear law's dashpot per pair) once per list
        mat = lean.materials(g, pr, kb)
        acc = np.zeros((0, 0))
        for _ in range(k):
            lean.disc_pairs_3d(g, pr, c, kb, rd, mat, 0.25, hist, out, lean.OUT_NONE, acc)

    @nb.njit
    def integrate(k, g, c, kb):
        sph = lean.plain_spheres(g, kb)
        for _ in range(k):
            lean.advance_lean(g, c, kb, True, sph, True)

    @nb.njit
    def check(k, g, c, ref):
        s = 0
        for _ in range(k):
            s += S.must_rebuild(g.pos, ref.pos, c.h, ref.hinv, ref.skin, ref.cutoff)
        return s

    @nb.njit
    def stress(k, g, pr, c, kb, rd, hist, out):
        # the servo's step: the pair kernel writing forces and summing the stress in its loop
        mat = lean.materials(g, pr, kb)
        acc = np.zeros((3, 3))
        for _ in range(k):
            lean.disc_pairs_3d(g, pr, c, kb, rd, mat, 0.25, hist, out, lean.OUT_FORCE, acc)

    @nb.njit
    def model(k, g, pr, c, out, mask, rate_e, M, ff):
        for _ in range(k):
            C = S.branch_stiffness_sum(g.pos, pr.i, pr.j, pr.shift, c.h, out.nrm, out.kn, out.kt, out.nc)
            servo.servo_model(C, np.linalg.det(c.h), 1.0, mask, rate_e, M, ff)

    mask = np.isfinite(target)
    rate_e = np.zeros(6)
    rate_e[2] = -RATE
    parts = {
        "pair kernel": (pairs, (g, pr, c, kb, sim._rdisc, A, out)),
        "integration": (integrate, (g, c, kb)),
        "rebuild check": (check, (g, c, ref)),
        "pair kernel, servo": (stress, (g, pr, c, kb, sim._rdisc, A, out)),
        "servo model": (model, (g, pr, c, out, mask, rate_e, np.zeros(6), np.zeros(6))),
    }
    res = {}
    st = sim.state
    saved = [a.copy() for a in (st.pos, st.vel, st.orient, st.angmom, st.omega, A.n, A.ft, c.h)]
    for name, (f, args) in parts.items():
        f(1, *args)
        t0 = time.process_time()
        f(steps, *args)
        res[name] = 1e6 * (time.process_time() - t0) / steps
        for a, b in zip((st.pos, st.vel, st.orient, st.angmom, st.omega, A.n, A.ft, c.h), saved):
            a[...] = b
    sim._invalidate_records()
    sim._rebuild()
    t0 = time.process_time()
    for _ in range(20):
        sim._rebuild()
    res["rebuild"] = 1e6 * (time.process_time() - t0) / 20
    sim._ensure_forces(False)
    de[2] = -RATE * DT * 1000
    r0 = sim.n_rebuilds
    t0 = time.process_time()
    cell.deform(de, stress_target=target, steps=1000)
    res["whole mixed step"] = 1e6 * (time.process_time() - t0) / 1000
    res["pairs"] = int(pr.i.shape[0])
    res["contacts"] = int((out.nc > 0).sum())
    res["rebuilds per 1000 steps"] = sim.n_rebuilds - r0
    return res


def default_cache() -> str:
    return os.path.join(tempfile.gettempdir(), "femdem_bench_peers")


def _cpu() -> str:
    from machine import cpu_name

    return cpu_name()


def _fmt(v) -> str:
    v = np.asarray(v) / 1e6
    return f"{np.median(v):.2f} ({v.min():.2f}-{v.max():.2f})"


def _table(rows, lmp, kf, kl):
    if lmp:
        print("| N | steps | femdem | LAMMPS gran/hooke/history | femdem / LAMMPS | load (1 min) |")
        print("|---:|---:|---:|---:|---:|---:|")
    else:
        print("| N | steps | femdem | load (1 min) |")
        print("|---:|---:|---:|---:|")
    for r in rows:
        n, steps, loads = r[0], r[1], r[4]
        fem, lam = r[kf], r[kl]
        load = f"{min(loads):.2f}-{max(loads):.2f}"
        if lmp:
            ratio = np.asarray(fem) / np.asarray(lam)
            print(
                f"| {n} | {steps} | {_fmt(fem)} | {_fmt(lam)} | {np.median(ratio):.2f} "
                f"({ratio.min():.2f}-{ratio.max():.2f}) | {load} |"
            )
        else:
            print(f"| {n} | {steps} | {_fmt(fem)} | {load} |")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--sizes", default="500,1000,10000")
    ap.add_argument(
        "--steps",
        type=int,
        default=None,
        help="timed steps per run (default: 2e6 particle-steps per run, at least 100 steps)",
    )
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--cache", default=default_cache())
    ap.add_argument("--no-lammps", action="store_true", help="femdem alone even if lmp is on the PATH")
    ap.add_argument("--breakdown", action="store_true", help="where femdem's time goes, per step, at each N")
    ap.add_argument(
        "--no-orientation",
        action="store_true",
        help="femdem with sphere_orientation=False (no quaternion update; LAMMPS' spheres have none)",
    )
    ap.add_argument(
        "--skin",
        type=float,
        default=0.1,
        help="Verlet skin of both peers, a fraction of the smallest radius (0.1: femdem's default)",
    )
    a = ap.parse_args(argv)
    if a.breakdown:
        print(f"Machine: {_cpu()}, {os.cpu_count()} cores; one numba thread; load {os.getloadavg()[0]:.1f}\n")
        print(
            "| N | pairs | contacts | pair kernel | pair kernel with the servo's stress sum | integration | "
            "rebuild check | servo model (per refresh, every 20 steps) | rebuild (each) | whole mixed step | "
            "rebuilds / 1000 steps |"
        )
        print("|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|")
        for n in [int(s) for s in a.sizes.split(",")]:
            r = breakdown(packing(n, a.seed, a.cache), skin=a.skin)
            print(
                f"| {n} | {r['pairs']} | {r['contacts']} | {r['pair kernel']:.0f} | "
                f"{r['pair kernel, servo']:.0f} | {r['integration']:.0f} | {r['rebuild check']:.1f} | "
                f"{r['servo model']:.0f} | {r['rebuild']:.0f} | {r['whole mixed step']:.0f} | "
                f"{r['rebuilds per 1000 steps']} |",
                flush=True,
            )
        print(f"\n(CPU us per step, process_time; load at the end: {os.getloadavg()[0]:.1f})")
        return 0
    lmp = None if a.no_lammps else shutil.which("lmp")
    sizes = [int(s) for s in a.sizes.split(",")]
    rows = []
    for n in sizes:
        p = packing(n, a.seed, a.cache)
        steps = a.steps or max(100, int(2e6 // n))
        folder = os.path.join(a.cache, f"lmp_n{n}")
        os.makedirs(folder, exist_ok=True)
        inp = lammps_input(p, folder, steps, a.skin) if lmp else None
        orient = not a.no_orientation
        femdem_run(p, min(steps, 200), a.skin, orient)  # load every compiled kernel the runs take
        fem, lam, loads, fem_cpu, lam_cpu = [], [], [], [], []
        for r in range(a.repeats):
            loads.append(os.getloadavg()[0])
            t, c, sf = femdem_run(p, steps, a.skin, orient)
            fem.append(n * steps / t)
            fem_cpu.append(n * steps / c)
            if lmp:
                loads.append(os.getloadavg()[0])
                t, c, sl = lammps_run(lmp, inp, folder)
                lam.append(n * steps / t)
                lam_cpu.append(n * steps / c)
            print(
                f"  N = {n} repeat {r}: femdem {fem[-1] / 1e6:.2f} M"
                + (f", LAMMPS {lam[-1] / 1e6:.2f} M" if lmp else "")
                + f" particle-steps/s, load {loads[-1]:.2f}",
                file=sys.stderr,
                flush=True,
            )
        rows.append((n, steps, fem, lam, loads, fem_cpu, lam_cpu))
    print(
        f"\nMachine: {_cpu()}, {os.cpu_count()} cores; one thread per peer (NUMBA_NUM_THREADS = "
        f"OMP_NUM_THREADS = 1); python {platform.python_version()}; "
        f"LAMMPS: {lmp or 'not on the PATH (femdem alone)'}"
    )
    print(
        f"Periodic drained triaxial of polydisperse spheres (r = 1 mm +- 30 %, k_n = {KN:g}, k_t = {KT:g}, "
        f"mu = {MU}, zeta = 0.2/pi, dt = {DT:g} s, lateral {PRESSURE:g} Pa, axial rate {RATE:g}/s); "
        f"Verlet skin {a.skin:g} x the smallest radius (both peers); femdem sphere_orientation="
        f"{not a.no_orientation}; "
        f"{a.repeats} interleaved repeats, medians (ranges) in M particle-steps/s\n"
    )
    print("\nWall clock (what each peer took; both share the machine's load):\n")
    _table(rows, lmp, 2, 3)
    print(
        "\nCPU time (process_time for femdem, LAMMPS' loop time x its '% CPU use'): less sensitive to the "
        "load, which takes the CPU away from either peer for part of its run:\n"
    )
    _table(rows, lmp, 5, 6)
    return 0


if __name__ == "__main__":
    sys.exit(main())
