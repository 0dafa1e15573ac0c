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

**Why clones differ (2D).** ``--kinds parents,clones,matched_parents,radial_parents`` adds, at
the same seeds, two more RVEs built from the parents (see ``DERIVED_KINDS``): the parents with the
clones' mean radius spectrum (each parent's Fourier mode k of R(theta) on the 64-angle cloning
mesh scaled by sqrt(P_clones(k) / P_parents(k)), its phases kept), and the control, the parents
rebuilt from their unscaled radius fields by the same :func:`rve.grains.radial_levelset`. If the
clones are weaker because they are smoother, the first is as weak as the clones and the control
as strong as the parents.

**Sizes.** The smoke size (``FEMDEM_SMOKE=1``, or ``setup(smoke=True)``) is a test that the chain
runs: 2D 60 grains to 12 % axial strain, 3D 32 grains to 3 %; at that size a 2D sample mostly
passes its peak but does not reach a critical state, a 3D one does not pass its peak. The
default full size (2D 400 grains to 25 % at inertial number 2e-3, 3D 64 grains to 20 %) was not
run: on the shared machine it would have taken hours. The runs of docs/morphology.md ("Clones
against parents, mechanically") and their commands are in its blocks ``clones-vs-parents-2d`` and
``clones-vs-parents-3d``, which ``--write NAME`` regenerates (``--json FILE`` saves a run,
``--from-json FILE...`` rewrites the block from saved runs, e.g. seeds run one at a time with
``--first-seed``).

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
        radial_levelset,
        select_clones,
        synthetic_parents,
    )
    from rve.grains.dna import _as_descriptors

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
    out = {"parents": list(parents), "clones": list(cs.levelsets), "report": mutation_report(dna, cs)}
    extra = [k for k in cfg.get("kinds", KINDS) if k in DERIVED_KINDS]
    if extra and cfg["dim"] != 2:
        raise ValueError(f"kinds: {extra} are 2D only; allowed in 3D: {KINDS}")
    if cfg["dim"] == 2:
        rp = np.array([d.radius_field for d in dna.descriptors])
        rc = np.array([d.radius_field for d in cs.descriptors])
        gain = spectrum_gain(rp, rc)
        out["spectrum_gain"] = gain
        for k in extra:
            g = gain if k == "matched_parents" else np.ones_like(gain)
            out[k] = [
                radial_levelset(filtered_radii(r, g), dna.mesh, cells_across=cfg["cells_across"]) for r in rp
            ]
        out["spectra"] = {"parents": full_spectrum(rp), "clones": full_spectrum(rc)}
        for k in extra:
            out["spectra"][k] = full_spectrum(
                np.array([d.radius_field for d in _as_descriptors(out[k], dna.mesh, None, k)])
            )
    return out


KINDS = ("parents", "clones")
DERIVED_KINDS = ("matched_parents", "radial_parents")
"""2D only, for the cause of the clones' weakness: ``matched_parents`` are the parents' radius fields
(on the cloning mesh) with each Fourier mode k >= 1 scaled by :func:`spectrum_gain`, so that their
mean power per mode is the clones'; ``radial_parents`` the same fields unscaled (gain 1), rebuilt
the same way (:func:`rve.grains.radial_levelset`): the control for the radial representation."""


def full_spectrum(radii: np.ndarray) -> np.ndarray:
    """Mean power per Fourier mode k = 0..M/2 of the normalised radius fields r = R / mean R - 1
    (rows of ``radii``), as :func:`rve.grains.radius_spectrum` computes it for k = 1..8."""
    r = radii / radii.mean(axis=1, keepdims=True) - 1.0
    c = np.fft.rfft(r, axis=1) / r.shape[1]
    return np.mean(2.0 * np.abs(c) ** 2, axis=0)


def spectrum_gain(parents_radii: np.ndarray, clones_radii: np.ndarray) -> np.ndarray:
    """Per-mode amplitude gain sqrt(P_clones(k) / P_parents(k)) (k = 0..M/2; 1 at k = 0, the mean):
    multiplying every parent's mode k by it gives the parents' set the clones' mean spectrum."""
    pp, pc = full_spectrum(parents_radii), full_spectrum(clones_radii)
    g = np.sqrt(np.divide(pc, pp, out=np.ones_like(pp), where=pp > 0))
    g[0] = 1.0
    return g


def filtered_radii(radii: np.ndarray, gain: np.ndarray) -> np.ndarray:
    """One radius field with its Fourier mode k scaled by gain[k] (its own phases kept)."""
    c = np.fft.rfft(np.asarray(radii, dtype=np.float64)) * gain
    return np.fft.irfft(c, n=len(radii))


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
    if "spectra" in gs:
        out["spectra"] = gs["spectra"]
    for kind in cfg.get("kinds", KINDS):
        t1 = time.perf_counter()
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
            "seconds": time.perf_counter() - t1,
        }
    out["seconds"] = time.perf_counter() - t0
    return out


def _job(args):
    cfg, seed = args
    return one_seed(cfg, seed)


def paired_stats(a, b) -> dict:
    """Mean +- sd of a ("parents": the base) and b ("other") over the seeds and of the paired
    difference b - a, with its 95 %
    confidence interval, t statistic and two-sided p-value (paired t test)."""
    a, b = np.asarray(a, dtype=np.float64), np.asarray(b, dtype=np.float64)
    d = b - a
    n = len(d)
    sd = float(d.std(ddof=1)) if n > 1 else float("nan")
    spread = (lambda x: float(x.std(ddof=1))) if n > 1 else (lambda x: float("nan"))
    t = float(d.mean() / (sd / math.sqrt(n))) if n > 1 and sd > 0 else float("nan")
    if n > 1 and sd > 0:
        from scipy import stats as st

        half = float(st.t.ppf(0.975, n - 1)) * sd / math.sqrt(n)
        ci = (float(d.mean()) - half, float(d.mean()) + half)
        p_value = float(2.0 * st.t.sf(abs(t), n - 1))
    else:
        ci, p_value = (float("nan"), float("nan")), float("nan")
    return {
        "parents": (float(a.mean()), spread(a)),
        "other": (float(b.mean()), spread(b)),
        "difference": (float(d.mean()), sd),
        "t": t,
        "ci95": ci,
        "p_value": p_value,
        "n": n,
    }


def pairs_of(kinds) -> list[tuple[str, str]]:
    """The compared pairs (base, kind): every kind against the parents; with the radial control,
    also the clones and the spectrum-matched parents against it (the representation alike, so
    what remains is the shape, and the spectrum alone)."""
    out = [("parents", k) for k in kinds if k != "parents"]
    if "radial_parents" in kinds:
        out += [("radial_parents", k) for k in ("clones", "matched_parents") if k in kinds]
    return out


def _stats(cfg, res) -> dict:
    """stats[(base, kind)][q]: the pairs of :func:`pairs_of`, kind - base, q = phi_peak, phi_cs."""
    return {
        (a, b): {
            q: paired_stats([r[a][q] for r in res], [r[b][q] for r in res]) for q in ("phi_peak", "phi_cs")
        }
        for a, b in pairs_of(list(cfg.get("kinds", KINDS)))
    }


def run(cfg: dict | None = None, workers: int = 1) -> dict:
    from rve.diagnostics import parallel_map

    cfg = setup() if cfg is None else cfg
    res = parallel_map(_job, [(cfg, s) for s in cfg["seeds"]], workers)
    return {"config": cfg, "seeds": res, "stats": _stats(cfg, res)}


def summary(out: dict) -> str:
    cfg = out["config"]
    kinds = list(cfg.get("kinds", KINDS))
    lines = [
        f"{cfg['dim']}D, {cfg['n_grains']} grains from {cfg['n_parents']} parents / {cfg['n_clones']} "
        f"PCA clones, {100 * cfg['axial_strain']:.0f} % axial strain, seeds {list(cfg['seeds'])}, "
        f"RVEs {kinds}"
    ]
    for r in out["seeds"]:
        parts = [
            f"{k} Phi_peak {r[k]['phi_peak']:.2f} Phi_cs {r[k]['phi_cs']:.2f} (peak passed "
            f"{r[k]['peak_reached']}, CS found {r[k]['cs_found']}, {r[k]['seconds']:.0f} s)"
            for k in kinds
        ]
        lines.append(f"  seed {r['seed']}: " + " | ".join(parts) + f"; {r['seconds']:.0f} s")
    for (base, k), sk in out["stats"].items():
        for q, s in sk.items():
            (pm, ps), (cm, cs), (dm, ds) = s["parents"], s["other"], s["difference"]
            lines.append(
                f"{q}: {base} {pm:.2f} +- {ps:.2f}, {k} {cm:.2f} +- {cs:.2f}, {k} - {base} {dm:+.2f} +- "
                f"{ds:.2f} deg, 95 % CI [{s['ci95'][0]:+.2f}, {s['ci95'][1]:+.2f}] (t = {s['t']:.2f}, "
                f"p = {s['p_value']:.2g}, {s['n']} seeds)"
            )
    for kind in kinds:
        n_pk = sum(r[kind]["peak_reached"] for r in out["seeds"])
        n_cs = sum(r[kind]["cs_found"] for r in out["seeds"])
        lines.append(
            f"{kind}: peak passed in {n_pk} of {len(out['seeds'])} RVEs, critical state found in {n_cs}"
        )
    if "spectra" in out["seeds"][0]:
        lines.append("mean radius power per mode relative to the parents' (%, mean +- sd over the seeds):")
        for k in kinds[1:]:
            m, e = relative_spectrum(out["seeds"], k, range(1, 9))
            lines.append(f"  {k}, modes 1-8: " + " / ".join(f"{a:+.0f} +- {b:.0f}" for a, b in zip(m, e)))
    return "\n".join(lines)


SPECTRUM_MODES = (2, 3, 4, 6, 8)


def relative_spectrum(res, kind, modes):
    """Mean and sd over the seeds of 100 (P_kind(k) / P_parents(k) - 1) at the modes k."""
    k = list(modes)
    rel = np.array([100.0 * (r["spectra"][kind][k] / r["spectra"]["parents"][k] - 1.0) for r in res])
    sd = rel.std(axis=0, ddof=1) if len(rel) > 1 else np.full(len(k), np.nan)
    return rel.mean(axis=0), sd


def command_of(cfg: dict) -> str:
    """The command line that runs ``cfg`` (the doc block's)."""
    seeds = list(cfg["seeds"])
    first = f" --first-seed {seeds[0]}" if seeds[0] else ""
    kinds = list(cfg.get("kinds", KINDS))
    extra = f" --kinds {','.join(kinds)}" if kinds != list(KINDS) else ""
    return (
        f"python examples/clones_vs_parents.py --dim {cfg['dim']} --seeds {len(seeds)}{first} "
        f"--n-grains {cfg['n_grains']} --axial-strain {cfg['axial_strain']:g} "
        f"--inertial-number {cfg['inertial_number']:g}{extra}"
    )


DOC = os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "docs", "morphology.md")
LABEL = {
    "parents": "parents",
    "clones": "clones",
    "matched_parents": "parents, clones' spectrum",
    "radial_parents": "parents, radial",
}


def _fmt(x, flag_cs, flag_peak):
    note = []
    if flag_cs:
        note.append("CS found")
    if not flag_peak:
        note.append("not past its peak")
    return f"{x:.2f}" + (f" ({', '.join(note)})" if note else "")


def doc_block(out: dict, command: str) -> str:
    """The doc block of docs/morphology.md for one run: the per-seed table, the paired
    differences, the peak / critical-state counts, the spectra, the machine's load and times."""
    cfg, res = out["config"], out["seeds"]
    kinds = list(cfg.get("kinds", KINDS))
    cs_name = "Φ_cs" if cfg["dim"] == 2 else "Φ_end"
    head = " | ".join(f"{LABEL[k]} Φ_peak | {LABEL[k]} {cs_name}" for k in kinds)
    lines = [
        f"{cfg['dim']}D, {len(res)} seeds, {cfg['n_grains']} grains from {cfg['n_parents']} parents / "
        f"{cfg['n_clones']} clones, {100 * cfg['axial_strain']:.0f} % axial strain, inertial number "
        f"{cfg['inertial_number']:g}; `{command}`; {min(r['seconds'] for r in res):.0f}-"
        f"{max(r['seconds'] for r in res):.0f} s per seed, load up to {out.get('load', float('nan')):.1f} "
        f"(the 1-min average at the start of a run; {os.cpu_count()} cores). Generated by the script's "
        "`--write`.",
        "",
        f"| seed | {head} |",
        "|---" * (1 + 2 * len(kinds)) + "|",
    ]
    for r in res:
        cells = []
        for k in kinds:
            x = r[k]
            cells.append(_fmt(x["phi_peak"], False, x["peak_reached"]))
            cells.append(_fmt(x["phi_cs"], x["cs_found"], True))
        lines.append(f"| {r['seed']} | " + " | ".join(cells) + " |")
    means = []
    for k in kinds:
        for q in ("phi_peak", "phi_cs"):
            v = np.array([r[k][q] for r in res])
            means.append(f"{v.mean():.2f} ± {v.std(ddof=1) if len(v) > 1 else float('nan'):.2f}")
    lines.append("| mean ± sd | " + " | ".join(means) + " |")
    lines.append("")
    for (base, k), sk in out["stats"].items():
        for q, s in sk.items():
            (dm, ds), (lo, hi) = s["difference"], s["ci95"]
            qn = "Φ_peak" if q == "phi_peak" else cs_name
            lines.append(
                f"- {qn}: {LABEL[k]} − {LABEL[base]} = {dm:+.2f} ± {ds:.2f} deg, 95 % CI {lo:+.2f} to "
                f"{hi:+.2f}, p = {s['p_value']:.2g} ({s['n']} seeds, paired t test)."
            )
    counts = []
    for k in kinds:
        n_pk = sum(r[k]["peak_reached"] for r in res)
        n_cs = sum(r[k]["cs_found"] for r in res)
        counts.append(f"{LABEL[k]} {n_pk} / {n_cs}")
    lines.append(
        f"- Past the peak / critical-state window found, of {len(res)} RVEs: " + "; ".join(counts) + "."
    )
    if "spectra" in res[0]:
        parts = []
        for k in kinds[1:]:
            m, e = relative_spectrum(res, k, SPECTRUM_MODES)
            parts.append(f"{LABEL[k]} " + " / ".join(f"{a:+.0f} ± {b:.0f}" for a, b in zip(m, e)))
        lines.append(
            "- Mean radius power relative to the parents' (radius fields on the 64-angle cloning mesh), "
            f"modes {' / '.join(map(str, SPECTRUM_MODES))}, % (mean ± sd over the seeds): "
            + "; ".join(parts)
            + "."
        )
    return "\n".join(lines)


SHAPE_QUANTITIES = ("equivalent_diameter", "aspect_ratio", "roundness", "sphericity", "volume_surface_ratio")
SHAPE_MODES = (2, 3, 4, 6, 8, 12, 16, 24, 32)


def shapes(cfg: dict) -> dict:
    """No RVE: per seed, each kind's signed error of the mean of SHAPE_QUANTITIES against the
    parents (100 (kind mean / parents' mean - 1), from :func:`rve.grains.mutation_report`) and its
    radius spectrum (:func:`full_spectrum`), for the kinds of ``cfg``."""
    from rve.grains import mutation_report

    res = []
    for seed in cfg["seeds"]:
        gs = grain_sets(cfg, seed)
        r = {"seed": seed, "spectra": gs["spectra"], "errors": {}}
        for k in cfg.get("kinds", KINDS)[1:]:
            rows = mutation_report(gs["parents"], gs[k], quantities=SHAPE_QUANTITIES).rows
            r["errors"][k] = {q: 100.0 * (rows[q]["clone_mean"] / rows[q]["parent_mean"] - 1.0) for q in rows}
        res.append(r)
    return {"config": cfg, "seeds": res}


def shapes_block(out: dict, command: str) -> str:
    """The doc block of :func:`shapes`: mean +- sd over the seeds of each kind's errors and spectrum."""
    cfg, res = out["config"], out["seeds"]
    kinds = list(cfg.get("kinds", KINDS))[1:]
    lines = [
        f"{cfg['dim']}D, {len(res)} seeds, {cfg['n_parents']} parents per seed; `{command}`. Signed error "
        "of the set's mean against the parents', %, mean ± sd over the seeds. Generated by the script's "
        "`--write`.",
        "",
        "| quantity | " + " | ".join(LABEL[k] for k in kinds) + " |",
        "|---" * (1 + len(kinds)) + "|",
    ]

    def ms(v):
        v = np.asarray(v)
        return f"{v.mean():+.1f} ± {v.std(ddof=1) if len(v) > 1 else float('nan'):.1f}"

    for q in SHAPE_QUANTITIES:
        lines.append(
            f"| {q.replace('_', ' ')} | "
            + " | ".join(ms([r["errors"][k][q] for r in res]) for k in kinds)
            + " |"
        )
    for m in SHAPE_MODES:
        row = []
        for k in kinds:
            a, e = relative_spectrum(res, k, (m,))
            row.append(f"{a[0]:+.0f} ± {e[0]:.0f}")
        lines.append(f"| radius power, mode {m} | " + " | ".join(row) + " |")
    return "\n".join(lines)


def _jsonable(out: dict) -> dict:
    """The run without its series and reports (what the doc block needs), for --json / --from-json."""
    res = []
    for r in out["seeds"]:
        q = {"seed": r["seed"], "seconds": r["seconds"]}
        if "spectra" in r:
            q["spectra"] = {k: [float(x) for x in v] for k, v in r["spectra"].items()}
        for k in out["config"].get("kinds", KINDS):
            q[k] = {a: b for a, b in r[k].items() if a != "series"}
        res.append(q)
    cfg = {k: (list(v) if isinstance(v, tuple) else v) for k, v in out["config"].items()}
    return {"config": cfg, "seeds": res, "load": out.get("load")}


def _from_json(path: str) -> dict:
    import json

    with open(path) as fh:
        d = json.load(fh)
    for r in d["seeds"]:
        if "spectra" in r:
            r["spectra"] = {k: np.asarray(v) for k, v in r["spectra"].items()}
    d["stats"] = _stats(d["config"], d["seeds"])
    return d


if __name__ == "__main__":
    import json

    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--dim", type=int, default=2)
    ap.add_argument("--seeds", type=int, default=3)
    ap.add_argument("--first-seed", type=int, default=0, help="seeds first-seed .. first-seed + seeds - 1")
    ap.add_argument("--workers", type=int, default=1)
    ap.add_argument("--n-grains", type=int, default=None, help="grains per RVE (full default: 2D 400, 3D 64)")
    ap.add_argument("--axial-strain", type=float, default=None, help="full default 0.25 (2D), 0.20 (3D)")
    ap.add_argument("--inertial-number", type=float, default=None, help="full default 2e-3 (2D), 1e-3 (3D)")
    ap.add_argument(
        "--kinds",
        default=",".join(KINDS),
        help=f"RVEs per seed, comma-separated, 'parents' first, of {KINDS + DERIVED_KINDS} (last two: 2D)",
    )
    ap.add_argument("--json", default=None, help="also save the results (no series) to this JSON file")
    ap.add_argument("--from-json", nargs="+", default=None, help="no run: read the results of --json file(s)")
    ap.add_argument(
        "--shapes-only", action="store_true", help="no RVE: the kinds' shape errors and spectra (2D block)"
    )
    ap.add_argument("--write", default=None, help="rewrite this doc block of docs/morphology.md")
    a = ap.parse_args()
    kinds = tuple(k.strip() for k in a.kinds.split(",") if k.strip())
    allowed = KINDS + DERIVED_KINDS
    if (
        not kinds
        or kinds[0] != "parents"
        or any(k not in allowed for k in kinds)
        or len(set(kinds)) != len(kinds)
    ):
        sys.exit(f"--kinds: {a.kinds!r}; allowed: 'parents' first, then distinct names of {allowed}")
    if a.shapes_only:
        cfg = setup(dim=a.dim, seeds=range(a.first_seed, a.first_seed + a.seeds))
        cfg["kinds"] = kinds
        text = shapes_block(
            shapes(cfg),
            f"python examples/clones_vs_parents.py --dim {a.dim} --seeds {a.seeds} "
            f"--kinds {','.join(kinds)} --shapes-only",
        )
        print(text)
        if a.write:
            from rve.util.docblock import replace_doc_block

            replace_doc_block(DOC, a.write, text)
            print(f"wrote block {a.write} of {DOC}")
        sys.exit(0)
    if a.from_json:  # several files of the same configuration (e.g. seeds run apart): one run
        parts = [_from_json(p) for p in a.from_json]
        out = parts[0]
        for q in parts[1:]:
            out["seeds"] += q["seeds"]
        out["seeds"].sort(key=lambda r: r["seed"])
        out["config"]["seeds"] = [r["seed"] for r in out["seeds"]]
        out["stats"] = _stats(out["config"], out["seeds"])
        out["load"] = max(q.get("load") or float("nan") for q in parts)
    else:
        cfg = setup(dim=a.dim, seeds=range(a.first_seed, a.first_seed + a.seeds))
        cfg["kinds"] = kinds
        if a.inertial_number is not None:
            cfg["inertial_number"] = a.inertial_number
        if a.n_grains is not None:
            cfg["n_grains"] = a.n_grains
        if a.axial_strain is not None:  # the same strain per increment as the full size
            cfg["increments"] = max(1, round(cfg["increments"] * a.axial_strain / cfg["axial_strain"]))
            cfg["axial_strain"] = a.axial_strain
        load = os.getloadavg()[0]
        out = run(cfg, workers=a.workers)
        out["load"] = load
        if a.json:
            with open(a.json, "w") as fh:
                json.dump(_jsonable(out), fh, indent=1)
    print(summary(out))
    if a.write:
        cmd = command_of(out["config"])
        from rve.util.docblock import replace_doc_block

        replace_doc_block(DOC, a.write, doc_block(out, cmd))
        print(f"wrote block {a.write} of {DOC}")
