"""Speed against accuracy: one knob at a time around a resolution-converged reference.

RVE part (standalone periodic cell): level-set ellipses (aspect 0.7, diameters 0.8-1.2, volumetric
law kn = 1e6, mu = 0.5, density 1), consolidated at p = 100 with compaction friction 0.05 (dense),
then a drained biaxial test: axial strain increments of 2e-3 with the lateral stress held at -p by
the cell's servo. Each setting changes ONE knob of the reference and is compared with the
reference run of the same packing seed:

    peak friction angle       max of the mobilized friction angle over the test       [deg]
    residual friction angle   mean over the last 30 % of the increments               [deg]
    q/p curve error           RMS over the increments of (q/p - q/p_ref), in % of max q/p_ref
    void ratio                at the end of the test (absolute difference)

and the cost: CPU seconds of the loading (time.process_time) and of the set-up (template, packing,
consolidation), DEM steps, RVE updates (increments), the memory an RVE holds (state arrays of
Cell.snapshot + the template bank, KB) and the peak of Python allocations while building the
templates and the packing (tracemalloc, MB). Tangents: contact / contact_all / perturbation with
fewer DEM steps, against the perturbation tangent of the reference (Frobenius error).

FE² part (femdem.solver with the ``dem`` model: scenes/fe2_demo.toml, the biaxial specimen with a weak
band): macro mesh, load step, Newton tolerance, RVE tangent and RVE relaxation, against the finest
run; error = max over the reference's load factors of |F_top - F_ref| / (F_ref(end) - F_ref(0)) (the reaction
curve interpolated linearly in the load factor); cost = CPU s, Newton iterations, step cuts, RVE updates,
DEM steps, the RVE states' memory (Cell.snapshot arrays) and the process's peak RSS so far
(resource.getrusage; monotone over the whole benchmark, an upper bound).

    python benchmarks/bench_tradeoffs.py --quick            # ~1-2 min: fewer settings, 1 seed
    python benchmarks/bench_tradeoffs.py                    # ~8-10 min: every setting, 3 seeds
    python benchmarks/bench_tradeoffs.py --write            # also rewrite the generated part of
                                                            # docs/tradeoffs.md and docs/img/*.png
    python benchmarks/bench_tradeoffs.py --knob dt_safety   # one RVE sweep only (its rows and their
                                                            # reference; no floor, tangents, presets, FE²)

Prints markdown tables with the machine and settings. One core (NUMBA_NUM_THREADS=1: the RVEs
are small, the serial kernels run anyway).
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import os
import platform
import resource
import sys
import time
import tracemalloc

os.environ.setdefault("NUMBA_NUM_THREADS", "1")
HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.join(HERE, "..")
sys.path.insert(0, ROOT)
os.environ.setdefault("NUMBA_CACHE_DIR", os.path.join(ROOT, ".numba_cache"))

import numpy as np  # noqa: E402

from rve.cell import CellKnobs  # noqa: E402
from rve.contact import ContactLaw  # noqa: E402
from rve.engine import OverlapError  # noqa: E402
from rve.integrate import stable_timestep  # noqa: E402
from rve.presets import PRESETS, expand_rve_table  # noqa: E402
from rve.scene.builder import build_bank, consolidate_cell, generate_cell  # noqa: E402
from rve.scene.spec import read_rve_spec  # noqa: E402
from rve.util.docblock import replace_doc_block  # noqa: E402

P = 100.0
DE = 2e-3
LOCAL_DAMPING = 0.3
LAW = dict(kn=1e6, kt=1e6, mu=0.5, restitution=0.5)
# servo gains, per servo time max(dt, 0.2 dt_crit) (rve.cell.Cell.servo_time): at and below the default
# time step the servo's rate per unit time does not depend on dt, so they are NOT scaled with dt_safety
# (they were, by hand, before the cell did it: that would now slow the servo twice below 0.2).
# Consolidation: packing.consolidate's default. Lateral stress of the drained test: the cell's default,
# 0.2 per 0.2 dt_crit, which is the 0.1 per step at the reference's 0.1 dt_crit that the tables used
# before (the same servo for the reference and every row at dt_safety <= 0.2; at 0.3 it is 2/3 of
# that per unit time, as for any user). The cell's 0.2 per step at dt 0.1 dt_crit (twice the rate)
# overshot to tension in the first increment of some packings (sigma_xx = +14 for a target of -100:
# friction angle 90 deg; docs/tradeoffs.md).
CONSOLIDATION_GAIN = 0.1
LATERAL_GAIN = 0.2
# the largest dt_safety the engine accepts for these grains (rve.engine.Simulation.max_dt_safety:
# the packing stability limit dt_stable / dt_critical, rounded down to 0.001): 0.31 in 2D
MAX_DT_SAFETY = (
    math.floor(
        1000.0
        * stable_timestep(
            1.0,
            2,
            local_damping=LOCAL_DAMPING,
            damping_ratio=ContactLaw("volumetric", **LAW).damping_ratio_for(2, True),
        )
    )
    / 1000.0
)

# the reference: every knob at its finest value (quick mode: the same but 32 grains, 200 steps)
REF = {
    "n_grains": 64,
    "max_node_spacing_fraction": 0.04,
    "cells_across": 40,
    "levelset_dtype": "float64",
    "dt_safety": 0.1,
    "steps_per_increment": 400,
    "relax": False,
    "unbalanced_tol": 0.01,
}
REF_QUICK = {**REF, "n_grains": 32, "steps_per_increment": 200}

SWEEPS = {
    "n_grains": [16, 32, 64, 128],
    # 0.02 is left out: 2 of 3 of its packings took 28k-121k steps to consolidate and then failed
    # at once under shear (docs/tradeoffs.md, "Findings")
    "max_node_spacing_fraction": [0.16, 0.08, 0.04],
    "cells_across": [12, 24, 40, 80],
    "levelset_dtype": ["float32", "float64"],
    # at the reference's strain rate in time: steps per increment x 0.1 / dt_safety; 0.3 is the
    # largest round value below the engine's limit MAX_DT_SAFETY (0.31; values above it are skipped)
    "dt_safety": [0.3, 0.2, 0.1, 0.05],
    "steps_per_increment": [25, 50, 100, 200, 400, 800],
    # relaxation to equilibrium after each increment instead of slow loading: 50 steps/increment
    "unbalanced_tol": [0.1, 0.01],
}
SWEEPS_QUICK = {
    "n_grains": [16, 32, 64],
    "max_node_spacing_fraction": [0.16, 0.08, 0.04],
    "cells_across": [12, 24, 40],
    "levelset_dtype": ["float32", "float64"],
    "dt_safety": [0.3, 0.2, 0.1],
    "steps_per_increment": [25, 50, 100, 200],
    "unbalanced_tol": [0.1, 0.01],
}
RELAX_STEPS = 50
# knobs that change the packing (and so the set-up); the others reuse the reference packing
PACKING_KNOBS = ("n_grains", "max_node_spacing_fraction", "cells_across", "levelset_dtype", "dt_safety")


# ------------------------------------------------------------------------------------------------
# RVE biaxial test
# ------------------------------------------------------------------------------------------------


def rve_spec(knobs, seed):
    """The benchmark's RVE with ``knobs`` as an RVE spec (the tables of an RVE scene, read by
    rve.scene.spec.read_rve_spec): level-set ellipses of aspect 0.7 and diameters 0.8-1.2, the
    volumetric law LAW, density 1, initial solid fraction 0.35, consolidation at P with friction
    0.05 and servo gain CONSOLIDATION_GAIN, no shear release. The knobs of the grains and the time
    step reach the tables through the one preset expander (rve.presets.expand_rve_table, its
    TABLE_KEYS), as a preset's do in a scene; ``levelset_dtype`` is no scene key (:func:`packing`
    gives it to build_bank) and the loading knobs are the biaxial test's (:func:`biaxial`)."""
    tables = {
        "grains": {
            "density": 1.0,
            "templates": [{"shape": "ellipse", "a": 0.5, "b": 0.35}],
            "sizes": {"kind": "uniform", "low": 0.8, "high": 1.2},
        },
        "contact": {"law": "volumetric", **LAW},
        "engine": {"local_damping": LOCAL_DAMPING},
        "packing": {
            "pressure": P,
            "compaction_mu": 0.05,
            "initial_solid_fraction": 0.35,
            "shear_free": False,
            "servo_gain": CONSOLIDATION_GAIN,
        },
    }
    grain_knobs = {
        "n_grains": int(knobs["n_grains"]),
        "cells_across": int(knobs["cells_across"]),
        "max_node_spacing_fraction": float(knobs["max_node_spacing_fraction"]),
        "dt_safety": float(knobs["dt_safety"]),
    }
    return read_rve_spec(expand_rve_table(tables, grain_knobs), 2, seed=seed)


def _nbytes(obj) -> int:
    if isinstance(obj, np.ndarray):
        return obj.nbytes
    if isinstance(obj, dict):
        return sum(_nbytes(v) for v in obj.values())
    if isinstance(obj, (list, tuple)):
        return sum(_nbytes(v) for v in obj)
    if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        return sum(_nbytes(getattr(obj, f.name)) for f in dataclasses.fields(obj))
    return 0


def packing(knobs, seed, cache, paired=False):
    """Consolidated cell (a snapshot is cached per packing-relevant knobs and seed).

    paired=False: generated and consolidated from scratch with these knobs (what a user pays).
    paired=True: the reference packing of this seed with the grains' template and time step
    replaced, re-equilibrated under the same isotropic stress: the same sample, so that the
    error measures the knob and not the packing (a new template or time step makes
    consolidation produce another sample, which differs by the seed-to-seed scatter). Such runs
    are compared with the reference knobs taken through the same transplant (it resets the
    contacts' shear history, which alone lowers the peak by ~3 deg). The cost columns always
    come from the from-scratch packing."""
    key = (tuple(knobs[k] for k in PACKING_KNOBS), seed)
    if key not in cache:
        spec = rve_spec(knobs, seed)
        t0 = time.process_time()
        tracemalloc.start()
        # the one RVE builder (rve.scene.builder.build_cell) in its two halves, so that the peak of
        # Python allocations is that of the templates and the packing, not of the consolidation
        bank = build_bank(spec, levelset_dtype=np.float32 if knobs["levelset_dtype"] == "float32" else None)
        cell = generate_cell(spec, seed, bank)
        peak_mb = tracemalloc.get_traced_memory()[1] / 1e6
        tracemalloc.stop()
        summary = consolidate_cell(cell, spec)
        mem_kb = (_nbytes(cell.snapshot()) + _nbytes(bank)) / 1e3
        cache[key] = {
            "cell": cell,
            "snap": cell.snapshot(),
            "setup_cpu": time.process_time() - t0,
            "setup_steps": summary["steps"],
            "e0": summary["void_ratio"],
            "peak_mb": peak_mb,
            "mem_kb": mem_kb,
            "nodes": bank.templates[0].n_nodes,
            "phi_kb": bank.phi_flat.nbytes / 1e3,
            "bank": bank,
        }
    pk = cache[key]
    if paired and cache.get("ref_knobs") is not None and knobs["n_grains"] == cache["ref_knobs"]["n_grains"]:
        pkey = ("paired",) + key
        if pkey not in cache:
            ref = packing(cache["ref_knobs"], seed, cache)
            rc = ref["cell"]
            from rve.boundaries import PeriodicCell
            from rve.cell import Cell
            from rve.engine import Simulation

            st = rc.sim.state.copy()
            st.vel[:] = 0.0
            st.omega[:] = 0.0
            sim = Simulation(
                pk["bank"],
                st,
                rc.sim.law,
                cell=PeriodicCell(rc.sim.cell.h.copy()),
                dt_safety=float(knobs["dt_safety"]),
                local_damping=LOCAL_DAMPING,
            )
            cell = Cell(sim, CellKnobs(servo_gain=CONSOLIDATION_GAIN))
            target = np.array([-P, -P, 0.0])
            for _ in range(100):
                r = cell.deform(np.zeros(3), stress_target=target, steps=200)
                if abs(r.diagnostics["p"] / P - 1) < 0.01 and r.indicators["unbalanced_force"] < 0.02:
                    break
            cell.strain[:] = 0.0
            cache[pkey] = {**pk, "cell": cell, "snap": cell.snapshot(), "e0": r.diagnostics["void_ratio"]}
        pk = cache[pkey]
    pk["cell"].restore(pk["snap"])
    return pk


def biaxial(knobs, seed, n_inc, cache, jitter=0.0, paired=False):
    """The biaxial test of one setting; jitter: displace every grain by jitter x d at random
    first (jitter = 1e-6 measures the chaotic sensitivity of the packing: the error floor);
    paired: start from the reference packing (see :func:`packing`)."""
    pk = packing(knobs, seed, cache, paired=paired)
    cell = pk["cell"]
    if jitter:
        rng = np.random.default_rng(1000 + seed)
        cell.sim.state.pos[:] += jitter * rng.normal(size=cell.sim.state.pos.shape)
    relax = bool(knobs["relax"])
    # relaxation: zero-strain increments under the same stress target until the unbalanced-force
    # ratio is below the tolerance (CellKnobs.relax would drop the lateral stress target while
    # relaxing: tests/rve/test_extremes.py::test_relaxation_keeps_the_controlled_stress)
    cell.knobs = CellKnobs(steps_per_increment=int(knobs["steps_per_increment"]), servo_gain=LATERAL_GAIN)
    tol = float(knobs["unbalanced_tol"])
    target = np.array([-P, np.nan, np.nan])
    eps, qp, phi, e, inertial, steps = [], [], [], [], [], 0
    t0 = time.process_time()
    for k in range(n_inc):
        r = cell.deform(np.array([0.0, -DE, 0.0]), stress_target=target)
        steps += r.steps
        inertial.append(r.indicators["inertial_number"])
        relaxed = 0
        while relax and r.indicators["unbalanced_force"] > tol and relaxed < 20000:
            r = cell.deform(np.zeros(3), stress_target=target, steps=RELAX_STEPS)
            relaxed += RELAX_STEPS
        steps += relaxed
        eps.append(DE * (k + 1))
        qp.append(r.diagnostics["q"] / r.diagnostics["p"])
        phi.append(r.diagnostics["friction_angle"])
        e.append(r.diagnostics["void_ratio"])
    cpu = time.process_time() - t0
    phi = np.array(phi)
    tail = max(1, int(round(0.3 * n_inc)))
    return {
        "eps": np.array(eps),
        "qp": np.array(qp),
        "phi": phi,
        "phi_peak": float(phi.max()),
        "phi_res": float(phi[-tail:].mean()),
        "e_end": float(e[-1]),
        "e0": pk["e0"],
        "cpu": cpu,
        "steps": steps,
        "updates": n_inc,
        "setup_cpu": pk["setup_cpu"],
        "setup_steps": pk["setup_steps"],
        "mem_kb": pk["mem_kb"],
        "peak_mb": pk["peak_mb"],
        "nodes": pk["nodes"],
        "phi_kb": pk["phi_kb"],
        "inertial": float(np.median(inertial)),
    }


def compare(run, ref):
    scale = float(np.max(ref["qp"]))
    return {
        "d_peak": abs(run["phi_peak"] - ref["phi_peak"]),
        "d_res": abs(run["phi_res"] - ref["phi_res"]),
        "curve": 100.0 * float(np.sqrt(np.mean((run["qp"] - ref["qp"]) ** 2))) / scale,
        "d_e": abs(run["e_end"] - ref["e_end"]),
    }


JITTER = 1e-6


def summarize(runs, refs) -> dict:
    """Errors of a setting over the seeds: biases |mean(setting) - mean(reference)| of peak and
    residual friction angles and final void ratio; the q/p curve error is the mean over seeds of
    the paired RMS difference; costs are means."""
    row = {}
    for key, name in (("phi_peak", "d_peak"), ("phi_res", "d_res"), ("e_end", "d_e")):
        row[name] = abs(float(np.mean([r[key] for r in runs])) - float(np.mean([r[key] for r in refs])))
    row["curve"] = float(np.mean([compare(r, f)["curve"] for r, f in zip(runs, refs)]))
    for name in (
        "phi_peak",
        "phi_res",
        "e_end",
        "cpu",
        "steps",
        "updates",
        "setup_cpu",
        "mem_kb",
        "peak_mb",
        "inertial",
        "nodes",
        "phi_kb",
    ):
        row[name] = float(np.mean([r[name] for r in runs]))
    row["phi_peak_sd"] = float(np.std([r["phi_peak"] for r in runs])) if len(runs) > 1 else float("nan")
    return row


def setting(ref, knob, value):
    k = dict(ref)
    if knob == "unbalanced_tol":
        k["relax"] = True
        k["steps_per_increment"] = RELAX_STEPS
    k[knob] = value
    if knob == "dt_safety":  # the same strain rate in time: fewer steps with a larger step
        k["steps_per_increment"] = max(1, int(round(ref["steps_per_increment"] * ref["dt_safety"] / value)))
    return k


def rve_sweeps(quick, seeds, n_inc, log, only=None):
    """Every sweep, or only the knobs named in ``only`` (their rows and their reference; then no
    error floor, tangents or presets: those are None / empty)."""
    ref_knobs = REF_QUICK if quick else REF
    sweeps = SWEEPS_QUICK if quick else SWEEPS
    if only:
        sweeps = {k: sweeps[k] for k in only}
    cache = {"ref_knobs": ref_knobs}
    for dtype in ("float64", "float32"):  # warm-up: compile (or load) the kernels before measuring
        biaxial(
            {
                **ref_knobs,
                "n_grains": 8,
                "cells_across": 12,
                "levelset_dtype": dtype,
                "steps_per_increment": 5,
            },
            0,
            1,
            {},
        )
    refs = {}
    for s in seeds:
        refs[s] = biaxial(ref_knobs, s, n_inc, cache)
        log(
            f"reference seed {s}: peak {refs[s]['phi_peak']:.2f} res {refs[s]['phi_res']:.2f} "
            f"cpu {refs[s]['cpu']:.1f}s"
        )
    rows = []
    prefs = {}  # the reference through the transplant of paired runs
    for knob, values in sweeps.items():
        for v in values:
            if knob == "dt_safety" and v > MAX_DT_SAFETY:  # the engine refuses it (a ValueError)
                log(f"dt_safety={v}: skipped, above the packing stability limit {MAX_DT_SAFETY:g}")
                continue
            k = setting(ref_knobs, knob, v)
            paired = knob in PACKING_KNOBS and knob != "n_grains"
            if paired and not prefs:
                prefs.update({s: biaxial(ref_knobs, s, n_inc, cache, paired=True) for s in seeds})
            base = prefs if paired else refs
            runs = [base[s] if k == ref_knobs else biaxial(k, s, n_inc, cache, paired=paired) for s in seeds]
            row = summarize(runs, [base[s] for s in seeds])
            row.update({"knob": knob, "value": v, "is_ref": k == ref_knobs})
            rows.append(row)
            log(
                f"{knob}={v}: d_peak {row['d_peak']:.2f} d_res {row['d_res']:.2f} curve {row['curve']:.1f}% "
                f"cpu {row['cpu']:.1f}s"
            )
    if only:
        return ref_knobs, refs, rows, None, None, []
    # error floor: the reference with every grain displaced by JITTER x d before loading. A
    # small RVE is chaotic: any change of any knob moves its trajectory at least this much.
    floor = summarize(
        [biaxial(ref_knobs, s, n_inc, cache, jitter=JITTER) for s in seeds], [refs[s] for s in seeds]
    )
    if len(seeds) > 1:
        floor["seed_sd"] = float(np.std([refs[s]["phi_peak"] for s in seeds]))
    log(f"floor: d_peak {floor['d_peak']:.2f} d_res {floor['d_res']:.2f} curve {floor['curve']:.1f}%")
    tangents = tangent_table(ref_knobs, seeds[0], n_inc, cache, quick)
    presets = []
    # the presets are what users cite: more seeds (5) for them in the full mode
    pseeds = list(seeds) if quick else list(range(max(5, len(seeds))))
    for s in pseeds:
        if s not in refs:
            refs[s] = biaxial(ref_knobs, s, n_inc, cache)
    for name in PRESETS:
        pk = {k: PRESETS[name][k] for k in REF}
        try:
            runs = [biaxial(pk, s, n_inc, cache) for s in pseeds]
        except (RuntimeError, OverlapError) as e:  # a preset that fails is a finding, not a crash
            log(f"preset {name} failed: {e}")
            presets.append({"knob": "preset", "value": name, "failed": str(e).splitlines()[0][:120]})
            continue
        row = summarize(runs, [refs[s] for s in pseeds])
        row.update({"knob": "preset", "value": name, "is_ref": False, "n_seeds": len(pseeds)})
        presets.append(row)
        log(
            f"preset {name}: d_peak {row['d_peak']:.2f} d_res {row['d_res']:.2f} curve {row['curve']:.1f}% "
            f"cpu {row['cpu']:.1f}s"
        )
    ref_all = summarize([refs[s] for s in pseeds], [refs[s] for s in pseeds])
    ref_all.update({"knob": "reference", "value": f"{len(pseeds)} seeds", "is_ref": True})
    presets.insert(0, ref_all)
    return ref_knobs, refs, rows, floor, tangents, presets


def tangent_table(ref_knobs, seed, n_inc, cache, quick):
    """Tangents at the start, near the peak and at the end of the reference test, against a
    careful perturbation tangent (probe 1e-4, twice the reference's steps per probe)."""
    pk = packing(ref_knobs, seed, cache)
    cell = pk["cell"]
    n_ref = int(ref_knobs["steps_per_increment"])
    kn = dict(steps_per_increment=n_ref, servo_gain=LATERAL_GAIN)
    cell.knobs = CellKnobs(**kn)
    target = np.array([-P, np.nan, np.nan])
    stops = {"start": 0, "peak": max(1, n_inc // 5), "end": n_inc}
    kinds = [
        ("contact", None, None),
        ("contact_all", None, None),
        ("perturbation", 1e-5, n_ref),
        ("perturbation", 1e-4, n_ref // 4),
        ("perturbation", 5e-5, 2 * n_ref),
    ]
    if quick:
        kinds = kinds[:4]
    names = [k if h is None else f"{k} (probe {h:g}, {st} steps)" for k, h, st in kinds]
    rows = {n: {"err": [], "cpu": []} for n in names}
    done = 0
    for inc in stops.values():
        while done < inc:
            cell.deform(np.array([0.0, -DE, 0.0]), stress_target=target)
            done += 1
        cell.knobs = CellKnobs(**kn, perturbation=1e-4)
        D_ref = cell.perturbation_tangent(steps=2 * n_ref)
        for (k, h, st), name in zip(kinds, names):
            cell.knobs = CellKnobs(**kn, perturbation=h or 1e-5)
            t0 = time.process_time()
            D = (
                cell.perturbation_tangent(steps=st)
                if k == "perturbation"
                else cell.response(tangent=k).tangent
            )
            rows[name]["cpu"].append(time.process_time() - t0)
            rows[name]["err"].append(100.0 * np.linalg.norm(D - D_ref) / np.linalg.norm(D_ref))
        cell.knobs = CellKnobs(**kn)
    return {"stops": list(stops), "rows": rows, "ref": f"perturbation (probe 1e-4, {2 * n_ref} steps)"}


# ------------------------------------------------------------------------------------------------
# FE²
# ------------------------------------------------------------------------------------------------


# the reference is the finest setting that fits the time budget; one step beyond it in mesh and
# load step checks the reference's own error
# Newton's rtol 2e-2 in the reference: 1e-2 is at the RVEs' stress noise near the peak (it fails on
# some meshes: the tables show it)
FE2_REF = {"cells": [4, 8], "steps": 20, "rtol": 2e-2, "tangent": "contact", "relax": True}
FE2_REF_QUICK = {"cells": [3, 6], "steps": 10, "rtol": 2e-2, "tangent": "contact", "relax": True}
FE2_SWEEPS = {
    "cells": [[1, 2], [2, 4], [3, 6], [4, 8]],
    "steps": [2, 5, 10, 20, 40],
    "rtol": [1e-1, 5e-2, 2e-2, 1e-2],
    "tangent": ["contact", "contact_all", "perturbation"],
    "relax": [False, True],
}
FE2_SWEEPS_QUICK = {
    "cells": [[1, 2], [2, 4], [3, 6]],
    "steps": [2, 5, 10],
    "rtol": [1e-1, 2e-2, 1e-2],
    "tangent": ["contact", "contact_all"],
    "relax": [False, True],
}


def fe2_scene(knobs, quick, out_dir):
    sys.path.insert(0, os.path.join(ROOT, "examples"))
    import fe2_demo

    sc = fe2_demo.setup(smoke=False, out_dir=out_dir)
    sc["mesh"]["cells"] = list(knobs["cells"])
    sc["load"]["steps"] = int(knobs["steps"])
    sc["load"]["final"] = 1.0
    sc["solver"]["rtol"] = float(knobs["rtol"])
    sc["checkpoint"]["every"] = 0
    sc["output"].update({"fields": False, "plot": False, "csv": False})
    for m in sc["materials"].values():
        m["tangent"] = knobs["tangent"]
        m["relax"] = bool(knobs["relax"])  # the demo's RVEs relax to unbalanced_tol = 0.005
        if quick:
            m["n_grains"] = 16
    return sc


def fe2_run(knobs, quick, out_dir):
    from femdem.scene import load_scene
    from femdem.solver import FE2Solver

    rss0 = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1e3
    t0 = time.process_time()
    try:
        s = FE2Solver(load_scene(fe2_scene(knobs, quick, out_dir)))
        res = s.run(progress=False)
    except Exception as e:  # a setting that does not converge is a measurement too
        return {
            "failed": f"{type(e).__name__}: {str(e).splitlines()[0][:80]}",
            "cpu": time.process_time() - t0,
        }
    cpu = time.process_time() - t0
    lam = res.load_factors
    F = -res.reaction("top", "y")
    models = [r.model for r in s.regions]
    return {
        "lam": lam,
        "F": F,
        "cpu": cpu,
        "its": int(sum(h.get("iterations", 0) for h in res.history)),
        "cuts": int(sum(h.get("cuts", 0) for h in res.history)),
        "updates": int(sum(getattr(m, "rve_updates", 0) for m in models)),
        "steps": int(sum(getattr(m, "dem_steps", 0) for m in models)),
        "rves": int(sum(getattr(m, "n_points", 0) for m in models)),
        "rve_mb": sum(_nbytes(c.snapshot()) for m in models for c in getattr(m, "cells", [])) / 1e6,
        "rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1e3,
        "rss0_mb": rss0,
    }


def fe2_error(run, ref):
    if "failed" in run:
        return float("nan")
    F = np.interp(ref["lam"], run["lam"], run["F"])
    return 100.0 * float(np.max(np.abs(F - ref["F"]))) / float(ref["F"][-1] - ref["F"][0])


def fe2_sweeps(quick, out_dir, log):
    ref_knobs = FE2_REF_QUICK if quick else FE2_REF
    sweeps = FE2_SWEEPS_QUICK if quick else FE2_SWEEPS
    ref = fe2_run(ref_knobs, quick, out_dir)
    if "failed" in ref:
        raise RuntimeError(f"FE² reference failed: {ref['failed']}")
    log(f"FE² reference: cpu {ref['cpu']:.1f}s its {ref['its']}")
    rows = []
    for knob, values in sweeps.items():
        for v in values:
            k = {**ref_knobs, knob: v}
            run = ref if k == ref_knobs else fe2_run(k, quick, out_dir)
            row = {"knob": knob, "value": v, "is_ref": k == ref_knobs, "err": fe2_error(run, ref), **run}
            rows.append(row)
            log(f"FE² {knob}={v}: err {row['err']:.2f}% cpu {row['cpu']:.1f}s")
    return ref_knobs, ref, rows


# ------------------------------------------------------------------------------------------------
# output
# ------------------------------------------------------------------------------------------------


def machine() -> str:
    import numba
    from machine import cpu_name

    cpu = cpu_name()
    try:
        load = os.getloadavg()[0]
    except OSError:
        load = float("nan")
    return (
        f"{cpu}, {os.cpu_count()} logical cores (load average {load:.1f} when started), "
        f"Python {platform.python_version()}, numpy {np.__version__}, numba {numba.__version__}, "
        f"NUMBA_NUM_THREADS={os.environ.get('NUMBA_NUM_THREADS')}"
    )


def fmt(v, nd=2):
    if isinstance(v, str):
        return v
    if isinstance(v, (list, tuple)):
        return "x".join(str(x) for x in v)
    if v != v:  # nan
        return "-"
    if isinstance(v, float) and (abs(v) >= 1e4 or (0 < abs(v) < 1e-2)):
        return f"{v:.2g}"
    return f"{v:.{nd}f}" if isinstance(v, float) else str(v)


def rve_row(r) -> str:
    if "failed" in r:
        return f"| {r['knob']} | {fmt(r['value'])} | failed: {r['failed']} |" + " - |" * 11
    v = fmt(r["value"]) + (" (ref)" if r["is_ref"] else "")
    if r["knob"] == "unbalanced_tol":
        v = f"relax to {fmt(r['value'])}, {RELAX_STEPS} steps/inc"
    if r["knob"] == "dt_safety" and not r["is_ref"]:
        v += f" ({int(round(r['steps'] / r['updates']))} steps/inc)"
    pk = fmt(r["phi_peak"]) + (f" +- {r['phi_peak_sd']:.2f}" if r["phi_peak_sd"] == r["phi_peak_sd"] else "")
    return (
        f"| {r['knob']} | {v} | {pk} | {fmt(r['d_peak'])} | {fmt(r['d_res'])} | {fmt(r['curve'], 1)} | "
        f"{fmt(r['d_e'], 3)} | {fmt(r['cpu'])} | {int(r['steps'])} | {int(r['updates'])} | "
        f"{fmt(r['inertial'], 4)} | {fmt(r['setup_cpu'])} | {fmt(r['mem_kb'], 0)} | {fmt(r['peak_mb'], 1)} |"
    )


def rve_tables(ref_knobs, refs, rows, floor, tangents, seeds, n_inc, presets=()) -> str:
    r0 = refs[seeds[0]]
    lines = [
        f"Reference: {ref_knobs}; {n_inc} increments of {DE:g} axial strain ({n_inc * DE:.0%}), "
        f"lateral stress held at -{P:g}; seeds {list(seeds)}. d peak, d residual, d void ratio: "
        f"|mean over seeds (setting) - mean (reference)|; q/p curve error: mean over seeds of the RMS "
        f"difference to the reference of the same packing. Knobs of the grains and the time step (node "
        f"spacing, grid, dtype, dt_safety) start from the reference packing with the template or time step "
        f"replaced and re-equilibrated, and are compared with the reference knobs through the same "
        f"transplant (the same sample; their set-up cost is that of a packing from scratch); n_grains is "
        f"a new sample. Reference values (seed {seeds[0]}): peak friction angle "
        f"{r0['phi_peak']:.2f} deg, residual {r0['phi_res']:.2f} deg, void ratio {r0['e0']:.3f} -> "
        f"{r0['e_end']:.3f}.",
        "",
    ]
    f = floor
    lines += (
        []
        if f is None
        else [
            f"**Error floor** (the reference with every grain displaced by {JITTER:g} d before loading: the "
            f"RVE is chaotic, any change of any knob moves the trajectory at least this much): peak "
            f"{f['d_peak']:.2f} deg, residual {f['d_res']:.2f} deg, q/p curve {f['curve']:.1f} %, void ratio "
            f"{f['d_e']:.3f}"
            + (
                f"; seed-to-seed scatter of the peak angle (sd) {f['seed_sd']:.2f} deg"
                if "seed_sd" in f
                else ""
            )
            + ". Errors at or below it are noise, not the knob.",
            "",
        ]
    )
    head = (
        "| knob | value | peak phi [deg] | d peak [deg] | d residual [deg] | q/p curve err [%] | d void "
        "ratio "
        "| CPU load [s] | DEM steps | RVE updates | inertial no. | CPU set-up [s] | RVE mem [KB] | "
        "peak set-up [MB] |"
    )
    lines += [head, "|" + "---|" * (head.count("|") - 1)]
    lines += [rve_row(r) for r in rows]
    if presets:
        n_p = presets[-1].get("n_seeds", len(seeds))
        lines += [
            "",
            f"Presets (rve/presets.py) through the same test, against the same reference, over {n_p} seeds:",
            "",
            head,
            "|" + "---|" * (head.count("|") - 1),
        ] + [rve_row(r) for r in presets]
    if tangents is None:
        return "\n".join(lines)
    lines += [
        "",
        f"Tangents at {', '.join(tangents['stops'])} of the reference test (seed {seeds[0]}), against the "
        f"{tangents['ref']} tangent (the default perturbation probe is 1e-5):",
        "",
        "| tangent | Frobenius error [%] (" + ", ".join(tangents["stops"]) + ") | CPU per evaluation [s] |",
        "|---|---|---|",
    ]
    for name, d in tangents["rows"].items():
        lines.append(
            f"| {name} | " + ", ".join(f"{e:.0f}" for e in d["err"]) + f" | {np.mean(d['cpu']):.2g} |"
        )
    return "\n".join(lines)


def demo_strain() -> float:
    """The demo scene's top-platen strain at load factor 1, in %."""
    import tomllib

    with open(os.path.join(ROOT, "scenes", "fe2_demo.toml"), "rb") as f:
        d = tomllib.load(f)
    top = [b for b in d["bcs"] if b.get("side") == "top" and "displacement" in b][0]
    return 100.0 * abs(top["displacement"]) / (d["mesh"]["max"][1] - d["mesh"]["min"][1])


def fe2_tables(ref_knobs, ref, rows, quick) -> str:
    lines = [
        f"Scene scenes/fe2_demo.toml (P1 triangles, top platen {demo_strain():.3g} % axial strain, "
        "sides at 10 kPa, weak "
        f"band){' with 16-grain RVEs' if quick else ''}; reference {ref_knobs}: {ref['rves']} RVEs, top "
        "force "
        f"{ref['F'][0]:.0f} -> {ref['F'][-1]:.0f} N/m.",
        "",
        "| knob | value | reaction curve err [%] | CPU [s] | Newton its | cuts | RVE updates | DEM steps | "
        "RVE states [MB] | process peak RSS [MB] |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        v = fmt(r["value"]) + (" (ref)" if r["is_ref"] else "")
        if "failed" in r:
            lines.append(
                f"| {r['knob']} | {v} | failed: {r['failed']} | {fmt(r['cpu'])} | - | - | - | - | - | - |"
            )
            continue
        lines.append(
            f"| {r['knob']} | {v} | {fmt(r['err'])} | {fmt(r['cpu'])} | {r['its']} | {r['cuts']} | "
            f"{r['updates']} | {r['steps']} | {fmt(r['rve_mb'], 1)} | {fmt(r['rss_mb'], 0)} |"
        )
    return "\n".join(lines)


def pareto(points):
    """Indices of the non-dominated (cost, error) points (lower is better for both)."""
    idx = []
    for i, (c, e) in enumerate(points):
        if not any(
            (c2 <= c and e2 <= e) and (c2 < c or e2 < e) for j, (c2, e2) in enumerate(points) if j != i
        ):
            idx.append(i)
    return sorted(idx, key=lambda i: points[i][0])


def plots(rows, fe2_rows, img_dir, presets=(), floor=None) -> list:
    """Pareto plots (the reference itself, error 0, is left out; the error floor is a line)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.ticker import NullFormatter

    os.makedirs(img_dir, exist_ok=True)
    out = []
    fig, axes = plt.subplots(1, 2, figsize=(11.5, 4.6))
    for ax, key, label in (
        (axes[0], "curve", "q/p curve error [% of peak q/p]"),
        (axes[1], "d_peak", "peak friction angle error [deg]"),
    ):
        pts = []
        for knob in dict.fromkeys(r["knob"] for r in rows):
            rs = [r for r in rows if r["knob"] == knob and not r["is_ref"]]
            cost = [r["cpu"] + (r["setup_cpu"] if knob in PACKING_KNOBS else 0.0) for r in rs]
            err = [max(r[key], 1e-2) for r in rs]
            ax.plot(cost, err, "o-", label=knob, alpha=0.8)
            for c, e, r in zip(cost, err, rs):
                ax.annotate(fmt(r["value"]), (c, e), fontsize=7, xytext=(3, 3), textcoords="offset points")
            pts += list(zip(cost, err))
        front = pareto(pts)
        ax.plot([pts[i][0] for i in front], [pts[i][1] for i in front], "k--", lw=1, label="Pareto front")
        if floor:
            ax.axhline(
                max(floor[key], 1e-2), color="grey", lw=1, ls=":", label=f"error floor ({JITTER:g} d jitter)"
            )
        for r in presets:
            if "failed" in r or r["knob"] != "preset":
                continue
            c, e = r["cpu"] + r["setup_cpu"], max(r[key], 1e-2)
            ax.plot([c], [e], "*", ms=14, color="k")
            ax.annotate(
                f"preset {r['value']}", (c, e), fontsize=8, xytext=(5, -10), textcoords="offset points"
            )
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel("CPU seconds (loading; + set-up for packing knobs and presets)")
        ax.set_ylabel(label)
        ax.xaxis.set_minor_formatter(NullFormatter())
        ax.yaxis.set_minor_formatter(NullFormatter())
        ax.grid(True, which="both", alpha=0.3)
    axes[0].legend(fontsize=7)
    fig.suptitle("RVE biaxial test: error against cost, one knob at a time (reference left out)")
    fig.tight_layout()
    p = os.path.join(img_dir, "tradeoffs_rve.png")
    fig.savefig(p, dpi=110)
    plt.close(fig)
    out.append(p)
    if fe2_rows:
        fig, ax = plt.subplots(1, 1, figsize=(6.5, 4.6))
        pts = []
        for knob in dict.fromkeys(r["knob"] for r in fe2_rows):
            rs = [r for r in fe2_rows if r["knob"] == knob and "failed" not in r and not r["is_ref"]]
            cost = [r["cpu"] for r in rs]
            err = [max(r["err"], 1e-2) for r in rs]
            ax.plot(cost, err, "s-", label=knob)
            for c, e, r in zip(cost, err, rs):
                ax.annotate(fmt(r["value"]), (c, e), fontsize=7, xytext=(3, 3), textcoords="offset points")
            pts += list(zip(cost, err))
        front = pareto(pts)
        ax.plot([pts[i][0] for i in front], [pts[i][1] for i in front], "k--", lw=1, label="Pareto front")
        ref = next(r for r in fe2_rows if r["is_ref"])
        ax.axvline(ref["cpu"], color="grey", lw=1, ls=":", label="reference's cost")
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel("CPU seconds")
        ax.set_ylabel("reaction curve error [%]")
        ax.xaxis.set_minor_formatter(NullFormatter())
        ax.yaxis.set_minor_formatter(NullFormatter())
        ax.set_title("FE² (scenes/fe2_demo.toml): error against cost")
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=7)
        fig.tight_layout()
        p = os.path.join(img_dir, "tradeoffs_fe2.png")
        fig.savefig(p, dpi=110)
        plt.close(fig)
        out.append(p)
    return out


PRESET_NOTES_FIELDS = (
    "phi_peak",
    "phi_peak_sd",
    "d_peak",
    "d_res",
    "curve",
    "cpu",
    "setup_cpu",
    "steps",
    "mem_kb",
)


def write_preset_notes(path, presets, date):
    """The presets' measured error and cost as JSON, read by rve.presets.PRESET_NOTES (the module
    itself carries no measured number)."""
    import json

    ref = presets[0]
    notes = {
        "generated_by": "benchmarks/bench_tradeoffs.py --write",
        "date": date,
        "n_seeds": presets[-1].get("n_seeds"),
        "reference": {k: ref[k] for k in PRESET_NOTES_FIELDS},
        "presets": {
            r["value"]: ({"failed": r["failed"]} if "failed" in r else {k: r[k] for k in PRESET_NOTES_FIELDS})
            for r in presets[1:]
        },
    }
    with open(path, "w") as f:
        json.dump(notes, f, indent=1, default=float)
        f.write("\n")


def write_doc(path, generated):
    """The block ``bench_tradeoffs`` of ``path`` (docs/tradeoffs.md) becomes ``generated``."""
    replace_doc_block(path, "bench_tradeoffs", generated)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--quick", action="store_true", help="fewer settings, one seed (~2 min)")
    ap.add_argument("--seeds", type=int, default=None, help="packing seeds (default 3, quick 1)")
    ap.add_argument("--increments", type=int, default=None, help="biaxial increments (default 30, quick 25)")
    ap.add_argument("--no-fe2", action="store_true", help="skip the FE² part")
    ap.add_argument(
        "--knob",
        action="append",
        choices=sorted(SWEEPS),
        default=None,
        help="run only this RVE sweep (repeatable): its rows and their reference; no error floor, "
        "tangents, presets or FE² (not with --write)",
    )
    ap.add_argument(
        "--write", action="store_true", help="rewrite docs/tradeoffs.md's tables and docs/img/*.png"
    )
    ap.add_argument(
        "--out", default="/tmp/femdem_bench_tradeoffs", help="folder for FE² outputs and results.json"
    )
    ap.add_argument(
        "--replot", metavar="JSON", help="only redo docs/tradeoffs.md and the plots from a results.json"
    )
    a = ap.parse_args(argv)
    if a.knob and a.write:
        ap.error("--knob runs a part of the tables: --write would replace the full tables with it")
    if a.replot:
        import json

        with open(a.replot) as f:
            d = json.load(f)
        imgs = plots(d["rows"], d["fe2_rows"], os.path.join(ROOT, "docs", "img"), d["presets"], d["floor"])
        text = (
            d["text"]
            + "\n\n"
            + "\n".join(f"![{os.path.basename(p)}](img/{os.path.basename(p)})" for p in imgs)
        )
        write_doc(os.path.join(ROOT, "docs", "tradeoffs.md"), text)
        return 0
    seeds = list(range(a.seeds if a.seeds else (1 if a.quick else 3)))
    n_inc = a.increments or (25 if a.quick else 30)
    t_start = time.time()

    def log(msg):
        print(f"[{time.time() - t_start:6.1f}s] {msg}", file=sys.stderr, flush=True)

    mode = ("--quick" if a.quick else "full") + (f", only {', '.join(a.knob)}" if a.knob else "")
    header = f"Machine: {machine()}. Mode: {mode}; run {time.strftime('%Y-%m-%d')}."
    ref_knobs, refs, rows, floor, tangents, presets = rve_sweeps(a.quick, seeds, n_inc, log, only=a.knob)
    parts = [
        header,
        "",
        "### RVE: drained biaxial test, one knob at a time",
        "",
        rve_tables(ref_knobs, refs, rows, floor, tangents, seeds, n_inc, presets),
    ]
    fe2_rows = []
    if not (a.no_fe2 or a.knob):
        fref_knobs, fref, fe2_rows = fe2_sweeps(a.quick, a.out, log)
        parts += [
            "",
            "### FE²: macro mesh, load step, Newton tolerance, RVE tangent, RVE relaxation",
            "",
            fe2_tables(fref_knobs, fref, fe2_rows, a.quick),
        ]
    parts += ["", f"Total wall time {time.time() - t_start:.0f} s."]
    text = "\n".join(parts)
    print(text)
    import json

    os.makedirs(a.out, exist_ok=True)

    def keep(rs):
        return [{k: (v.tolist() if isinstance(v, np.ndarray) else v) for k, v in r.items()} for r in rs]

    with open(os.path.join(a.out, "results.json"), "w") as f:
        json.dump(
            {
                "rows": keep(rows),
                "fe2_rows": keep(fe2_rows),
                "presets": keep(presets),
                "floor": floor,
                "text": text,
            },
            f,
            default=float,
        )
    if a.write:
        imgs = plots(rows, fe2_rows, os.path.join(ROOT, "docs", "img"), presets, floor)
        text += "\n\n" + "\n".join(f"![{os.path.basename(p)}](img/{os.path.basename(p)})" for p in imgs)
        write_doc(os.path.join(ROOT, "docs", "tradeoffs.md"), text)
        write_preset_notes(os.path.join(ROOT, "rve", "preset_notes.json"), presets, time.strftime("%Y-%m-%d"))
        log(f"wrote docs/tradeoffs.md, rve/preset_notes.json and {', '.join(imgs)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
