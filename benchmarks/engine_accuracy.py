"""Accuracy of the contact and the time integration, measured (docs/tradeoffs.md, "Accuracy of
a contact"; issue 12).

    python benchmarks/engine_accuracy.py              # every table (~5-10 min on one core)
    python benchmarks/engine_accuracy.py --write      # also rewrite the generated part of docs/tradeoffs.md
    python benchmarks/engine_accuracy.py --only phase torques   # some tables

Tables (each names its settings):

phase        binary collisions at the default dt (0.2 dt_crit): restitution and energy against
             the phase of the contact within the time step (40 phases), linear and volumetric
             laws, 2D and 3D; at 0.05 dt_crit for comparison
calibration  measured restitution of a volumetric collision (nominal 0.5) as dt -> 0, analytic
             discs/spheres and level-set grains
dashpot      level-set damping force and restitution against the analytic pair (2D, 3D, wall)
             at several node spacings
resolution   the force of two level-set discs against the analytic lens at overlaps of 0.5-5 %
             of the radius and node spacings 0.01-0.16 d (random orientations): the error range,
             and the node spacing an overlap needs for 5 %
torques      the spurious torque of level-set discs in a purely normal contact, |tau| / (F r),
             against node spacing and grid
settling     how many small coarse-grid packings consolidate (10 ellipses, aspect 0.5, 6 seeds)
"""

from __future__ import annotations

import argparse
import os
import platform
import sys
import time

os.environ.setdefault("NUMBA_NUM_THREADS", "1")
HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.join(HERE, "..")
sys.path.insert(0, ROOT)
os.environ.setdefault("NUMBA_CACHE_DIR", os.path.join(ROOT, ".numba_cache"))

import numpy as np  # noqa: E402

from rve import shapes  # noqa: E402
from rve.engine import ContactLaw, Simulation, State, Wall, disc_bank  # noqa: E402
from rve.packing import PackingSpec, SizeDistribution, consolidate, generate  # noqa: E402
from rve.template import GrainTemplate, pack_templates  # noqa: E402
from rve.util.docblock import replace_doc_block  # noqa: E402

R = 0.5  # grain radius (diameter d = 1)


def ls_bank(dim, node_fraction, cells):
    shape = shapes.disc(R, cells_across=cells) if dim == 2 else shapes.sphere(R, cells_across=cells)
    return pack_templates([GrainTemplate.from_levelset(shape, max_node_spacing_fraction=node_fraction)])


def collide(bank, dim, law, v=0.5, dt_safety=0.2, gap=0.0, wall=False, orient=None):
    """(restitution, kinetic energy after / before, steps in contact) of a head-on collision of two
    equal grains at relative speed 2v (a grain on a wall at v), starting ``gap`` apart."""
    p = np.zeros((1 if wall else 2, dim))
    if wall:
        p[0, 0] = R + gap
    else:
        p[1, 0] = 2 * R + gap
    st = State.create(p, law=law, orient=orient)
    st.vel[0, 0] = -v if wall else v
    if not wall:
        st.vel[1, 0] = -v
    walls = [Wall(np.zeros(dim), np.eye(dim)[0])] if wall else []
    sim = Simulation(bank, st, law, walls=walls, dt_safety=dt_safety)
    e0 = sim.kinetic_energy(synchronized=False)
    n_in, touched = 0, False
    for _ in range(200000):
        sim.step()
        g = st.pos[0, 0] - R if wall else st.pos[1, 0] - st.pos[0, 0] - 2 * R
        if g < 0:
            touched, n_in = True, n_in + 1
        elif touched and g > 0.01:
            break
    e = st.vel[0, 0] / v if wall else (st.vel[1, 0] - st.vel[0, 0]) / (2 * v)
    return e, sim.kinetic_energy(synchronized=False) / e0, n_in


def table(head, rows):
    out = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    out += ["| " + " | ".join(str(c) for c in r) + " |" for r in rows]
    return "\n".join(out)


# ---------------------------------------------------------------------------------------------


def t_phase():
    rows = []
    for dim in (2, 3):
        for name, kn in (("linear", 1e5), ("volumetric", 1e6)):
            for dts in (0.2, 0.05):
                for e_nom in (1.0, 0.5):
                    law = ContactLaw(name, kn=kn, kt=kn, mu=0.0, restitution=e_nom)
                    probe = Simulation(
                        disc_bank([R], dim), State.create(np.zeros((1, dim)), law=law), law, dt_safety=dts
                    )
                    step = 2 * 0.5 * probe.dt  # relative motion per step
                    es, ks, ns = [], [], []
                    for u in np.linspace(0.0, 1.0, 40, endpoint=False):
                        e, k, n = collide(disc_bank([R], dim), dim, law, dt_safety=dts, gap=1e-3 + u * step)
                        es.append(e)
                        ks.append(k)
                        ns.append(n)
                    es, ks = np.array(es), np.array(ks)
                    rel = es / e_nom - 1
                    cell = (
                        f"{100 * ks.min() - 100:+.2f} to {100 * ks.max() - 100:+.2f} %"
                        if e_nom == 1.0
                        else ""
                    )
                    spread = f"{100 * rel.min():+.2f} / {100 * rel.max():+.2f}"
                    rows.append(
                        (
                            dim,
                            name,
                            dts,
                            e_nom,
                            f"{np.mean(ns):.1f}",
                            f"{es.mean():.4f}",
                            f"{100 * rel.std():.2f}",
                            spread,
                            cell,
                        )
                    )
    return (
        "Binary collisions of equal discs/spheres (d = 1, density 1, head-on at relative speed 1), the "
        "contact starting at 40 phases within a step; steps in contact, mean restitution, its scatter "
        "(std and range relative to the nominal) and, at e = 1, the kinetic energy after / before:\n\n"
        + table(
            (
                "dim",
                "law",
                "dt / dt_crit",
                "nominal e",
                "steps in contact",
                "mean e",
                "sd [%]",
                "min / max [%]",
                "energy change at e = 1",
            ),
            rows,
        )
    )


def t_calibration():
    rows = []
    law = ContactLaw("volumetric", kn=1e6, kt=1e6, mu=0.0, restitution=0.5)
    for dim in (2, 3):
        banks = [
            ("analytic " + ("discs" if dim == 2 else "spheres"), disc_bank([R], dim)),
            ("level set, 0.04 d", ls_bank(dim, 0.04, 60 if dim == 2 else 40)),
        ]
        for label, bank in banks:
            vals = [collide(bank, dim, law, dt_safety=dts, gap=1e-3)[0] for dts in (0.2, 0.05, 0.01)]
            rows.append((dim, label, *(f"{x:.4f}" for x in vals)))
    return (
        "Measured restitution of a volumetric collision, nominal 0.5 (the damping ratio of the "
        "delta^(3/2) / delta^2 collision, rve/engine/laws/damping.py; the linear spring's gave "
        "0.472 / 0.456 as dt -> 0):\n\n" + table(("dim", "grains", "dt = 0.2 dt_crit", "0.05", "0.01"), rows)
    )


def _pair_force(bank, dim, delta, v, law, orient=None, wall=False):
    p = np.zeros((1 if wall else 2, dim))
    if wall:
        p[0, 0] = R - delta
    else:
        p[1, 0] = 2 * R - delta
    st = State.create(p, law=law, orient=orient)
    st.vel[0, 0] = -v if wall else v
    if not wall:
        st.vel[1, 0] = -v
    st.dof_free[:] = False
    walls = [Wall(np.zeros(dim), np.eye(dim)[0])] if wall else []
    sim = Simulation(bank, st, law, walls=walls, dt=1e-9)
    sim.compute_forces()
    f = sim._wout["f"][0, 0] if wall else -sim.force[0]
    return f, (int(sim._wout["nc"][0, 0]) if wall else int(sim._pout["nc"].max())), sim.torque


def t_dashpot():
    law = ContactLaw("volumetric", kn=1e6, kt=1e6, mu=0.0, restitution=0.5)
    rows = []
    for dim, wall, spacings in (
        (2, False, [(0.04, 60), (0.02, 100), (0.01, 160), (0.005, 240)]),
        (2, True, [(0.04, 60), (0.01, 160), (0.005, 240)]),
        (3, False, [(0.04, 40), (0.02, 60)]),
    ):
        delta = 0.01 if (wall or dim == 3) else 0.02
        an = disc_bank([R], dim)
        ref = (
            _pair_force(an, dim, delta, 0.1, law, wall=wall)[0][0]
            - _pair_force(an, dim, delta, 0.0, law, wall=wall)[0][0]
        )
        e_ref = collide(an, dim, law, dt_safety=0.02, gap=1e-3, wall=wall)[0]
        for frac, cells in spacings:
            b = ls_bank(dim, frac, cells)
            f1, n, _ = _pair_force(b, dim, delta, 0.1, law, wall=wall)
            f0 = _pair_force(b, dim, delta, 0.0, law, wall=wall)[0]
            e = collide(b, dim, law, dt_safety=0.02, gap=1e-3, wall=wall)[0]
            rows.append(
                (
                    dim,
                    "wall" if wall else "pair",
                    f"{delta / R:.0%}",
                    frac,
                    n,
                    f"{(f1[0] - f0[0]) / ref:.4f}",
                    f"{e:.4f}",
                    f"{e_ref:.4f}",
                )
            )
    return (
        "The dashpot of level-set contacts (the pair's, shared among the nodes): viscous part of the "
        "normal force at approach speed 0.2 (0.1 on a wall) over the analytic pair's, and the "
        "restitution of a head-on collision (nominal 0.5, dt 0.02 dt_crit) beside the analytic "
        "pair's:\n\n"
        + table(
            (
                "dim",
                "contact",
                "overlap / r",
                "node spacing / d",
                "nodes",
                "damping / analytic",
                "restitution",
                "analytic",
            ),
            rows,
        )
    )


def t_resolution():
    law = ContactLaw("volumetric", kn=1e6, kt=1e6, mu=0.5)
    rng = np.random.default_rng(0)
    overlaps = (0.005, 0.01, 0.02, 0.05)
    spacings = (0.16, 0.08, 0.04, 0.02, 0.01)
    an = disc_bank([R], 2)
    ref = {o: _pair_force(an, 2, o * R, 0.0, law)[0][0] for o in overlaps}
    rows, need = [], {}
    for frac in spacings:
        b = ls_bank(2, frac, 200)
        cells = []
        for o in overlaps:
            errs, nodes = [], []
            for _ in range(20):
                th = rng.uniform(0, 2 * np.pi, (2, 1))
                f, n, _ = _pair_force(b, 2, o * R, 0.0, law, orient=th)
                errs.append(f[0] / ref[o] - 1)
                nodes.append(n)
            errs = np.array(errs)
            cells.append(f"{100 * errs.min():+.0f} / {100 * errs.max():+.0f} ({np.mean(nodes):.0f})")
            if np.abs(errs).max() <= 0.05:
                need.setdefault(o, frac)
        rows.append((frac, *cells))
    chord = {o: 2 * np.sqrt(R * o * R - (o * R) ** 2 / 4) for o in overlaps}
    lines = [
        f"overlap {o:.1%} of r (chord {chord[o]:.3f} d): node spacing <= {need[o]} d "
        f"({chord[o] / need[o]:.1f} spacings across the chord)"
        if o in need
        else f"overlap {o:.1%} of r: not within 5 % at 0.01 d"
        for o in overlaps
    ]
    return (
        "The normal force of two level-set discs (volumetric law, 200 grid cells across) against the "
        "analytic lens force, at 20 random orientations: error range in % (mean number of contacting "
        "nodes):\n\n"
        + table(("node spacing / d", *(f"overlap {o:.1%} of r" for o in overlaps)), rows)
        + "\n\nThe coarsest node spacing that keeps every orientation within 5 %:\n\n"
        + "\n".join(f"- {x}" for x in lines)
    )


def t_torques():
    law = ContactLaw("volumetric", kn=1e6, kt=1e6, mu=0.5)
    rng = np.random.default_rng(1)
    rows = []
    for frac, cells in (
        (0.08, 24),
        (0.04, 40),
        (0.02, 80),
        (0.01, 160),
        (0.08, 160),
        (0.04, 160),
        (0.02, 160),
        (0.01, 40),
        (0.01, 80),
    ):
        b = ls_bank(2, frac, cells)
        ts = []
        for _ in range(40):
            th = rng.uniform(0, 2 * np.pi, (2, 1))
            delta = rng.uniform(0.005, 0.02)
            f, _, tq = _pair_force(b, 2, delta, 0.0, law, orient=th)
            ts.append(np.abs(tq[:, 0]).max() / (np.linalg.norm(f) * R))
        ts = np.array(ts)
        rows.append((frac, cells, f"{np.median(ts):.1e}", f"{ts.max():.1e}"))
    return (
        "Spurious torque of two level-set discs in a purely normal contact (overlap 0.5-2 % of r, 40 "
        "random orientations): |tau| / (F r), which an exact disc does not have:\n\n"
        + table(("node spacing / d", "grid cells across", "median", "max"), rows)
    )


def t_settling():
    law = ContactLaw("volumetric", kn=1e6, kt=1e6, mu=0.5, restitution=0.5)
    rows = []
    for cells in (4, 6, 8, 12, 24):
        tpl = GrainTemplate.from_levelset(
            shapes.ellipse(0.5, 0.25, cells_across=cells), max_node_spacing_fraction=0.08
        )
        ok = []
        for seed in range(6):
            spec = PackingSpec(
                n=10,
                sizes=SizeDistribution("uniform", low=0.8, high=1.2),
                seed=seed,
                initial_solid_fraction=0.225,
            )
            cell = generate(pack_templates([tpl]), spec, law, local_damping=0.3)
            try:
                consolidate(cell, 100.0, compaction_mu=0.1, max_steps=20000)
                ok.append(True)
            except RuntimeError:
                ok.append(False)
        rows.append((cells, cells / 2, f"{sum(ok)} of 6"))
    return (
        "Small coarse-grid packings: 10 ellipses (aspect 0.5, node spacing 0.08 d) consolidated to "
        "p = 100 (unbalanced ratio < 0.02 within 20000 steps), seeds 0-5:\n\n"
        + table(("grid cells across", "across the minor axis", "settled"), rows)
    )


TABLES = {
    "phase": t_phase,
    "calibration": t_calibration,
    "dashpot": t_dashpot,
    "resolution": t_resolution,
    "torques": t_torques,
    "settling": t_settling,
}


def machine() -> str:
    import numba

    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    return (
        f"Machine: {platform.processor() or platform.machine()}, {os.cpu_count()} logical cores "
        f"(load average {load:.1f} when started: shared), Python {platform.python_version()}, numpy "
        f"{np.__version__}, numba {numba.__version__}, NUMBA_NUM_THREADS={os.environ['NUMBA_NUM_THREADS']}; "
        f"run {time.strftime('%Y-%m-%d')}."
    )


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--only", nargs="*", choices=sorted(TABLES), help="tables to run (default: all)")
    ap.add_argument("--write", action="store_true", help="rewrite the generated part of docs/tradeoffs.md")
    args = ap.parse_args(argv)
    if args.write and args.only:
        ap.error("--write needs every table (no --only)")
    parts, t0 = [machine()], time.time()
    for name, f in TABLES.items():
        if args.only and name not in args.only:
            continue
        t = time.time()
        text = f()
        parts.append(f"**{name}** ({time.time() - t:.0f} s). {text}")
        print(parts[-1] + "\n", flush=True)
    parts.append(f"Total {time.time() - t0:.0f} s.")
    if args.write:
        path = os.path.join(ROOT, "docs", "tradeoffs.md")
        replace_doc_block(path, "engine_accuracy", "\n\n".join(parts))
    return 0


if __name__ == "__main__":
    sys.exit(main())
