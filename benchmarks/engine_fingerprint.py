"""Fingerprint of the DEM engine: short seeded trajectories, every state array saved.

A refactoring that must not change any number (the contact-law unit of issue 12, the layout of
issue 15) is checked by running this script before and after it and comparing the two files
with ``np.array_equal`` on every array:

    python benchmarks/engine_fingerprint.py --out /tmp/before.npz      # on the old code
    python benchmarks/engine_fingerprint.py --out /tmp/after.npz --compare /tmp/before.npz

It uses the public API only (``rve.engine``, ``rve.cell``, ``rve.packing``, ``rve.template``),
so the same file runs on both sides of a refactoring. The cases cover 2D discs, 2D level-set
grains (float64 and float32 grids, volumetric and node laws), 3D spheres, 3D level-set grains;
strain control (with spin) and mixed (servo) control of a periodic cell; walls (box mode and a
frictional incline, Python step path); serial (fused) and threaded kernels (a low
``parallel_threshold`` forces the threaded Python path). Each case records, after every stage,
the simulation's ``state_arrays()``, the per-grain forces and torques, the last evaluation's
contact list and the cell's response.
"""

from __future__ import annotations

import argparse
import os
import sys
import time

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))

from rve import shapes  # noqa: E402
from rve.boundaries import Wall  # noqa: E402
from rve.cell import CellKnobs  # noqa: E402
from rve.contact import ContactLaw  # noqa: E402
from rve.engine import Simulation, State, disc_bank  # noqa: E402
from rve.packing import PackingSpec, SizeDistribution, generate  # noqa: E402
from rve.template import GrainTemplate, pack_templates  # noqa: E402


def _record(out, tag, cell):
    sim = cell.sim
    for k, v in sim.state_arrays().items():
        out[f"{tag}/{k}"] = np.array(v)
    out[f"{tag}/force"] = sim.force.copy()
    out[f"{tag}/torque"] = sim.torque.copy()
    c = sim.contacts(fresh=False)
    for name in ("i", "j", "shift", "branch", "force", "normal", "point", "kn", "kt", "n_nodes", "n_sliding"):
        out[f"{tag}/contacts.{name}"] = np.array(getattr(c, name))
    if sim.walls:
        out[f"{tag}/wall_forces"] = sim.wall_forces().copy()
    r = cell.response()
    out[f"{tag}/response.stress"] = r.stress.copy()
    if r.tangent is not None:
        out[f"{tag}/response.tangent"] = r.tangent.copy()
    out[f"{tag}/response.ind"] = np.array([r.indicators[k] for k in sorted(r.indicators)], dtype=np.float64)
    out[f"{tag}/response.diag"] = np.array([float(r.diagnostics[k]) for k in sorted(r.diagnostics)])
    out[f"{tag}/elastic_energy"] = np.array(sim.elastic_energy())
    out[f"{tag}/kinetic_energy"] = np.array(sim.kinetic_energy())


def _ls_bank_2d(dtype=np.float64):
    t1 = GrainTemplate.from_levelset(
        shapes.ellipse(0.5, 0.35, cells_across=24, dtype=dtype), max_node_spacing_fraction=0.08
    )
    sq = np.array([[-0.3, -0.3], [0.3, -0.3], [0.3, 0.3], [-0.3, 0.3]])
    t2 = GrainTemplate.from_levelset(
        shapes.rounded_polygon(sq, corner_radius=0.08, cells_across=24, dtype=dtype),
        max_node_spacing_fraction=0.08,
    )
    return pack_templates([t1, t2])


def _ls_bank_3d():
    t1 = GrainTemplate.from_levelset(
        shapes.ellipsoid(0.5, 0.4, 0.32, cells_across=14), max_node_spacing_fraction=0.15
    )
    return pack_templates([t1])


def _spec(n, seed, fraction):
    return PackingSpec(
        n=n, sizes=SizeDistribution("uniform", low=0.8, high=1.2), seed=seed, initial_solid_fraction=fraction
    )


def _periodic(bank, dim, law, n, seed, fraction, **kw):
    spec = _spec(n, seed, fraction)
    kw.setdefault("local_damping", 0.2)
    cell = generate(bank, spec, law, **kw)
    cell.knobs = CellKnobs(steps_per_increment=60)
    return cell


def _box(bank, dim, law, n, seed, fraction, **kw):
    spec = _spec(n, seed, fraction)
    kw.setdefault("local_damping", 0.2)
    cell = generate(bank, spec, law, mode="box", **kw)
    cell.knobs = CellKnobs(steps_per_increment=60)
    return cell


def _compression(cell, fraction, target):
    """Per-stage strain of three stages that take the solid fraction to ``target``."""
    de = np.zeros(cell.nv)
    de[: cell.dim] = -(1.0 - (fraction / target) ** (1.0 / cell.dim)) / 3.0
    return de


def _periodic_stages(out, name, cell, fraction, target, servo=True, spin=True):
    dim, nv = cell.dim, cell.nv
    de = _compression(cell, fraction, target)
    for s in range(3):
        cell.deform(de, steps=150)
        _record(out, f"{name}/compress{s}", cell)
    de = np.zeros(nv)
    de[dim] = 2e-3
    cell.deform(de, steps=60, spin=(1e-3 if dim == 2 else [1e-3, -5e-4, 2e-4]) if spin else None)
    _record(out, f"{name}/shear", cell)
    if servo:
        p = -float(np.mean(cell.response().stress[:dim]))
        target = np.full(nv, np.nan)
        target[0] = -max(p, 1e-3)
        de = np.zeros(nv)
        de[1] = -2e-3
        for s in range(2):
            cell.deform(de, stress_target=target, steps=60)
            _record(out, f"{name}/servo{s}", cell)


def _box_stages(out, name, cell, fraction, target):
    nv = cell.nv
    de = _compression(cell, fraction, target)
    for s in range(3):
        cell.deform(de, steps=150)
        _record(out, f"{name}/compress{s}", cell)
    target = np.full(nv, np.nan)
    target[0] = -max(-float(cell.response().stress[0]), 1e-3)
    de = np.zeros(nv)
    de[1] = -2e-3
    cell.deform(de, stress_target=target, steps=60)
    _record(out, f"{name}/servo", cell)


def case_incline(out, name, dim, levelset, threshold):
    """A grain on a tilted frictional wall under gravity: wall history, sliding, rolling."""
    theta = np.radians(25)
    if levelset:
        sq = np.array([[-0.2, -0.2], [0.2, -0.2], [0.2, 0.2], [-0.2, 0.2]])
        bank = pack_templates(
            [
                GrainTemplate.from_levelset(
                    shapes.rounded_polygon(sq, corner_radius=0.05, cells_across=30),
                    max_node_spacing_fraction=0.06,
                )
            ]
        )
        law = ContactLaw("volumetric", kn=1e8, kt=1e8, mu=0.3, restitution=0.4)
        r0 = 0.25
    else:
        bank = disc_bank([0.1], dim=dim)
        law = ContactLaw("linear", kn=1e6, kt=1e6, mu=0.3, restitution=0.7)
        r0 = 0.1
    n = np.zeros(dim)
    n[0], n[1] = -np.sin(theta), np.cos(theta)
    g = np.zeros(dim)
    g[1] = -9.81
    orient = [[theta]] if dim == 2 else None
    st = State.create(((r0 - 1e-4) * n)[None, :], law=law, density=1000.0, orient=orient)
    wall = Wall(np.zeros(dim), n, mu=0.3)
    sim = Simulation(
        bank,
        st,
        law,
        walls=[wall],
        gravity=g,
        dt_safety=0.2,
        parallel_threshold=threshold,
        global_damping=0.1,
    )
    for s in range(3):
        sim.step(700)
        for k, v in sim.state_arrays().items():
            out[f"{name}/s{s}/{k}"] = np.array(v)
        out[f"{name}/s{s}/wall_forces"] = sim.wall_forces().copy()
        out[f"{name}/s{s}/force"] = sim.force.copy()
        out[f"{name}/s{s}/torque"] = sim.torque.copy()
        out[f"{name}/s{s}/energy"] = np.array([sim.elastic_energy(), sim.kinetic_energy()])


def cases():
    lin = ContactLaw("linear", kn=1e5, kt=8e4, mu=0.4, restitution=0.6)
    vol2 = ContactLaw("volumetric", kn=2e6, kt=2e6, mu=0.5, restitution=0.5)
    vol3 = ContactLaw("volumetric", kn=5e6, kt=5e6, mu=0.5, restitution=0.5)
    node = ContactLaw("node", kn=2e4, kt=2e4, mu=0.5, restitution=0.7)
    d2, d3 = disc_bank([0.5], 2), disc_bank([0.5], 3)

    # (initial, final) solid fraction of the compression stages
    disc2, ls2_, sph3, ls3_ = (0.5, 0.86), (0.33, 0.92), (0.35, 0.66), (0.22, 0.68)

    def run_periodic(name, bank, dim, law, n, frac, threshold=2000, fused=True, **kw):
        def f(out):
            cell = _periodic(bank, dim, law, n, 3, frac[0], parallel_threshold=threshold, fused=fused, **kw)
            _periodic_stages(out, name, cell, *frac)

        return name, f

    def run_box(name, bank, dim, law, n, frac, threshold=2000):
        def f(out):
            cell = _box(bank, dim, law, n, 5, frac[0], parallel_threshold=threshold)
            _box_stages(out, name, cell, *frac)

        return name, f

    ls2, ls2f, ls3 = _ls_bank_2d(), _ls_bank_2d(np.float32), _ls_bank_3d()
    return [
        run_periodic("d2_disc", d2, 2, lin, 40, disc2),
        run_periodic("d2_disc_python", d2, 2, lin, 40, disc2, fused=False),
        run_periodic("d2_disc_gd", d2, 2, lin, 40, disc2, global_damping=0.5, gravity=[0.0, -0.1]),
        run_periodic("d2_disc_vol", d2, 2, vol2, 40, disc2),
        run_periodic("d2_ls", ls2, 2, vol2, 30, ls2_),
        run_periodic("d2_ls_f32", ls2f, 2, vol2, 30, ls2_),
        run_periodic("d2_ls_node", ls2, 2, node, 30, ls2_),
        run_periodic("d3_sphere", d3, 3, lin, 30, sph3),
        run_periodic("d3_sphere_vol", d3, 3, vol3, 30, sph3),
        run_periodic("d3_ls", ls3, 3, vol3, 14, ls3_),
        run_periodic("d2_disc_threaded", d2, 2, lin, 40, disc2, threshold=1),
        run_periodic("d2_ls_threaded", ls2, 2, vol2, 30, ls2_, threshold=1),
        run_periodic("d3_sphere_threaded", d3, 3, lin, 30, sph3, threshold=1),
        run_periodic("d3_ls_threaded", ls3, 3, vol3, 14, ls3_, threshold=1),
        run_box("d2_disc_box", d2, 2, lin, 40, disc2),
        run_box("d2_ls_box", ls2, 2, vol2, 30, ls2_),
        run_box("d3_sphere_box", d3, 3, lin, 30, (0.3, 0.6)),
        run_box("d2_disc_box_threaded", d2, 2, lin, 40, disc2, threshold=1),
        ("incline_d2", lambda out: case_incline(out, "incline_d2", 2, False, 2000)),
        ("incline_d3", lambda out: case_incline(out, "incline_d3", 3, False, 2000)),
        ("incline_ls2", lambda out: case_incline(out, "incline_ls2", 2, True, 2000)),
        ("incline_ls2_threaded", lambda out: case_incline(out, "incline_ls2_threaded", 2, True, 1)),
    ]


def compare(a: dict, b: dict) -> int:
    """Print every difference; return the number of differing or missing arrays (NaN equals
    NaN: a wall without a force target stores one)."""
    bad = 0
    for k in sorted(set(a) | set(b)):
        if k not in a or k not in b:
            print(f"MISSING {'before' if k not in a else 'after'}: {k}")
            bad += 1
            continue
        x, y = a[k], b[k]
        nan = x.dtype.kind == "f"
        if x.shape != y.shape or x.dtype != y.dtype or not np.array_equal(x, y, equal_nan=nan):
            d = np.max(np.abs(x.astype(float) - y.astype(float))) if x.shape == y.shape else np.nan
            print(f"DIFF {k}: shapes {x.shape} / {y.shape}, max |diff| {d:.3g}")
            bad += 1
    return bad


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--out", required=True, help="the .npz to write")
    ap.add_argument("--compare", help="an earlier fingerprint: every array must be equal")
    ap.add_argument("--only", nargs="*", help="case names to run (default: all)")
    args = ap.parse_args(argv)
    out = {}
    t0 = time.time()
    for name, f in cases():
        if args.only and name not in args.only:
            continue
        t = time.time()
        f(out)
        nc = [out[k].size for k in out if k.startswith(name + "/") and k.endswith("contacts.i")]
        print(f"{name}: {time.time() - t:.1f} s, contacts per stage {nc}", flush=True)
    np.savez(args.out, **out)
    print(f"{len(out)} arrays, {time.time() - t0:.0f} s -> {args.out}")
    if args.compare:
        with np.load(args.compare) as z:
            ref = {k: z[k] for k in z.files}
        if args.only:
            prefixes = tuple(n + "/" for n in args.only)
            ref = {k: v for k, v in ref.items() if k.startswith(prefixes)}
        bad = compare(ref, out)
        print("fingerprint: IDENTICAL" if bad == 0 else f"fingerprint: {bad} arrays differ")
        return 1 if bad else 0
    return 0


if __name__ == "__main__":
    sys.exit(main())
