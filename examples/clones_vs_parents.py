"""Do clones behave like their parents? Peak and critical-state friction of an RVE of clones and
an RVE of their parents, over several seeds, in 2D and 3D (thesis Ch. 4; issue 16).

Geometric cloning is judged by morphology (the mutation report); what a user needs is that an
RVE built from clones has the mechanics of one built from the parents. The thesis checked this for
one case. Here, for each seed s:

1. SYNTHETIC parents (:func:`rve.grains.synthetic_parents`, seed s; exact signed distances);
2. as many PCA clones of them (:func:`rve.grains.clone`, seed 1000 + s);
3. two periodic RVEs of ``n_grains`` grains, one drawing its grains from the parents' templates,
   one from the clones', otherwise identical (:func:`rve.packing.generate` with the same
   PackingSpec and seed: the same equivalent diameters, uniform in ``d_low``-``d_high``, so the
   comparison is of shape, not of gradation; the volumetric contact law, k_n = k_t =
   ``stiffness_ratio`` p / d, mu = 0.5);
4. each consolidated isotropically to p (compaction friction 0.1) and sheared (2D: drained biaxial,
   :func:`rve.diagnostics.run_biaxial`; 3D: drained triaxial along z with both lateral stresses
   servo-held), at the same inertial number;
5. Phi_peak = the largest mobilized friction angle, Phi_cs = the critical-state value of
   :func:`rve.diagnostics.summarize_test` (its critical-state window when found, else the mean
   over the last quarter of the test; ``cs_found`` says which).

Printed: per seed Phi_peak and Phi_cs of both RVEs; over the seeds the mean +- standard deviation
of each, and of the paired difference clones - parents with its 95 % confidence interval, t
statistic (the difference divided by its standard error) and two-sided p-value (paired t test):
the clones' friction is the parents' within the seed scatter when the interval holds 0.

**Sizes.** The smoke size (``FEMDEM_SMOKE=1``, or ``setup(smoke=True)``) is a test that the chain
runs: 2D 60 grains to 12 % axial strain, 3D 32 grains to 3 %; at that size a 2D sample mostly
passes its peak (7 of 8 RVEs of seeds 0-3) but does not reach a critical state, a 3D one does not
pass its peak. The default full size (2D 400 grains to 25 % at inertial number 2e-3, 3D 64 grains
to 20 %) was not run: on the shared machine (load 10-15 on 2 cores) it would have taken hours.
The runs of docs/morphology.md, the largest that fitted:

    python examples/clones_vs_parents.py --dim 2 --seeds 5 --n-grains 200 --axial-strain 0.2 \
        --inertial-number 4e-3                       # 2D: 200 grains, 40 parents / 40 clones
    python examples/clones_vs_parents.py --dim 3 --seeds 3 --n-grains 32 --axial-strain 0.1
                                                     # 3D: 32 grains, 24 parents, 10 %

2D (5 seeds): Phi_peak parents 36.20 +- 1.06, clones 33.04 +- 2.57 deg, difference -3.16 +- 2.76
(95 % CI -6.58 to +0.26, p = 0.062); Phi_cs parents 30.99 +- 0.76, clones 27.40 +- 2.38,
difference -3.59 +- 2.89 (CI -7.18 to -0.00, p = 0.05). Every RVE passed its peak; the
critical-state window was found in 2 of 5 of each kind. 3D (3 seeds, 32 grains, 10 %): Phi_peak
parents 43.37 +- 2.23, clones 38.98 +- 1.24, difference -4.38 +- 2.89 (CI -11.56 to +2.79,
p = 0.12); Phi at the end (last quarter; no critical state, 2 of 3 parent RVEs not past their peak)
parents 42.36 +- 1.94, clones 36.50 +- 2.03, difference -5.86 +- 3.72 (CI -15.11 to +3.39, p = 0.11).

(``--workers N`` runs the seeds in N processes.)
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import os
import sys
import time

import numpy as np

try:
    import rve  # noqa: F401
except ImportError:  # a checkout without `pip install -e .`
    sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))


def setup(smoke: bool | None = None, dim: int = 2, seeds=(0, 1, 2)) -> dict:
    from rve.util.smoke import smoke_requested

    small = smoke_requested(smoke)
    common = {
        "dim": dim,
        "seeds": tuple(seeds),
        "pressure": 100.0,
        "mu": 0.5,
        "compaction_mu": 0.1,
        "d_low": 0.7,
        "d_high": 1.3,
        "local_damping": 0.3,
        "consolidation_tol": 0.02,
        "clone_seed_offset": 1000,
    }
    if dim == 2:
        cfg = {
            **common,
            "stiffness_ratio": 3000.0,
            "initial_solid_fraction": 0.2,
            "unbalanced_tol": 0.1,
            "consolidation_gain": 0.1,
            "stall_checks": 50,
            "cells_across": 24,
            "parents_kw": {"size": 1.0, "size_cv": 0.2, "rounding": (0.2, 0.8)},
        }
        if small:
            cfg.update(n_parents=12, n_grains=60, axial_strain=0.12, increments=24, inertial_number=4e-3)
        else:
            cfg.update(n_parents=40, n_grains=400, axial_strain=0.25, increments=50, inertial_number=2e-3)
    else:
        cfg = {
            **common,
            "stiffness_ratio": 4000.0,
            "initial_solid_fraction": 0.05,
            "unbalanced_tol": 0.05,
            "consolidation_gain": 0.01,
            "shear_gain": 0.02,
            "stall_checks": 50,
            "cells_across": 12,
            "node_spacing": 0.2 if small else 0.15,
            "d_low": 0.8,
            "d_high": 1.2,
            "parents_kw": {
                "size": 1.0,
                "size_cv": 0.2,
                "elongation": (0.6, 1.0),
                "flatness": (0.6, 1.0),
                "rounding": (0.3, 0.8),
            },
        }
        cfg["max_elongation"] = 2.2  # as examples/rve_clones_3d.py: long grains need large cells
        if small:
            cfg.update(n_parents=10, n_grains=32, axial_strain=0.03, increments=6, inertial_number=1e-3)
        else:
            cfg.update(n_parents=24, n_grains=64, axial_strain=0.20, increments=40, inertial_number=1e-3)
    cfg["n_clones"] = cfg["n_parents"]
    return cfg


def grain_sets(cfg: dict, seed: int) -> dict:
    """The parents and their PCA clones as level sets, with the clones' mutation report.

    With ``max_elongation`` (3D), parents and clones are cut alike: parents with L / S above it are
    dropped before the cloning, twice as many clones are made and the first ones within the bound
    kept (:func:`rve.grains.select_clones`), as many as parents are left."""
    from rve.grains import (
        CloningKnobs,
        clone,
        extract_dna,
        mutation_report,
        principal_dimensions,
        select_clones,
        synthetic_parents,
    )

    parents = synthetic_parents(
        cfg["n_parents"], dim=cfg["dim"], seed=seed, cells_across=cfg["cells_across"], **cfg["parents_kw"]
    )
    emax = cfg.get("max_elongation")
    if emax is not None:
        parents = [ls for ls in parents if principal_dimensions(ls)[0] / principal_dimensions(ls)[-1] <= emax]
    knobs = CloningKnobs(cells_across=cfg["cells_across"])
    dna = extract_dna(parents, mesh=knobs.mesh_for(cfg["dim"], "pca"))
    n = len(parents)
    cs = clone(
        dna, 2 * n if emax is not None else n, method="pca", knobs=knobs, seed=cfg["clone_seed_offset"] + seed
    )
    if emax is not None:
        cs = select_clones(cs, max_elongation=emax, count=min(n, int(np.sum(cs.elongation <= emax))))
    return {"parents": list(parents), "clones": list(cs.levelsets), "report": mutation_report(dna, cs)}


def _templates(levelsets, cfg):
    from rve.geometry import GrainTemplate

    kw = {} if cfg["dim"] == 2 else {"max_node_spacing_fraction": cfg["node_spacing"]}
    return [GrainTemplate.from_levelset(ls, name=f"g{i}", **kw) for i, ls in enumerate(levelsets)]


def rve_tables(cfg: dict, **packing) -> dict:
    """The RVE tables (those of an RVE scene, rve.scene.read_rve_spec) of the clone studies: ``n_grains``
    grains of uniform sizes in [d_low, d_high], density 1, the volumetric law, consolidated to
    ``pressure`` with the configured knobs; ``packing``: more [packing] keys. examples/rve_clones_3d.py
    takes them from here."""
    return {
        "grains": {
            "n": cfg["n_grains"],
            "density": 1.0,
            "sizes": {"kind": "uniform", "low": cfg["d_low"], "high": cfg["d_high"]},
        },
        # volumetric law: kn = stiffness_ratio x pressure / d_mean (2D force / length^2, 3D / length^3)
        "contact": {
            "law": "volumetric",
            "stiffness_ratio": cfg["stiffness_ratio"],
            "mu": cfg["mu"],
            "restitution": 0.5,
        },
        "engine": {"local_damping": cfg["local_damping"]},
        "packing": {
            "pressure": cfg["pressure"],
            "compaction_mu": cfg["compaction_mu"],
            "initial_solid_fraction": cfg["initial_solid_fraction"],
            "tol": cfg["consolidation_tol"],
            "unbalanced_tol": cfg["unbalanced_tol"],
            "servo_gain": cfg["consolidation_gain"],
            "shear_free": False,
            **packing,
        },
    }


def make_cell(templates, cfg: dict, seed: int):
    """A periodic RVE of the templates, consolidated to the confining pressure (the RVE builder of
    the scenes, rve.scene.build_cell, with the grains given as templates)."""
    from rve.scene import build_cell, read_rve_spec

    tables = rve_tables(cfg, max_steps=600000, stall_checks=cfg["stall_checks"])
    spec = read_rve_spec(tables, cfg["dim"], seed=seed, templates=templates)
    cell, summ = build_cell(spec)
    if cfg["dim"] == 3:
        cell.knobs = dataclasses.replace(cell.knobs, servo_gain=cfg["shear_gain"])
    return cell, summ


def _rate(cfg):
    d_mean = 0.5 * (cfg["d_low"] + cfg["d_high"])
    return cfg["inertial_number"] / d_mean * math.sqrt(cfg["pressure"] / 1.0)  # density 1


def shear(cell, cfg: dict) -> dict:
    """The drained shear test; returns the series summarize_test reads."""
    from rve import diagnostics as D

    if cfg["dim"] == 2:
        s = D.run_biaxial(
            cell,
            cfg["pressure"],
            cfg["axial_strain"],
            cfg["increments"],
            strain_rate=_rate(cfg),
            names=("friction_angle", "strain", "void_ratio"),
        )
        return {k: v for k, v in s.items() if isinstance(v, np.ndarray)}
    s = D.run_triaxial(cell, cfg["pressure"], cfg["axial_strain"], cfg["increments"], _rate(cfg))
    keys = ("axial_strain", "equivalent_strain", "volumetric_strain", "friction_angle", "void_ratio", "p")
    return {k: s[k] for k in keys}


def one_seed(cfg: dict, seed: int) -> dict:
    """Both RVEs of one seed: Phi_peak, Phi_cs and whether the peak and the critical state were reached."""
    from rve import diagnostics as D

    t0 = time.perf_counter()
    gs = grain_sets(cfg, seed)
    out = {"seed": seed, "report": gs["report"]}
    for kind in ("parents", "clones"):
        cell, cons = make_cell(_templates(gs[kind], cfg), cfg, seed)
        s = shear(cell, cfg)
        summ = D.summarize_test(s)
        ph = s["friction_angle"]
        k = int(np.nanargmax(ph))
        out[kind] = {
            "phi_peak": summ["phi_peak"],
            "phi_cs": summ["phi_cv"],
            "cs_found": bool(summ["cs_found"]),
            # past the peak: it is not the last point and the angle fell from it by a degree
            "peak_reached": bool(k < len(ph) - 1 and ph[k] - ph[-1] > 1.0),
            "void_ratio_0": float(cons["void_ratio"]),
            "stalled": bool(cons.get("stalled", False)),
            "series": s,
        }
    out["seconds"] = time.perf_counter() - t0
    return out


def _job(args):
    cfg, seed = args
    return one_seed(cfg, seed)


def run(cfg: dict | None = None, workers: int = 1) -> dict:
    from rve.diagnostics import parallel_map

    cfg = setup() if cfg is None else cfg
    res = parallel_map(_job, [(cfg, s) for s in cfg["seeds"]], workers)
    stats = {}
    for q in ("phi_peak", "phi_cs"):
        a = np.array([r["parents"][q] for r in res])
        b = np.array([r["clones"][q] for r in res])
        d = b - a
        n = len(d)
        sd = float(d.std(ddof=1)) if n > 1 else float("nan")
        spread = (lambda x: float(x.std(ddof=1))) if n > 1 else (lambda x: float("nan"))
        t = float(d.mean() / (sd / math.sqrt(n))) if n > 1 and sd > 0 else float("nan")
        if n > 1 and sd > 0:  # paired t test: the 95 % interval of the mean difference, its p-value
            from scipy import stats as st

            half = float(st.t.ppf(0.975, n - 1)) * sd / math.sqrt(n)
            ci = (float(d.mean()) - half, float(d.mean()) + half)
            p_value = float(2.0 * st.t.sf(abs(t), n - 1))
        else:
            ci, p_value = (float("nan"), float("nan")), float("nan")
        stats[q] = {
            "parents": (float(a.mean()), spread(a)),
            "clones": (float(b.mean()), spread(b)),
            "difference": (float(d.mean()), sd),
            "t": t,
            "ci95": ci,
            "p_value": p_value,
            "n": n,
        }
    return {"config": cfg, "seeds": res, "stats": stats}


def summary(out: dict) -> str:
    cfg = out["config"]
    lines = [
        f"{cfg['dim']}D, {cfg['n_grains']} grains from {cfg['n_parents']} parents / {cfg['n_clones']} "
        f"PCA clones, {100 * cfg['axial_strain']:.0f} % axial strain, seeds {list(cfg['seeds'])}"
    ]
    for r in out["seeds"]:
        pa, cl = r["parents"], r["clones"]
        lines.append(
            f"  seed {r['seed']}: parents Phi_peak {pa['phi_peak']:.2f} Phi_cs {pa['phi_cs']:.2f} "
            f"(peak passed {pa['peak_reached']}, CS found {pa['cs_found']}) | clones Phi_peak "
            f"{cl['phi_peak']:.2f} Phi_cs {cl['phi_cs']:.2f} (peak passed {cl['peak_reached']}, CS found "
            f"{cl['cs_found']}); {r['seconds']:.0f} s"
        )
    for q, s in out["stats"].items():
        (pm, ps), (cm, cs), (dm, ds) = s["parents"], s["clones"], s["difference"]
        lines.append(
            f"{q}: parents {pm:.2f} +- {ps:.2f}, clones {cm:.2f} +- {cs:.2f}, "
            f"clones - parents {dm:+.2f} +- {ds:.2f} deg, 95 % CI [{s['ci95'][0]:+.2f}, {s['ci95'][1]:+.2f}] "
            f"(t = {s['t']:.2f}, p = {s['p_value']:.2g}, {s['n']} seeds)"
        )
    for kind in ("parents", "clones"):
        n_pk = sum(r[kind]["peak_reached"] for r in out["seeds"])
        n_cs = sum(r[kind]["cs_found"] for r in out["seeds"])
        lines.append(
            f"{kind}: peak passed in {n_pk} of {len(out['seeds'])} RVEs, critical state found in {n_cs}"
        )
    return "\n".join(lines)


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--dim", type=int, default=2)
    ap.add_argument("--seeds", type=int, default=3)
    ap.add_argument("--workers", type=int, default=1)
    ap.add_argument("--n-grains", type=int, default=None, help="grains per RVE (full default: 2D 400, 3D 64)")
    ap.add_argument("--axial-strain", type=float, default=None, help="full default 0.25 (2D), 0.20 (3D)")
    ap.add_argument("--inertial-number", type=float, default=None, help="full default 2e-3 (2D), 1e-3 (3D)")
    a = ap.parse_args()
    cfg = setup(dim=a.dim, seeds=range(a.seeds))
    if a.inertial_number is not None:
        cfg["inertial_number"] = a.inertial_number
    if a.n_grains is not None:
        cfg["n_grains"] = a.n_grains
    if a.axial_strain is not None:  # the same strain per increment as the full size
        cfg["increments"] = max(1, round(cfg["increments"] * a.axial_strain / cfg["axial_strain"]))
        cfg["axial_strain"] = a.axial_strain
    print(summary(run(cfg, workers=a.workers)))
