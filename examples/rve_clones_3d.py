"""A 3D RVE of cloned grains: clone, store in a clone library, pack, consolidate, shear.

The thesis' Chapter 4 clones grains so that an RVE is "limited only by the user's computational
power". This example runs that whole chain in 3D at a size one core can afford:

1. SYNTHETIC parents (:func:`rve.grains.synthetic_parents`: rounded convex fragments, moderately
   elongated and flattened) - no scans of real grains are at hand;
2. PCA clones of them (:func:`rve.grains.clone`, method "pca"), of which those with elongation
   L / S <= ``max_elongation`` are kept (:func:`rve.grains.select_clones`): very elongated
   grains need large bounding spheres (a lower solid fraction to place them, many neighbours) and
   many surface nodes;
3. a clone library (:func:`rve.grains.save_clones`, .npz v2) whose grain templates carry surface
   nodes at ``node_spacing`` x the equivalent diameter (the cost knob: 0.08 d, the default below
   the thesis' d/10, gives 800-3300 nodes per clone at these shapes; 0.15 d about 490, 0.2 d about
   280), read back with :func:`rve.grains.load_library` as ``femdem`` and ``rve.scene`` do;
4. a periodic packing drawn from the library's templates (:func:`rve.packing.generate`, random
   sequential addition by bounding spheres at a low initial solid fraction, equivalent diameters
   uniform in 0.8-1.2), consolidated isotropically to p = 100 with compaction friction 0.1
   (:func:`rve.packing.consolidate`), the volumetric contact law (k_n = k_t = 4000 p / d,
   mu = 0.5; see "Stiffness" below);
5. drained triaxial compression along z: the axial strain is imposed, both lateral stresses are
   servo-held at the confining pressure, the shear strains stay zero; strain rate such that the
   inertial number is 1e-3.

Consolidation speed. With the servo gain that ``consolidate`` uses by default (0.1), these
packings do not settle (measured with the clones of cloning model v1, which this example used
first): the cell servo overshoots (probably its modulus estimate from the contact tangent is too
low for the face-to-face contacts of faceted clones), the pressure stalls at a quarter of the
target and the unbalanced-force ratio stays above 1 (40 clones at 450 nodes: not converged after
100000 steps, 5 minutes). ``consolidation_gain`` = 0.01 converges in about 2000 steps (3 s).

Stiffness. Under the volumetric law the force at a contact is k_n times the overlap volume, so a
corner of a faceted clone pressed into a face must sink until the overlap volume carries the force:
for a cone that is a depth of order (F / k_n)^(1/3), much deeper than at a face-to-face contact.
With k_n = 1000 p / d (the 2D scenes' ratio) the deepest node of the full-size packing sits at
0.15 of the smaller bounding radius right after consolidation and reaches the engine's
``max_overlap`` bound (0.25) at 7.5 % axial strain, where the run stops with OverlapError (measured
with cloning model v3). At 4000 p / d the deepest node is at 0.06 after consolidation and at most
0.16 over the whole shear; the time step halves (twice the DEM steps).

**The documented number**: ``phi_peak``, the peak mobilized friction angle (Mohr-Coulomb, sin phi =
(s1 - s3) / (s1 + s3)) over the shear. Full size (24 parents, 32 clones of which 12 with L / S <=
2.2 are kept, 64 grains, 488 nodes per grain on average at 0.15 d, 20 % axial strain; about 210 s on
one core: 4400 consolidation steps, 48320 shear steps): phi_peak = 41.4 degrees (37.0 at the end),
void ratio 0.51 and coordination 7.75 after consolidation, net dilation of 6.8 % at the end, lateral
stresses within 2.9 % - measured before the corner detection of :mod:`rve.morphology` (now
rve.grains) was tied to the grain size (2027-01), which changed the roundness the clones are
polished to, and before the RVE-response fix (issue 12); not re-run since (one seed, seed 0: no
seed scatter). The full size stops today on two clones with "2 separate zero surfaces" (a clone's
spike thinner than a grid cell; a one-body fix, 8485ba6, stalled the smoke consolidation and was
reverted, 8b2cbd1). Smoke size (``FEMDEM_SMOKE=1``: 12 parents, 16
clones, 6 kept, 24 grains - 16 grains of the current clones shrink the periodic cell below the
contact cutoff while consolidating -, 0.2 d nodes, 3 % axial strain; 2400 + 9234 steps, 79 s on a
shared machine): 32.7 degrees, still rising (main's commit 1d3f2fb reports the same number,
32.670722510625936, on commit e9a96dd, after issue 12).
``tests/examples/test_rve_clones_3d.py`` asserts a positive mean stress after consolidation within
2 % of the target, finite stresses, and phi_peak and the lateral stress error within the measured
seed scatter of the smoke size (mean +- 3.5 sd, from ``tests/examples/seed_scatter.json``,
written by ``python tools/seed_scatter.py --examples rve_clones_3d --json ...``; see
docs/testing.md). At the smoke size the packing fails for some seeds ("could not place grain ...
lower initial_solid_fraction": seeds 1, 2 and 4 of 0-7), which the scatter file records. The kept
clones are not the parents' population: the filter removes the most elongated third (see the
mutation report the example prints).

Run it: ``python examples/rve_clones_3d.py [out_dir]`` (writes the library, a JSON summary and
rve_clones_3d.png), or ``FEMDEM_SMOKE=1 python examples/rve_clones_3d.py``.
"""

from __future__ import annotations

import dataclasses
import json
import math
import os
import sys
import time

import numpy as np

try:
    import rve  # noqa: F401
except ImportError:  # a checkout without `pip install -e .`
    sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))  # examples/: the clone studies' RVE tables
from clones_vs_parents import rve_tables

from rve.grains import (
    CloningKnobs,
    clone,
    extract_dna,
    load_library,
    mutation_report,
    save_clones,
    select_clones,
    synthetic_parents,
)


def setup(smoke: bool | None = None, out_dir: str | None = None) -> dict:
    from rve.util.smoke import smoke_requested

    small = smoke_requested(smoke)
    common = {
        "pressure": 100.0,
        "mu": 0.5,
        "compaction_mu": 0.1,
        "stiffness_ratio": 4000.0,
        "d_low": 0.8,
        "d_high": 1.2,
        "initial_solid_fraction": 0.1,
        "max_elongation": 2.2,
        "local_damping": 0.3,
        "consolidation_gain": 0.01,
        "shear_gain": 0.02,
        "consolidation_tol": 0.02,
        "unbalanced_tol": 0.05,
        "inertial_number": 1e-3,
        "cells_across": 12,
        "seed": 0,
        "parents_kw": {
            "size": 1.0,
            "size_cv": 0.2,
            "elongation": (0.6, 1.0),
            "flatness": (0.6, 1.0),
            "rounding": (0.3, 0.8),
        },
    }
    if small:
        cfg = {
            **common,
            "n_parents": 12,
            "n_clones": 16,
            "n_templates": 6,
            "node_spacing": 0.2,
            "n_grains": 24,
            "axial_strain": 0.03,
            "increments": 6,
        }
    else:
        cfg = {
            **common,
            "n_parents": 24,
            "n_clones": 32,
            "n_templates": 12,
            "node_spacing": 0.15,
            "n_grains": 64,
            "axial_strain": 0.20,
            "increments": 40,
        }
    cfg["out_dir"] = out_dir or ("results/rve_clones_3d" + ("_smoke" if small else ""))
    return cfg


def make_library(cfg: dict) -> dict:
    """Parents -> PCA clones -> elongation filter -> clone library on disk -> loaded back."""
    t = time.perf_counter()
    parents = synthetic_parents(
        cfg["n_parents"], dim=3, seed=cfg["seed"], cells_across=cfg["cells_across"], **cfg["parents_kw"]
    )
    knobs = CloningKnobs(cells_across=cfg["cells_across"])
    dna = extract_dna(parents, mesh=knobs.mesh_for(3, "pca"))
    clones = clone(dna, cfg["n_clones"], method="pca", knobs=knobs, seed=cfg["seed"] + 1)
    kept = select_clones(clones, max_elongation=cfg["max_elongation"], count=cfg["n_templates"])
    os.makedirs(cfg["out_dir"], exist_ok=True)
    path = os.path.join(cfg["out_dir"], "clones_3d.npz")
    save_clones(
        path,
        kept,
        template_kw={"max_node_spacing_fraction": cfg["node_spacing"]},
        extra_meta={"max_elongation": cfg["max_elongation"], "parents": "synthetic_parents"},
    )
    lib = load_library(path)
    return {
        "path": path,
        "library": lib,
        "dna": dna,
        "clones": clones,
        "kept": kept,
        "report_all": mutation_report(dna, clones),
        "report_kept": mutation_report(dna, kept),
        "nodes": np.array([tp.n_nodes for tp in lib.templates]),
        "seconds": time.perf_counter() - t,
    }


def make_cell(cfg: dict, lib):
    """A periodic packing of the library's templates, consolidated to the confining pressure (the
    RVE builder of the scenes, rve.scene.build_cell, with the library's stored templates)."""
    from rve.scene import build_cell, read_rve_spec

    tables = rve_tables(cfg)  # examples/clones_vs_parents.py: the clone studies' RVE tables
    spec = read_rve_spec(tables, 3, seed=cfg["seed"], templates=lib.templates)
    timings = {}
    cell, summ = build_cell(spec, timings=timings)
    summ["seconds"] = timings["packing"]
    cell.knobs = dataclasses.replace(cell.knobs, servo_gain=cfg["shear_gain"])  # the lateral stress servo
    return cell, summ


def triaxial(cell, cfg: dict) -> dict:
    """Drained triaxial compression along z at constant lateral stress (periodic cell):
    rve.diagnostics.run_triaxial at the rate of the configured inertial number."""
    from rve.diagnostics import run_triaxial

    d_mean = 0.5 * (cfg["d_low"] + cfg["d_high"])
    rate = cfg["inertial_number"] / d_mean * math.sqrt(cfg["pressure"] / 1.0)  # density 1
    t = time.perf_counter()
    out = run_triaxial(cell, cfg["pressure"], cfg["axial_strain"], cfg["increments"], rate)
    out["seconds"] = time.perf_counter() - t
    return out


def run(cfg: dict | None = None) -> dict:
    cfg = setup() if cfg is None else cfg
    t0 = time.perf_counter()
    lib = make_library(cfg)
    cell, cons = make_cell(cfg, lib["library"])
    shear = triaxial(cell, cfg)
    lateral = np.stack([shear["s_xx"], shear["s_yy"]])
    return {
        "config": cfg,
        "library": lib,
        "consolidation": cons,
        "shear": shear,
        "cell": cell,
        "phi_peak": float(np.max(shear["friction_angle"])),
        "number": float(np.max(shear["friction_angle"])),
        "lateral_stress_error": float(np.max(np.abs(-lateral / cfg["pressure"] - 1.0))),
        "seconds": {
            "library": lib["seconds"],
            "consolidation": cons["seconds"],
            "shear": shear["seconds"],
            "total": time.perf_counter() - t0,
        },
    }


def summary(out: dict) -> dict:
    lib, cons, sh = out["library"], out["consolidation"], out["shear"]
    rk = lib["report_kept"].rows
    return {
        "templates": len(lib["library"].templates),
        "clones_generated": len(lib["clones"]),
        "elongation_kept_max": float(lib["kept"].elongation.max()),
        "elongation_all": lib["clones"].elongation.round(3).tolist(),
        "nodes_mean": float(lib["nodes"].mean()),
        "nodes_max": int(lib["nodes"].max()),
        "grains": out["config"]["n_grains"],
        "consolidation_steps": cons["steps"],
        "p_consolidated": cons["p"],
        "void_ratio_consolidated": cons["void_ratio"],
        "coordination_consolidated": cons["coordination"],
        "shear_steps": sh["steps"],
        "phi_peak": out["phi_peak"],
        "phi_end": float(sh["friction_angle"][-1]),
        "volumetric_strain_end": float(sh["volumetric_strain"][-1]),
        "lateral_stress_error": out["lateral_stress_error"],
        "aspect_ratio_mean_error_kept": rk["aspect_ratio"]["mean_error"],
        "aspect_ratio_mean_error_all": lib["report_all"].rows["aspect_ratio"]["mean_error"],
        "seconds": out["seconds"],
    }


def plot(out: dict, path: str):
    from rve.diagnostics import plot_drained

    sh, cfg = out["shear"], out["config"]
    title = (
        f"3D triaxial, {cfg['n_grains']} grains from {len(out['library']['library'].templates)} PCA clones "
        f"(L/S <= {cfg['max_elongation']}, nodes at {cfg['node_spacing']} d): "
        f"peak friction angle {out['phi_peak']:.1f} deg"
    )
    return plot_drained(
        sh["axial_strain"],
        sh["q"] / sh["p"],
        sh["volumetric_strain"],
        sh["friction_angle"],
        title=title,
        peak=out["phi_peak"],
        path=path,
        dpi=110,
    )


if __name__ == "__main__":
    cfg = setup(out_dir=sys.argv[1] if len(sys.argv) > 1 else None)
    out = run(cfg)
    s = summary(out)
    print(out["library"]["report_kept"].table())
    for k, v in s.items():
        print(f"{k}: {v}")
    with open(os.path.join(cfg["out_dir"], "rve_clones_3d.json"), "w") as f:
        json.dump(s, f, indent=1, default=float)
    plot(out, os.path.join(cfg["out_dir"], "rve_clones_3d.png"))
