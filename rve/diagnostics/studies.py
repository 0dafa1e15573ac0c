"""Study drivers of the thesis' Chapter 2: a drained test with diagnostics, pressure sweeps, saved runs.

:func:`run_stage` drives a 2D cell along one loading path of :mod:`rve.loading` (the RVE scenes'
registry) while a tracker evaluates the diagnostics after every increment; :func:`run_biaxial` is
its drained biaxial case. :func:`critical_state_line` sweeps pressures to critical state and fits
the line; :func:`parallel_map` runs tests in forked processes; :func:`save_run` writes a study's
numbers and series for the docs' tables.
"""

from __future__ import annotations

import math
import os

import numpy as np

from ..homogenize import invariants
from ..loading import StageSpec, stage_controls, stage_spin
from ..util.docblock import replace_doc_block
from .criteria import summarize_test
from .csl import fit_csl
from .knobs import DiagnosticKnobs
from .tracker import DiagnosticsTracker

__all__ = [
    "CHAPTER2_NAMES",
    "CHAPTER2_CCB_NAMES",
    "run_stage",
    "run_biaxial",
    "chapter2_sample",
    "run_triaxial",
    "parallel_map",
    "critical_state_line",
    "save_run",
    "seed_stats",
    "format_mean_std",
    "THESIS_ASPECT",
    "seeds_note",
    "cost_note",
    "printed_by",
    "write_doc_block",
]


# ============================================================================ drivers
CHAPTER2_NAMES = (
    "friction_angle",
    "stress_contacts",
    "peak_sums",
    "peak",
    "critical_state",
    "strain",
    "void_ratio",
    "sliding",
    "coordination",
    "fabric",
)
CHAPTER2_CCB_NAMES = ("ccb_strain_rate", "dilation_angle", "critical_state_criterion", "mechanisms")


def run_stage(
    cell,
    stage,
    steps_per_increment=None,
    strain_rate=None,
    names=CHAPTER2_NAMES,
    knobs: DiagnosticKnobs | None = None,
    progress=None,
    record_fields=(),
) -> dict:
    """Drive a 2D cell along one loading stage (a :class:`rve.loading.StageSpec` of any registered
    path) in ``stage.increments`` equal increments, evaluating the diagnostics after each one.

    The stage's stress targets are held from the first increment on (a drained test, as in the
    thesis' Chapter 2), not ramped from the current stress as an RVE scene ramps them.
    steps_per_increment, or strain_rate (of the largest strain component, 1/time): DEM steps per
    increment. record_fields: increment indices at which to keep (pos, displacement over that
    increment, dt) for velocity-field plots. Returns arrays by output name, with axial_strain
    (compression along ``stage.axis``), time, stress_xx, stress_yy, p, q, plus "fields" and
    "tracker".
    """
    return _drained_test(
        cell, stage, "run_stage", steps_per_increment, strain_rate, names, knobs, progress, record_fields
    )


def run_biaxial(
    cell,
    lateral_stress,
    axial_strain,
    increments,
    steps_per_increment=None,
    strain_rate=None,
    names=CHAPTER2_NAMES,
    knobs: DiagnosticKnobs | None = None,
    axis=1,
    progress=None,
    record_fields=(),
) -> dict:
    """Drained biaxial test: compress along ``axis`` by ``axial_strain`` (> 0, compression) in
    ``increments`` equal strain increments while the other normal stress is held at
    -``lateral_stress`` (servo), evaluating the diagnostics after each increment: the
    ``biaxial`` loading path of :mod:`rve.loading` run by :func:`run_stage` (see there for the
    other arguments and what it returns).
    """
    if cell.dim != 2:
        raise ValueError("run_biaxial: 2D cells only")
    if not axial_strain > 0 or increments < 1:
        raise ValueError(
            f"run_biaxial: axial_strain {axial_strain!r} > 0 and increments {increments!r} >= 1 needed"
        )
    stage = StageSpec(
        index=0,
        name="biaxial",
        kind="biaxial",
        increments=increments,
        axis=axis,
        strain=axial_strain,
        confining=float(lateral_stress),
    )
    return _drained_test(
        cell, stage, "run_biaxial", steps_per_increment, strain_rate, names, knobs, progress, record_fields
    )


def _drained_test(cell, stage, who, steps_per_increment, strain_rate, names, knobs, progress, record_fields):
    dim = cell.dim
    if dim != 2:
        raise ValueError(f"{who}: 2D cells only")
    increments = stage.increments
    de_total, target = stage_controls(stage, dim)
    de = de_total / increments
    w = stage_spin(stage, dim)
    spin = w / increments if np.any(w) else None
    if steps_per_increment is None:
        if strain_rate is None:
            raise ValueError(f"{who}: give steps_per_increment or strain_rate")
        steps_per_increment = max(1, int(math.ceil(float(np.max(np.abs(de))) / (strain_rate * cell.sim.dt))))
    names = tuple(names)
    if "friction_angle" not in names:
        names = ("friction_angle",) + names
    for req in ("strain", "void_ratio"):
        if req not in names:
            names = names + (req,)
    tr = DiagnosticsTracker(names, dim, knobs)
    cols = {k: [] for k in tr.outputs}
    extra = {"axial_strain": [], "time": [], "stress_xx": [], "stress_yy": [], "p": [], "q": []}
    fields_out = {}
    eps_ax = 0.0

    def record(vals):
        for k in tr.outputs:
            cols[k].append(vals[k])
        s = cell.stress_tensor()
        inv = invariants(s)
        extra["axial_strain"].append(eps_ax)
        extra["time"].append(cell.sim.time)
        extra["stress_xx"].append(float(s[0, 0]))
        extra["stress_yy"].append(float(s[1, 1]))
        extra["p"].append(inv["p"])
        extra["q"].append(inv["q"])

    record(tr.evaluate(cell))
    for k in range(increments):
        keep = k in record_fields
        if keep:
            p0 = cell.sim.state.pos.copy()
            h0 = cell.sim.cell.h.copy()
            t0 = cell.sim.time
        cell.deform(de, stress_target=target, steps=steps_per_increment, spin=spin)
        eps_ax += -de[stage.axis]
        if keep:
            fields_out[k] = _field_record(cell, p0, h0, t0)
        record(tr.evaluate(cell))
        if progress is not None:
            progress(k, {kk: v[-1] for kk, v in cols.items()})
    out = {k: np.asarray(v, float) for k, v in cols.items()}
    out.update({k: np.asarray(v, float) for k, v in extra.items()})
    out["fields"] = fields_out
    out["tracker"] = tr
    return out


def _field_record(cell, p0, h0, t0):
    sim = cell.sim
    pos = sim.state.pos
    if any(sim.cell.periodic):
        s1 = pos @ np.linalg.inv(sim.cell.h).T
        s0 = p0 @ np.linalg.inv(h0).T
        ds = s1 - s0
        ds -= np.round(ds)
        dx = (s0 + ds) @ sim.cell.h.T - p0
    else:
        dx = pos - p0
    return {"pos": pos.copy(), "dx": dx, "dt": sim.time - t0, "radius": sim.radius.copy()}


def save_run(out: dict, directory: str, name: str):
    """Write a study's summary numbers to ``<name>.json`` and its series to ``<name>.npz``.

    ``out["series"]`` is one dict of arrays or a list of them (one per test); its arrays are saved
    as ``<key>_<i>``. Everything else in ``out`` goes to the JSON, numpy scalars as numbers, other
    objects as their ``str``; the keys ``series``, ``fields`` and ``tracker`` are left out at any
    depth. ``directory`` is created if missing; both files are written atomically. The Chapter 2
    examples use it for the docs' tables.
    """
    import json
    import os

    from ..util.files import atomic_savez, atomic_write

    os.makedirs(directory, exist_ok=True)

    def clean(v):
        if isinstance(v, dict):
            return {str(k): clean(x) for k, x in v.items() if k not in ("series", "fields", "tracker")}
        if isinstance(v, (list, tuple)):
            return [clean(x) for x in v]
        if isinstance(v, (np.floating, np.integer, np.bool_)):
            return v.item()
        return v if isinstance(v, (int, float, str, bool, type(None))) else str(v)

    numbers = clean({k: v for k, v in out.items() if k != "series"})
    atomic_write(
        os.path.join(directory, name + ".json"), json.dumps(numbers, indent=1), what="a study's numbers"
    )
    series = out["series"] if isinstance(out["series"], list) else [out["series"]]
    arrays = {f"{k}_{i}": v for i, s in enumerate(series) for k, v in s.items() if isinstance(v, np.ndarray)}
    atomic_savez(os.path.join(directory, name + ".npz"), arrays, compressed=True, what="a study's series")


def chapter2_sample(cfg: dict, mu: float = 0.5):
    """The consolidated Chapter 2 sample of a study's configuration (``n``, ``mode``, ``seed``,
    ``pressure``, ``aspect``; contact friction ``mu`` during consolidation):
    :func:`rve.packing.chapter2_recipe`. Returns (cell, consolidation summary)."""
    from ..packing import chapter2_recipe

    return chapter2_recipe(
        n=cfg["n"],
        mode=cfg["mode"],
        seed=cfg["seed"],
        pressure=cfg["pressure"],
        mu=mu,
        aspect=cfg.get("aspect", (1.0, 1.0)),
    )


def run_triaxial(cell, lateral_stress, axial_strain, increments, strain_rate) -> dict:
    """Drained triaxial compression of a 3D cell along z at constant lateral stress: ``increments``
    equal axial strain increments of ``axial_strain`` in all (> 0, compression), each over
    max(1, ceil(de / (strain_rate dt))) DEM steps, with the lateral normal stresses servoed to
    -``lateral_stress``. Returns the series after the start and every increment (arrays; strains
    compression positive): axial_strain, equivalent_strain (2/3 (e_ax - e_lat)),
    volumetric_strain, s_xx, s_yy, s_zz, p, q, friction_angle, void_ratio, coordination; and
    steps (the DEM steps taken)."""
    if cell.dim != 3:
        raise ValueError("run_triaxial: 3D cells only")
    if not axial_strain > 0 or increments < 1:
        raise ValueError(
            f"run_triaxial: axial_strain {axial_strain!r} > 0 and increments {increments!r} >= 1 needed"
        )
    n = int(increments)
    de_ax = axial_strain / n
    steps = max(1, int(math.ceil(de_ax / (strain_rate * cell.sim.dt))))
    de = np.zeros(6)
    de[2] = -de_ax
    target = np.full(6, np.nan)
    target[:2] = -lateral_stress
    keys = ("axial_strain", "equivalent_strain", "volumetric_strain", "s_xx", "s_yy", "s_zz", "p", "q")
    rows = {k: [] for k in (*keys, "friction_angle", "void_ratio", "coordination")}

    def record(r):
        s = r.stress_tensor
        inv = invariants(s)
        e = -np.asarray(cell.strain[:3], float)
        rows["axial_strain"].append(e[2])
        rows["equivalent_strain"].append(2.0 / 3.0 * (e[2] - 0.5 * (e[0] + e[1])))
        rows["volumetric_strain"].append(float(np.sum(e)))
        for k, ij in (("s_xx", 0), ("s_yy", 1), ("s_zz", 2)):
            rows[k].append(float(s[ij, ij]))
        for k in ("p", "q", "friction_angle"):
            rows[k].append(inv[k])
        for k in ("void_ratio", "coordination"):
            rows[k].append(r.diagnostics[k])

    record(cell.response())
    for _ in range(n):
        record(cell.deform(de, stress_target=target, steps=steps))
    out = {k: np.asarray(v, float) for k, v in rows.items()}
    out["steps"] = steps * n
    return out


def parallel_map(fn, items, workers=1) -> list:
    """[fn(x) for x in items], in ``workers`` forked processes when workers > 1 (each runs the
    engine's serial kernels; fn and the items' results must pickle; fn must be importable, e.g.
    module-level in the script run)."""
    items = list(items)
    if workers <= 1 or len(items) <= 1:
        return [fn(x) for x in items]
    import multiprocessing as mp

    with mp.get_context("fork").Pool(min(workers, len(items))) as pool:
        return pool.map(fn, items, chunksize=1)


def _csl_one(args):
    make_cell, p, kw = args
    cell = make_cell(p)
    s = run_biaxial(cell, p, **kw)
    summ = summarize_test(s, kw.get("knobs"))
    return p, summ, {k: v for k, v in s.items() if isinstance(v, np.ndarray)}


def critical_state_line(
    make_cell,
    pressures,
    axial_strain=0.3,
    increments=60,
    steps_per_increment=None,
    strain_rate=None,
    p_ref=None,
    knobs=None,
    workers=1,
    names=CHAPTER2_NAMES,
) -> dict:
    """Pressure sweep to critical state and the CSL (thesis Sec. 3.4 procedure).

    make_cell(p) -> a consolidated 2D Cell at isotropic pressure p; each is sheared in drained
    biaxial compression at constant lateral stress p (``run_biaxial``), and its critical state
    (p_cs, e_cs, Phi_cs) is read from the test's series (``summarize_test``). The CSL
    e = Gamma - lambda log10(p / p_ref) is fitted through (p_cs, e_cs); p_ref defaults to the
    geometric mean of the pressures. workers > 1 runs tests in forked processes (make_cell must
    then be a module-level function).
    """
    kw = {
        "axial_strain": axial_strain,
        "increments": increments,
        "steps_per_increment": steps_per_increment,
        "strain_rate": strain_rate,
        "knobs": knobs,
        "names": names,
    }
    jobs = [(make_cell, float(p), kw) for p in pressures]
    res = parallel_map(_csl_one, jobs, workers)
    pcs = np.array([r[1]["p_cs"] for r in res])
    ecs = np.array([r[1]["e_cs"] for r in res])
    phis = np.array([r[1]["phi_cv"] for r in res])
    p_ref = float(np.exp(np.mean(np.log(pcs)))) if p_ref is None else float(p_ref)
    fit = fit_csl(pcs, ecs, p_ref)
    return {
        "pressures": np.array([r[0] for r in res]),
        "p_cs": pcs,
        "e_cs": ecs,
        "phi_cs_each": phis,
        "Phi_cs": float(np.mean(phis)),
        "cs_found": np.array([r[1]["cs_found"] for r in res]),
        **fit,
        "series": [r[2] for r in res],
    }


# ============================================================================ over seeds


def seed_stats(values) -> tuple[float, float, int]:
    """(mean, sample standard deviation, count) of the finite values (std NaN for one value)."""
    x = np.asarray(values, float)
    x = x[np.isfinite(x)]
    if x.size == 0:
        return float("nan"), float("nan"), 0
    return float(x.mean()), (float(x.std(ddof=1)) if x.size > 1 else float("nan")), int(x.size)


def format_mean_std(values, digits=2, unit="") -> str:
    """``"m +/- s"`` of :func:`seed_stats` (just ``m`` for one value, ``n/a`` for none)."""
    m, s, n = seed_stats(values)
    if n == 0:
        return "n/a"
    if n == 1:
        return f"{m:.{digits}f}{unit}"
    return f"{m:.{digits}f} +/- {s:.{digits}f}{unit}"


#: the thesis' Fig. 2.10 core (width x height): the Chapter 2 studies' ``--aspect thesis``
THESIS_ASPECT = (25.3, 22.15)


def seeds_note(seeds) -> str:
    """``Mean +/- std over N seeds (s1, s2, ...)``: how a seeds table's numbers were taken."""
    return f"Mean +/- std over {len(seeds)} seeds ({', '.join(map(str, seeds))})"


def cost_note(seconds: float, loadavg=None) -> str:
    """``S s in all (load average L on C cores)``: a run's cost on the shared machine
    (``loadavg`` as ``os.getloadavg()`` gives it; now when None)."""
    load = os.getloadavg() if loadavg is None else loadavg
    return f"{seconds:.0f} s in all (load average {load[0]:.1f} on {os.cpu_count()} cores)"


def printed_by(script: str, seeds, cfg: dict, args: str = "") -> str:
    """The command that prints a Chapter 2 seeds table: ``python examples/SCRIPT --seeds ...
    --n N`` + ``args`` + ``--mode box`` / ``--aspect thesis`` where ``cfg`` has them."""
    return (
        f"Printed by `python examples/{script} --seeds {' '.join(map(str, seeds))} --n {cfg['n']}{args}"
        + (" --mode box" if cfg["mode"] == "box" else "")
        + (" --aspect thesis" if tuple(cfg.get("aspect", (1, 1))) == THESIS_ASPECT else "")
        + "`."
    )


#: the one doc-block writer (:func:`rve.util.docblock.replace_doc_block`), under its old name for one release
write_doc_block = replace_doc_block
