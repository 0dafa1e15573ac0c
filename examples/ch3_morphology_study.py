"""Grain morphology and the critical state (thesis Chapter 3, Sec. 3.4, Figs. 3.7-3.9 / 4.2-4.4).

The thesis takes 2D grains placed on the sphericity-roundness chart of Cho et al. (Fig. 3.6),
brings a sample of each to critical state under the pressures 8.7, 21.7, 43.5, 87, 174, 348 and
696 kPa, fits the critical state line (CSL) e = Gamma - lambda log10(p / p_ref) through the
critical states (Gamma at p_ref = 1.78 Pa, "close enough to the e axis"), and plots the three
critical-state parameters lambda, Gamma and the critical-state friction angle Phi_cs against the
regularity rho = (S + R) / 2. Its finding: **all three decrease as the regularity grows**, for
idealized as for real grains. For the idealized grains, from rho = 0.2 to 0.9: lambda 0.038 ->
0.025, Gamma 0.43 -> 0.36, Phi_cs 27 -> 16 degrees.

Here (idealized grains only; no scans of the real ones are at hand):

1. each shape is :func:`rve.grains.chart_shape` (a stretched regular polygon rounded by a
   Minkowski offset: prescribed S and R, exact signed distance); S, R and rho are then measured on
   the level set with :mod:`rve.grains` (Eq. 3.1, Cho et al.'s roundness) and those are the
   values plotted;
2. one periodic 2D sample per shape and packing seed (equivalent diameters uniform in 0.7-1.3, so discs do not
   crystallize; the volumetric contact law of LS-DEM, k_n = k_t = 3000 p_ref / d, mu = 0.5) is
   generated and consolidated isotropically to p_ref = 100 with compaction friction 0.1 (stress
   within 2 %, unbalanced-force ratio below 0.1: angular grains at k_n / p = 3000 jitter about
   0.05 and never reach the engine's default 0.02);
3. for each pressure of the thesis' list scaled so that 87 kPa maps to 100 scene units
   (:func:`rve.diagnostics.csl_pressures`), the sample is re-consolidated to that pressure and
   sheared in drained biaxial compression (:func:`rve.diagnostics.run_biaxial`, lateral stress
   held) far into the critical state; the strain rate is scaled with sqrt(p) so that the
   inertial number I = rate d sqrt(rho_s / p) is the same (2e-3 at full size) at every pressure
   (this is why the sweep is written out here rather than through
   :func:`rve.diagnostics.critical_state_line`, which shears every pressure at one rate);
4. the critical state (p_cs, e_cs, Phi_cs) of each test is read by
   :func:`rve.diagnostics.summarize_test` (critical-state window, or the last quarter of the test),
   the CSL is fitted by :func:`rve.diagnostics.fit_csl`; Phi_cs of a shape is the mean over its
   pressures; Gamma is given at the thesis' reference (1.78 Pa scaled, 2.05e-3 scene units) and,
   better conditioned, as e_cs at p = 100 (``e_100``);
5. each seed is its own sample of every shape (packing seeds ``seeds``); lambda, Gamma, e_100 and
   Phi_cs of a shape are the means over its seeds with their seed standard deviation. Each is
   fitted linearly against rho (``scipy.stats.linregress``) through every (shape, seed) sample
   and through the shapes' seed means; the slope comes with its 95 % confidence interval
   (``CONFIDENCE``) and the p-value of "slope = 0", and a trend counts as established when both
   fits give p < 0.05 with one sign (the shape means carry each shape's own departure from a
   line, which no number of seeds removes, so they are the stricter test).

**The documented number**: ``phi_cs_drop``, Phi_cs of the least regular shape minus that of the
most regular one (degrees; mean over the seeds; the thesis' idealized grains: about 27 - 16 = 11
over rho 0.2-0.9). The run of docs/morphology.md (6 shapes x 3 seeds x the 5 pressures 50-800,
80 grains, 20 % axial strain, inertial number 4e-3, 90 tests, 956 s in 2 processes on a loaded
machine)::

    python examples/ch3_morphology_study.py OUT --seeds 3 --n 80 --pressures 50,100,200,400,800 \
        --axial-strain 0.2 --inertial-number 4e-3 --increments 20 --workers 2 --write docs/morphology.md

gives phi_cs_drop = 13.8 +- 1.0 degrees (3 seeds), and lambda, Gamma and Phi_cs decrease with rho
at 95 % confidence (e_cs at p = 100 does not); the tables are in docs/morphology.md. The default
full size (``setup()``: 200 grains, the thesis' 7 pressures, 25 % at inertial number 2e-3, 3
seeds, 126 tests) was not run on the current code: on the shared machine it would have taken
hours. Smoke size (``FEMDEM_SMOKE=1``: the least and most regular shapes, the pressures 50 and
200, 80 grains, 20 % axial strain, seed 0; about 16 s alone, 110 s on the loaded machine): 11.9
degrees; over seeds 0-2 11.7 +- 1.6 (their tests are the full run's tests at those shapes and
pressures: ``python benchmarks/smoke_seed_scatter.py ch3-json``), and
``tests/examples/test_ch3_morphology_study.py`` asserts the smoke numbers within 4 sd of that
scatter. The smoke size does not resolve lambda (two pressures; its sign flips between seeds).

Run it: ``python examples/ch3_morphology_study.py [out_dir]`` (writes ch3_morphology_study.png
and .json), or ``FEMDEM_SMOKE=1 python examples/ch3_morphology_study.py``.
"""

from __future__ import annotations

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
from rve import diagnostics as D
from rve import grains as M
from rve.contact import ContactLaw
from rve.geometry import GrainTemplate, pack_templates
from rve.grains import chart_shape
from rve.packing import PackingSpec, SizeDistribution, consolidate, generate
from rve.util.docblock import replace_doc_block

# phi_cs_drop [deg] at the smoke size: mean +- 4 sd of seeds 0-2 (11.68 +- 1.59; the scatter is
# printed by benchmarks/smoke_seed_scatter.py ch3-json; tests/examples/test_ch3_morphology_study.py)
SMOKE_RANGE = (5.3, 18.0)
P_REF = 100.0  # scene pressure that stands for 87 kPa
THESIS_P_REF = 1.78e-3 * P_REF / 87.0  # the thesis' 1.78 Pa, scaled like the pressures
# the thesis' idealized grains, Sec. 3.4: (rho, lambda, Gamma, Phi_cs) at the ends of its fits
THESIS_IDEAL = {"rho": (0.2, 0.9), "lambda": (0.038, 0.025), "Gamma": (0.43, 0.36), "Phi_cs": (27.0, 16.0)}
# (sphericity, roundness) targets across the chart, regularity 0.3 ... 1.0
FULL_SHAPES = ((0.5, 0.1), (0.7, 0.3), (0.5, 0.7), (0.9, 0.5), (0.9, 0.9), (1.0, 1.0))
SMOKE_SHAPES = ((0.5, 0.1), (1.0, 1.0))
_BASE: dict = {}  # (shape index, seed) -> (cell, snapshot at p_ref), in the process that runs its tests


def setup(smoke: bool | None = None, seeds=None, workers: int | None = None, **overrides) -> dict:
    """Configuration; ``seeds`` (packing seeds, one sample per shape and seed), ``workers`` and any
    other key of the configuration (``n``, ``pressures``, ``axial_strain``, ``inertial_number``,
    ...) given as a keyword override the size's defaults (smoke: seed 0; full: seeds 0, 1, 2)."""
    from rve.util.smoke import smoke_requested

    smoke = smoke_requested(smoke)
    common = {
        "p_ref": P_REF,
        "mu": 0.5,
        "compaction_mu": 0.1,
        "stiffness_ratio": 3000.0,
        "d_low": 0.7,
        "d_high": 1.3,
        "initial_solid_fraction": 0.2,
        "cells_across": 32,
        "local_damping": 0.3,
        "reconsolidation_gain": 0.01,
        "consolidation_tol": 0.02,
        "unbalanced_tol": 0.1,
        # 50 checks (10000 steps) without a new low of the unbalanced-force ratio, stress on
        # target: accept the state as stalled (counted in the output) instead of failing at
        # max_steps; angular grains at low p (k_n / p = 30000) can chatter there for good
        "stall_checks": 50,
    }
    if smoke:
        cfg = {
            **common,
            "seeds": (0,),
            "shapes": SMOKE_SHAPES,
            "pressures": (50.0, 200.0),
            "n": 80,
            "axial_strain": 0.20,
            "increments": 20,
            "inertial_number": 4e-3,
            "workers": 1,
        }
    else:
        cfg = {
            **common,
            "seeds": (0, 1, 2),
            "shapes": FULL_SHAPES,
            "pressures": D.csl_pressures(P_REF),
            "n": 200,
            "axial_strain": 0.25,
            "increments": 50,
            "inertial_number": 2e-3,
            "workers": int(os.environ.get("FEMDEM_WORKERS", "1")),
        }
    if seeds is not None:
        cfg["seeds"] = tuple(int(x) for x in seeds)
    for key, v in overrides.items():
        if key not in cfg:
            raise ValueError(f"setup: unknown configuration key {key!r}; allowed: {sorted(cfg)}")
        if v is not None:
            cfg[key] = type(cfg[key])(v) if not isinstance(cfg[key], tuple) else tuple(v)
    if workers is not None:
        cfg["workers"] = int(workers)
    return cfg


def grain(sphericity: float, roundness: float, cells_across: int):
    """The chart shape, its template (body frame, nodes at 0.08 d) and its measured descriptors."""
    ls = chart_shape(sphericity, roundness, cells_across=cells_across)
    # exact level sets: no noise to smooth away, so the corners are resolved at one grid spacing
    # (the default smoothing, 0.15 r_in, is for segmented images and reads the R = 0.1 corners
    # of the least regular shape as 0.23)
    desc = M.describe(ls, smoothing=0.0)
    return ls, GrainTemplate.from_levelset(ls, name=f"S{sphericity}_R{roundness}"), desc


def _law(cfg) -> ContactLaw:
    d_mean = 0.5 * (cfg["d_low"] + cfg["d_high"])
    kn = cfg["stiffness_ratio"] * cfg["p_ref"] / d_mean  # volumetric law: force / length^2 (2D)
    return ContactLaw("volumetric", kn=kn, kt=kn, mu=cfg["mu"], restitution=0.5)


def _consolidate(cell, p, cfg, servo_gain=0.1) -> dict:
    out = consolidate(
        cell,
        p,
        compaction_mu=cfg["compaction_mu"],
        tol=cfg["consolidation_tol"],
        unbalanced_tol=cfg["unbalanced_tol"],
        max_steps=600000,
        servo_gain=servo_gain,
        stall_checks=cfg.get("stall_checks"),
    )
    cell.strain[:] = 0.0
    return out


def prepare(cfg: dict, k: int, template, seed: int = 0) -> dict:
    """Generate (packing seed ``seed``) and consolidate shape k's sample at p_ref; keep it (and a
    snapshot) in _BASE[(k, seed)]."""
    spec = PackingSpec(
        n=cfg["n"],
        sizes=SizeDistribution("uniform", low=cfg["d_low"], high=cfg["d_high"]),
        seed=seed,
        initial_solid_fraction=cfg["initial_solid_fraction"],
        aspect=(1.0, 1.0),
    )
    cell = generate(
        pack_templates([template]), spec, _law(cfg), mode="periodic", local_damping=cfg["local_damping"]
    )
    t = time.perf_counter()
    summ = _consolidate(cell, cfg["p_ref"], cfg)
    summ["seconds"] = time.perf_counter() - t
    _BASE[(k, seed)] = (cell, cell.snapshot())
    return summ


def _one_test(job) -> dict:
    """Shape k, seed's sample at pressure p: re-consolidate from the p_ref state, shear to
    critical state."""
    k, seed, p, cfg = job
    cell, snap = _BASE[(k, seed)]
    cell.restore(snap)
    t = time.perf_counter()
    stalled, unbalanced = False, float("nan")
    if abs(p - cfg["p_ref"]) > 1e-9 * cfg["p_ref"]:
        c = _consolidate(cell, p, cfg, servo_gain=cfg["reconsolidation_gain"])  # jammed: a gentler servo
        stalled, unbalanced = bool(c["stalled"]), float(c["unbalanced_force"])
    d_mean = 0.5 * (cfg["d_low"] + cfg["d_high"])
    rate = cfg["inertial_number"] / d_mean * math.sqrt(p / 1.0)  # density 1: I = rate d sqrt(1 / p)
    s = D.run_biaxial(
        cell,
        p,
        cfg["axial_strain"],
        cfg["increments"],
        strain_rate=rate,
        names=("friction_angle", "strain", "void_ratio"),
    )
    summ = D.summarize_test(s)
    summ.update(
        pressure=p,
        seconds=time.perf_counter() - t,
        steps=int(round(s["time"][-1] / cell.sim.dt)),
        consolidation_stalled=stalled,
        consolidation_unbalanced=unbalanced,
    )
    if cfg.get("verbose"):
        print(
            f"  shape {k} seed {seed} p {p:.4g}: p_cs {summ['p_cs']:.4g} e_cs {summ['e_cs']:.4f} "
            f"Phi_cs {summ['phi_cv']:.2f} "
            f"(CS found {summ['cs_found']}), {summ['steps']} steps, {summ['seconds']:.0f} s",
            flush=True,
        )
    return {"summary": summ, "series": {k2: v for k2, v in s.items() if isinstance(v, np.ndarray)}}


#: two-sided confidence level of the slopes' intervals (and 1 - the significance level of a trend)
CONFIDENCE = 0.95


def _linear(x, y) -> dict:
    """Least-squares line y = slope x + intercept (scipy.stats.linregress) with the slope's
    two-sided ``CONFIDENCE`` interval (t distribution, n - 2 degrees of freedom) and the p-value
    of the null hypothesis slope = 0."""
    from scipy import stats

    x, y = np.asarray(x, float), np.asarray(y, float)
    n = len(x)
    if n < 3 or np.ptp(x) == 0:  # two points: the line goes through them, no uncertainty to give
        slope, icpt = np.polyfit(x, y, 1) if n == 2 and np.ptp(x) > 0 else (float("nan"), float("nan"))
        return {
            "slope": float(slope),
            "intercept": float(icpt),
            "r2": float("nan"),
            "n": n,
            "stderr": float("nan"),
            "ci": (float("nan"), float("nan")),
            "p_value": float("nan"),
        }
    r = stats.linregress(x, y)
    half = float(stats.t.ppf(0.5 + 0.5 * CONFIDENCE, n - 2)) * float(r.stderr)
    return {
        "slope": float(r.slope),
        "intercept": float(r.intercept),
        "r2": float(r.rvalue) ** 2,
        "n": n,
        "stderr": float(r.stderr),
        "ci": (float(r.slope) - half, float(r.slope) + half),
        "p_value": float(r.pvalue),
    }


QUANTITIES = ("lambda", "Gamma", "e_100", "Phi_cs")


def _sample(job) -> dict:
    """One (shape, seed) sample: generate and consolidate it at p_ref, then every pressure's test
    from that state (the unit of parallel work: the consolidated cell stays in its process)."""
    k, seed, cfg = job
    cons = prepare(cfg, k, _TEMPLATES[k], seed)
    tests = [_one_test((k, seed, float(p), cfg)) for p in cfg["pressures"]]
    del _BASE[(k, seed)]
    return {"consolidation": cons, "tests": tests}


_TEMPLATES: dict = {}  # shape index -> its GrainTemplate; filled before forking workers


def run(cfg: dict) -> dict:
    t0 = time.perf_counter()
    seeds = tuple(cfg["seeds"])
    shapes = []
    for k, (s_t, r_t) in enumerate(cfg["shapes"]):
        ls, tmpl, desc = grain(s_t, r_t, cfg["cells_across"])
        _TEMPLATES[k] = tmpl
        shapes.append(
            {
                "target": (s_t, r_t),
                "sphericity": desc.sphericity,
                "roundness": desc.roundness,
                "regularity": desc.regularity,
                "aspect_ratio": desc.aspect_ratio,
                "nodes": tmpl.n_nodes,
                "levelset": ls,
                "consolidation": {},
            }
        )
    t1 = time.perf_counter()
    units = [(k, seed, cfg) for k in range(len(shapes)) for seed in seeds]
    done = D.parallel_map(_sample, units, cfg["workers"])
    jobs, tests = [], []
    for (k, seed, _), res in zip(units, done):
        shapes[k]["consolidation"][seed] = res["consolidation"]
        jobs += [(k, seed, float(p), cfg) for p in cfg["pressures"]]
        tests += res["tests"]
    t2 = time.perf_counter()
    rows, points = [], []
    for k, sh in enumerate(shapes):
        per_seed = []
        for seed in seeds:
            summ = [t["summary"] for (kk, ss, _, _), t in zip(jobs, tests) if kk == k and ss == seed]
            pcs = np.array([s["p_cs"] for s in summ])
            ecs = np.array([s["e_cs"] for s in summ])
            phis = np.array([s["phi_cv"] for s in summ])
            fit = D.fit_csl(pcs, ecs, THESIS_P_REF)
            e100 = fit["Gamma"] - fit["lambda"] * math.log10(P_REF / THESIS_P_REF)
            one = {
                "shape": k,
                "seed": seed,
                "rho": sh["regularity"],
                "lambda": fit["lambda"],
                "Gamma": fit["Gamma"],
                "e_100": e100,
                "Phi_cs": float(np.mean(phis)),
                "csl_r2": fit["r2"],
                "p_cs": pcs,
                "e_cs": ecs,
                "phi_cs_each": phis,
                "cs_found": np.array([s["cs_found"] for s in summ]),
                "stalled": int(sum(s["consolidation_stalled"] for s in summ))
                + int(bool(sh["consolidation"][seed]["stalled"])),
                "e0_ref": sh["consolidation"][seed]["void_ratio"],
                "seconds": sh["consolidation"][seed]["seconds"] + sum(s["seconds"] for s in summ),
            }
            per_seed.append(one)
            points.append(one)
        row = {
            "shape": k,
            "S_target": sh["target"][0],
            "R_target": sh["target"][1],
            "S": sh["sphericity"],
            "R": sh["roundness"],
            "rho": sh["regularity"],
            "aspect_ratio": sh["aspect_ratio"],
            "nodes": sh["nodes"],
            "seeds": len(seeds),
            "per_seed": per_seed,
            # pooled over seeds (one sample of each seed, every pressure)
            "p_cs": np.concatenate([o["p_cs"] for o in per_seed]),
            "e_cs": np.concatenate([o["e_cs"] for o in per_seed]),
            "phi_cs_each": np.concatenate([o["phi_cs_each"] for o in per_seed]),
            "cs_found": np.concatenate([o["cs_found"] for o in per_seed]),
            "stalled": int(sum(o["stalled"] for o in per_seed)),
            "e0_ref": float(np.mean([o["e0_ref"] for o in per_seed])),
            "seconds": float(sum(o["seconds"] for o in per_seed)),
            "csl_r2": float(np.mean([o["csl_r2"] for o in per_seed])),
        }
        for q in QUANTITIES:  # mean over seeds and its seed standard deviation (ddof 1)
            v = np.array([o[q] for o in per_seed])
            row[q] = float(v.mean())
            row[q + "_std"] = float(v.std(ddof=1)) if len(v) > 1 else float("nan")
        # Phi_cs spread over the pressures (mean over seeds of the per-seed spread)
        row["Phi_cs_pressure_std"] = float(np.mean([np.std(o["phi_cs_each"]) for o in per_seed]))
        rows.append(row)
    order = np.argsort([r["rho"] for r in rows])
    rows = [rows[i] for i in order]
    rho = [r["rho"] for r in rows]
    # the trend: a line against rho through every (shape, seed) sample ("points"), and through the
    # shapes' seed means ("means": n = number of shapes; it carries the shapes' own departures
    # from a line, which no number of seeds removes, so it is the stricter test)
    trend = {q: _linear([o["rho"] for o in points], [o[q] for o in points]) for q in QUANTITIES}
    trend_means = {q: _linear(rho, [r[q] for r in rows]) for q in QUANTITIES}
    alpha = 1.0 - CONFIDENCE

    def verdict(q):
        # established: the slope differs from zero at the CONFIDENCE level through the samples and
        # (where there are three shapes or more) through the shape means, with one sign
        fits = [trend[q]] + ([trend_means[q]] if len(rows) > 2 else [])
        if all(f["p_value"] < alpha for f in fits):
            if all(f["slope"] < 0 for f in fits):
                return "decreases (established)"
            if all(f["slope"] > 0 for f in fits):
                return "increases (established)"
        return "not established"

    ends = {q: rows[-1][q] - rows[0][q] for q in QUANTITIES}
    cs_found = np.concatenate([r["cs_found"] for r in rows])
    drop_each = [
        next(o for o in rows[0]["per_seed"] if o["seed"] == s)["Phi_cs"]
        - next(o for o in rows[-1]["per_seed"] if o["seed"] == s)["Phi_cs"]
        for s in seeds
    ]
    return {
        "number": float(np.mean(drop_each)),
        "number_each_seed": drop_each,
        "rows": rows,
        "points": points,
        "trend": trend,
        "trend_means": trend_means,
        "verdict": {q: verdict(q) for q in QUANTITIES},
        "confidence": CONFIDENCE,
        "cs_found": (int(cs_found.sum()), int(cs_found.size)),
        "stalled_consolidations": int(sum(r["stalled"] for r in rows)),
        "most_minus_least_regular": ends,
        "decreasing": {q: trend[q]["slope"] < 0 for q in trend},
        "series": [t["series"] for t in tests],
        "jobs": [(k, seed, p) for k, seed, p, _ in jobs],
        "levelsets": [shapes[i]["levelset"] for i in order],
        "config": cfg,
        "seconds": {"shapes": t1 - t0, "samples_and_tests": t2 - t1, "total": t2 - t0},
    }


def save(out: dict, path: str):
    """The numbers of a run as JSON (for docs/morphology.md)."""

    def clean(v):
        if isinstance(v, dict):
            return {str(k): clean(x) for k, x in v.items()}
        if isinstance(v, (list, tuple)):
            return [clean(x) for x in v]
        if isinstance(v, np.ndarray):
            return v.tolist()
        if isinstance(v, (np.floating, np.integer, np.bool_)):
            return v.item()
        return v if isinstance(v, (int, float, str, bool, type(None))) else str(v)

    keep = {k: v for k, v in out.items() if k not in ("series", "levelsets")}
    with open(path, "w") as f:
        json.dump(clean(keep), f, indent=1)


def _pm(v, sd, fmt):
    return f"{v:{fmt}}" + ("" if not math.isfinite(sd) else f" ± {sd:{fmt}}")


def table(out: dict) -> str:
    """The doc tables: per shape the seed mean ± seed standard deviation; the slopes with their
    confidence intervals and p-values; the verdicts."""
    ns = out["rows"][0]["seeds"]
    lines = [
        "| S | R | ρ | λ | Γ (1.78 Pa) | e_cs at p = 100 | Φ_cs [deg] | CSL R² | critical state found |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for r in out["rows"]:
        lines.append(
            f"| {r['S']:.2f} | {r['R']:.2f} | {r['rho']:.2f} | {_pm(r['lambda'], r['lambda_std'], '.4f')} | "
            f"{_pm(r['Gamma'], r['Gamma_std'], '.3f')} | {_pm(r['e_100'], r['e_100_std'], '.3f')} | "
            f"{_pm(r['Phi_cs'], r['Phi_cs_std'], '.1f')} | {r['csl_r2']:.2f} | "
            f"{int(np.sum(r['cs_found']))} of {np.size(r['cs_found'])} |"
        )
    conf = round(100 * out["confidence"])
    lines += [
        "",
        f"(mean ± standard deviation over {ns} seeds; λ, Γ and e_cs from one CSL fit per seed over "
        f"its {len(out['config']['pressures'])} pressures, Φ_cs the mean over the pressures; "
        "CSL R² the seed mean)",
        "",
        f"| | slope through the {len(out['points'])} samples [{conf} % CI], p | R² | "
        f"slope through the {len(out['rows'])} shape means [{conf} % CI], p | R² | verdict |",
        "|---|---|---|---|---|---|",
    ]
    for q in QUANTITIES:
        a, b = out["trend"][q], out["trend_means"][q]
        lines.append(
            f"| {q} | {a['slope']:+.4g} [{a['ci'][0]:+.3g}, {a['ci'][1]:+.3g}], p = {a['p_value']:.2g} | "
            f"{a['r2']:.2f} | {b['slope']:+.4g} [{b['ci'][0]:+.3g}, {b['ci'][1]:+.3g}], "
            f"p = {b['p_value']:.2g} | "
            f"{b['r2']:.2f} | {out['verdict'][q]} |"
        )
    f, t = out["cs_found"]
    each = ", ".join(f"{x:.1f}" for x in out["number_each_seed"])
    sd = float(np.std(out["number_each_seed"], ddof=1)) if ns > 1 else float("nan")
    lines += [
        "",
        f"critical-state window found in {f} of {t} tests; consolidations accepted as stalled: "
        f"{out['stalled_consolidations']}; phi_cs_drop (least minus most regular) "
        f"{_pm(out['number'], sd, '.1f')} deg over {ns} seeds ({each})",
    ]
    return "\n".join(lines)


def plot(out: dict, path: str):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rows = out["rows"]
    rho = np.array([r["rho"] for r in rows])
    fig, axs = plt.subplots(2, 3, figsize=(14, 8.5))
    for a, q, lab in (
        (axs[0, 0], "lambda", "CSL slope lambda"),
        (axs[0, 1], "Gamma", "CSL intercept Gamma (1.78 Pa)"),
        (axs[0, 2], "Phi_cs", "Phi_cs [deg]"),
    ):
        y = np.array([r[q] for r in rows])
        a.plot(
            [o["rho"] for o in out["points"]],
            [o[q] for o in out["points"]],
            ".",
            color="0.6",
            label="one sample (shape, seed)",
        )
        a.errorbar(
            rho,
            y,
            yerr=[r[q + "_std"] for r in rows],
            fmt="o",
            capsize=3,
            label=f"seed mean ± sd ({rows[0]['seeds']} seeds)",
        )
        t = out["trend"][q]
        xx = np.array([rho.min(), rho.max()])
        a.plot(
            xx,
            t["slope"] * xx + t["intercept"],
            "-",
            label=f"fit: slope {t['slope']:+.3g} [{t['ci'][0]:+.2g}, {t['ci'][1]:+.2g}], "
            f"p {t['p_value']:.2g}",
        )
        th = THESIS_IDEAL
        a.plot(th["rho"], th[q], "k--", lw=1, label="thesis, idealized (Sec. 3.4 end points)")
        a.set_xlabel("regularity rho = (S + R) / 2")
        a.set_ylabel(lab)
        a.legend(fontsize="x-small")
    a = axs[1, 0]
    for r in rows:
        pp = np.geomspace(r["p_cs"].min(), r["p_cs"].max(), 20)
        line = a.semilogx(r["p_cs"], r["e_cs"], "o")[0]
        a.semilogx(
            pp,
            r["Gamma"] - r["lambda"] * np.log10(pp / THESIS_P_REF),
            "-",
            color=line.get_color(),
            label=f"rho {r['rho']:.2f}: lambda {r['lambda']:.3f}",
        )
    a.set_xlabel("p at critical state")
    a.set_ylabel("e at critical state")
    a.legend(fontsize="x-small")
    a = axs[1, 1]
    rho_of = {r["shape"]: r["rho"] for r in rows}
    p_show = min({p for _, _, p in out["jobs"]}, key=lambda p: abs(math.log(p / P_REF)))
    seed0 = out["config"]["seeds"][0]
    for (k, seed, p), s in zip(out["jobs"], out["series"]):
        if p == p_show and seed == seed0:
            a.plot(s["equivalent_strain"], s["friction_angle"], lw=0.8, label=f"rho {rho_of[k]:.2f}")
    a.set_xlabel("equivalent strain")
    a.set_ylabel(f"mobilized friction angle, lateral stress {p_show:.3g} [deg]")
    if a.lines:
        a.legend(fontsize="x-small")
    a = axs[1, 2]
    from skimage import measure

    for i, (r, ls) in enumerate(zip(rows, out["levelsets"])):
        for c in measure.find_contours(np.asarray(ls.phi), 0.0):
            xy = ls.origin + ls.spacing * c
            xy = (xy - 0.5 * (xy.max(axis=0) + xy.min(axis=0))) / np.ptp(xy, axis=0).max()
            a.plot(xy[:, 0] + 1.25 * (i % 3), xy[:, 1] - 1.6 * (i // 3), "k-", lw=1)
        a.text(
            1.25 * (i % 3),
            -0.62 - 1.6 * (i // 3),
            f"S {r['S']:.2f}, R {r['R']:.2f}\nrho {r['rho']:.2f}",
            ha="center",
            va="top",
            fontsize=7,
        )
    a.set_aspect("equal")
    a.axis("off")
    fig.suptitle(
        f"Chapter 3: critical-state parameters against regularity ({out['config']['n']} grains per sample)"
    )
    fig.tight_layout()
    fig.savefig(path, dpi=110)


def doc_block(out: dict) -> str:
    """The generated block of docs/morphology.md: the run's configuration and table()."""
    c = out["config"]
    seeds = ", ".join(map(str, c["seeds"]))
    press = ", ".join(f"{p:.4g}" for p in c["pressures"])
    head = (
        f"Run: {len(c['shapes'])} shapes x {len(c['seeds'])} packing seeds ({seeds}) x "
        f"{len(c['pressures'])} lateral stresses ({press}), {c['n']} grains per sample, "
        f"{100 * c['axial_strain']:.0f} % axial strain, inertial number {c['inertial_number']:g}; "
        f"{out['seconds']['total']:.0f} s in {c['workers']} process(es) on a shared machine."
    )
    return f"{head}\n\n{table(out)}\n"


def write_doc(out: dict, path: str):
    """Replace the block ``ch3_morphology_study`` of ``path`` by doc_block(out)."""
    replace_doc_block(path, "ch3_morphology_study", doc_block(out))


def main(argv=None):
    import argparse

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("out_dir", nargs="?", default=".")
    ap.add_argument("--seeds", type=int, default=None, help="seeds 0 .. N-1 (full default 3, smoke 1)")
    ap.add_argument("--n", type=int, default=None, help="grains per sample (full default 200, smoke 80)")
    ap.add_argument(
        "--pressures",
        type=lambda t: tuple(float(x) for x in t.split(",")),
        default=None,
        help="comma-separated lateral stresses (full default: the thesis' 8.7 ... 696 kPa scaled, "
        "10 ... 800)",
    )
    ap.add_argument("--axial-strain", type=float, default=None, help="full default 0.25, smoke 0.20")
    ap.add_argument("--inertial-number", type=float, default=None, help="full default 2e-3, smoke 4e-3")
    ap.add_argument(
        "--increments", type=int, default=None, help="recorded increments (full default 50, smoke 20)"
    )
    ap.add_argument("--workers", type=int, default=None, help="processes for the tests")
    ap.add_argument(
        "--write", metavar="DOC", default=None, help="regenerate the block of DOC (docs/morphology.md)"
    )
    ap.add_argument(
        "--from-json",
        metavar="JSON",
        default=None,
        help="no run: the tables of a saved run (with --write: its block)",
    )
    args = ap.parse_args(argv)
    if args.from_json:
        with open(args.from_json) as f:
            out = json.load(f)
        print(doc_block(out))
        if args.write:
            write_doc(out, args.write)
        return out
    seeds = None if args.seeds is None else range(args.seeds)
    cfg = setup(
        seeds=seeds,
        workers=args.workers,
        n=args.n,
        pressures=args.pressures,
        axial_strain=args.axial_strain,
        inertial_number=args.inertial_number,
        increments=args.increments,
    )
    cfg = {**cfg, "verbose": True}
    out = run(cfg)
    os.makedirs(args.out_dir, exist_ok=True)
    save(out, os.path.join(args.out_dir, "ch3_morphology_study.json"))
    print(doc_block(out))
    if args.write:
        write_doc(out, args.write)
    print("most minus least regular:", {k: round(v, 4) for k, v in out["most_minus_least_regular"].items()})
    print("seconds:", {k: round(v, 1) for k, v in out["seconds"].items()})
    plot(out, os.path.join(args.out_dir, "ch3_morphology_study.png"))
    return out


if __name__ == "__main__":
    main()
