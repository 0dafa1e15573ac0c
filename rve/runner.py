"""Run a standalone RVE test scene: pack, consolidate, follow the loading path, write the results.

:func:`run_rve_scene` takes a TOML scene (see :mod:`rve.scene` for the schema) and

1. builds the grain templates and their bank (analytic discs / spheres, or level sets);
2. generates a random packing and consolidates it isotropically to ``packing.pressure``
   (:func:`rve.packing.generate`, :func:`rve.packing.consolidate`); strains are measured from
   this consolidated state (``Cell.strain`` is reset to zero);
3. follows the ``[[path]]`` stages increment by increment with :meth:`rve.cell.Cell.deform`;
4. writes into ``output.dir``:

   ``rve.csv``            one row after packing, then every ``output.every`` increments and at
                          each stage end (columns: :data:`BASE_COLUMNS`, the strain ``e_*`` and
                          stress ``s_*`` Voigt components, then the outputs of the requested
                          ``rve.diagnostics``, evaluated after every increment, the packing
                          being their reference state);
   ``stress_strain.png``  q/p against the axial strain; ``volumetric_strain.png``;
   ``friction_angle.png`` mobilized friction angle; both against the axial strain;
   ``vtu/grains.pvd``     VTU snapshots of the grains (:mod:`rve.vtk`) for ParaView;
   ``checkpoints/``       ``Cell.save`` after packing (``packed.npz``) and at each stage end
                          (``stage_<i>_<name>.npz``), each with a ``<tag>.progress.json``
                          record, the latest copied to ``progress.json``; ``restart=True``
                          continues from ``progress.json`` (copy an older record over it to go
                          back to that checkpoint);
   ``scene.json``         the validated scene with every default filled in.

``axial_strain`` (compression positive) is along the axis of the first stage that names one
(biaxial, triaxial, pure_shear, undrained; else the last axis); ``volumetric_strain`` is
``-trace(e)`` (compression positive). Stresses are tension positive, p and q from
:func:`rve.homogenize.invariants` (p compression positive).
"""

from __future__ import annotations

import csv as _csv
import dataclasses
import json
import math
import os
import time
import warnings
from dataclasses import dataclass, field

import numpy as np

from .scene import (VOIGT_NAMES, RVEScene, SceneError, load_rve_scene, read_library, read_mask, stage_controls,
                    stage_spin)

__all__ = ["RunResult", "run_rve_scene", "build_bank", "BASE_COLUMNS", "estimate_rve_scene"]

BASE_COLUMNS = ("stage", "increment", "stage_increment", "steps", "time", "axial_strain", "volumetric_strain",
                "p", "q", "q_over_p", "friction_angle", "void_ratio", "coordination", "sliding_fraction",
                "n_contacts", "unbalanced_force", "kinetic_energy", "kinetic_to_elastic", "inertial_number")
PROGRESS_FILE = "progress.json"


@dataclass
class RunResult:
    """What a run produced. ``result["q"]`` is a column of the time series (numpy array)."""

    scene: RVEScene
    out_dir: str
    columns: dict
    csv: str | None
    plots: list
    vtu: list
    pvd: str | None
    checkpoints: list
    packing: dict
    stages: list
    cell: object
    timings: dict = field(default_factory=dict)
    restarted_from: str | None = None

    def __getitem__(self, name) -> np.ndarray:
        return self.columns[name]

    def stage_rows(self, name_or_index) -> np.ndarray:
        """Boolean mask of the rows of one stage (by name or index; -1 = the packing row)."""
        idx = name_or_index
        if isinstance(name_or_index, str):
            idx = [s["name"] for s in self.stages].index(name_or_index)
        return self.columns["stage"] == idx


# ------------------------------------------------------------------------------------------------
# templates and bank
# ------------------------------------------------------------------------------------------------
def _levelset(spec, dim, cache):
    from . import shapes

    p, c = spec.params, spec.cells_across
    s = spec.shape
    if s == "disc":
        return shapes.disc(0.5, cells_across=c)
    if s == "sphere":
        return shapes.sphere(0.5, cells_across=c)
    if s == "ellipse":
        return shapes.ellipse(p["a"], p["b"], cells_across=c)
    if s == "ellipsoid":
        return shapes.ellipsoid(p["a"], p["b"], p["c"], cells_across=c)
    if s == "superellipse":
        return shapes.superellipse(p["a"], p["b"], p["n"], cells_across=c)
    if s == "superquadric":
        return shapes.superquadric(p["a"], p["b"], p["c"], p["e1"], p["e2"], cells_across=c)
    if s == "polygon":
        poly = (p["sides"], p["circumradius"]) if "sides" in p else np.array(p["vertices"])
        return shapes.rounded_polygon(poly, p["corner_radius"], cells_across=c)
    if s == "polyhedron":
        return shapes.rounded_polyhedron(np.array(p["vertices"]), p["corner_radius"], cells_across=c)
    if s == "image":
        mask = read_mask(spec.file, p["key"], p["label"])
        if not mask.any():
            raise ValueError(f"label {p['label']!r} selects no voxel")
        f = shapes.from_image if dim == 2 else shapes.from_voxels
        return f(mask, spacing=p["spacing"], smooth=p["smooth"])
    if s == "library":
        if spec.file not in cache:
            cache[spec.file] = read_library(spec.file)
        return cache[spec.file][p["index"]]
    raise ValueError(f"shape {s!r}")


def build_bank(scene: RVEScene):
    """The template bank of a scene: :func:`rve.engine.disc_bank` when every grain is an analytic
    disc / sphere, else a :class:`rve.template.TemplateBank` of level-set templates (analytic
    ones as exact disc / sphere templates)."""
    from .engine import disc_bank

    dim = scene.dim
    if scene.all_analytic:
        return disc_bank([0.5] * len(scene.templates), dim=dim)
    from .template import GrainTemplate, disc_template, pack_templates, sphere_template

    temps, cache = [], {}
    for spec in scene.templates:
        try:
            if not spec.levelset:
                make = disc_template if dim == 2 else sphere_template
                t = make(0.5, cells_across=spec.cells_across, max_node_spacing_fraction=spec.node_spacing_fraction,
                         name=spec.name)
            else:
                ls = _levelset(spec, dim, cache)
                t = GrainTemplate.from_levelset(ls, max_node_spacing_fraction=spec.node_spacing_fraction,
                                                name=spec.name)
        except ValueError as exc:
            raise SceneError(f"{spec.where} (shape {spec.shape!r}): {exc}") from None
        temps.append(t)
    return pack_templates(temps)


# ------------------------------------------------------------------------------------------------
# helpers
# ------------------------------------------------------------------------------------------------
def _atomic_json(path, obj):
    from .util.files import atomic_write

    atomic_write(path, json.dumps(obj, indent=1, default=_json_default), what="a run record")


def _json_default(o):
    if isinstance(o, np.ndarray):
        return o.tolist()
    if isinstance(o, (np.floating, np.integer)):
        return o.item()
    if dataclasses.is_dataclass(o):
        return dataclasses.asdict(o)
    return str(o)


def _scene_echo(scene: RVEScene) -> dict:
    d = {f.name: getattr(scene, f.name) for f in dataclasses.fields(scene) if f.name != "raw"}
    return json.loads(json.dumps(d, default=_json_default))


def _plot_axis(scene: RVEScene) -> int:
    for st in scene.path:
        if st.kind in ("biaxial", "triaxial", "pure_shear", "undrained"):
            return st.axis
    return scene.dim - 1


def _columns(scene: RVEScene, diag_outputs) -> list:
    names = VOIGT_NAMES[scene.dim]
    cols = list(BASE_COLUMNS) + [f"e_{c}" for c in names] + [f"s_{c}" for c in names]
    base = set(cols)
    for d in diag_outputs:
        cols.append(d if d not in base else f"diag_{d}")
    return cols


def _make_tracker(scene: RVEScene):
    if not scene.output.diagnostics:
        return None
    from . import diagnostics

    return diagnostics.DiagnosticsTracker(list(scene.output.diagnostics), scene.dim)


def _fmt(v) -> str:
    if isinstance(v, (int, np.integer)):
        return str(int(v))
    v = float(v)
    return repr(v) if math.isfinite(v) else ("nan" if math.isnan(v) else ("inf" if v > 0 else "-inf"))


class _Series:
    """The CSV time series, written row by row (flushed, so it is whole up to the last row after a
    kill), mirrored in memory. A new series is written to a hidden file beside ``path`` that
    replaces ``path`` (the previous run's CSV) with its first row, and ``on_first`` runs then."""

    def __init__(self, path, columns, keep_rows=None, on_first=None):
        self.path, self.columns = path, columns
        self.on_first = on_first
        self.rows: list = []
        if keep_rows and path:
            try:
                with open(path, newline="") as fh:
                    r = list(_csv.reader(fh))
                if r and r[0] == columns and len(r) > keep_rows:
                    self.rows = [[float(x) for x in row] for row in r[1:1 + keep_rows]]
            except (OSError, ValueError):
                self.rows = []
            if not self.rows:
                warnings.warn(f"restart: {path} does not hold the {keep_rows} rows recorded at the checkpoint; "
                              "the time series starts again at the checkpoint", RuntimeWarning, stacklevel=3)
        self.fh = None
        self.staged = None
        if path:
            from .util.files import file_mode

            self.staged = os.path.join(os.path.dirname(path), f".{os.path.basename(path)}.new")
            self.fh = open(self.staged, "w", newline="")
            os.chmod(self.staged, file_mode())
            self.w = _csv.writer(self.fh)
            self.w.writerow(columns)
            for row in self.rows:
                self.w.writerow([_fmt(x) for x in row])
            self.fh.flush()
            if self.rows:
                self._commit()

    def _commit(self):
        if self.staged is not None:
            os.replace(self.staged, self.path)  # the open file keeps its rows coming
            self.staged = None
        if self.on_first is not None:
            self.on_first()
            self.on_first = None

    def add(self, values: dict):
        row = [values.get(c, math.nan) for c in self.columns]
        self.rows.append([float(x) for x in row])
        if self.fh:
            self.w.writerow([_fmt(x) for x in row])
            self.fh.flush()
            self._commit()
        elif self.on_first is not None:
            self.on_first()
            self.on_first = None

    def close(self):
        if self.fh:
            self.fh.close()
            self.fh = None
        if self.staged is not None:  # no row was written: the previous run's CSV stays
            os.unlink(self.staged)
            self.staged = None

    def arrays(self) -> dict:
        a = np.array(self.rows, dtype=float).reshape(-1, len(self.columns))
        out = {c: a[:, k] for k, c in enumerate(self.columns)}
        for c in ("stage", "increment", "stage_increment", "steps", "n_contacts"):
            out[c] = out[c].astype(np.int64)
        return out


def _row(cell, r, stage, inc, sinc, axis, names, diag) -> dict:
    dim = cell.dim
    e = cell.strain
    d = r.diagnostics
    ind = r.indicators
    v = {"stage": stage, "increment": inc, "stage_increment": sinc, "steps": cell.sim.step_count,
         "time": cell.sim.time, "axial_strain": -e[axis], "volumetric_strain": -float(np.sum(e[:dim])),
         "p": d["p"], "q": d["q"], "q_over_p": d["q"] / d["p"] if d["p"] > 0 else math.nan,
         "friction_angle": d["friction_angle"], "void_ratio": d["void_ratio"], "coordination": d["coordination"],
         "sliding_fraction": d["sliding_fraction"], "n_contacts": d["n_contacts"],
         "unbalanced_force": ind["unbalanced_force"], "kinetic_energy": ind["kinetic_energy"],
         "kinetic_to_elastic": ind["kinetic_to_elastic"], "inertial_number": ind["inertial_number"]}
    for k, c in enumerate(names):
        v[f"e_{c}"] = e[k]
        v[f"s_{c}"] = r.stress[k]
    base = set(v)
    for k, val in (diag or {}).items():
        key = k if k not in base else f"diag_{k}"
        v[key] = float(val) if np.ndim(val) == 0 else math.nan
    return v


def _plots(scene: RVEScene, cols: dict, out_dir: str) -> list:
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    if len(cols["stage"]) < 2:
        return []
    ea = 100.0 * cols["axial_strain"]
    stages = cols["stage"]
    bounds = [ea[k] for k in range(1, len(stages)) if stages[k] != stages[k - 1] and stages[k - 1] >= 0]
    axis_name = "xyz"[_plot_axis(scene)]
    xlabel = f"axial strain $-\\varepsilon_{{{axis_name}{axis_name}}}$ (%)"
    out = []

    def fig(fname, series, ylabel, title):
        f = Figure(figsize=(6.0, 4.2), dpi=110)
        FigureCanvasAgg(f)
        ax = f.add_subplot(111)
        for y, lab in series:
            ax.plot(ea, y, marker=".", ms=3, lw=1.2, label=lab)
        for b in bounds:
            ax.axvline(b, color="0.7", lw=0.8, ls="--")
        ax.set_xlabel(xlabel)
        ax.set_ylabel(ylabel)
        ax.set_title(f"{scene.name}: {title}", fontsize=10)
        ax.grid(alpha=0.3)
        if len(series) > 1:
            ax.legend(fontsize=8)
        f.tight_layout()
        p = os.path.join(out_dir, fname)
        f.savefig(p)
        out.append(p)

    fig("stress_strain.png", [(cols["q_over_p"], "q/p")], "q / p", "stress ratio")
    fig("volumetric_strain.png", [(100.0 * cols["volumetric_strain"], "volumetric")],
        "volumetric strain $-\\mathrm{tr}\\,\\varepsilon$ (%) (compression +)", "volumetric strain")
    fig("friction_angle.png", [(cols["friction_angle"], "mobilized")], "mobilized friction angle (deg)",
        "mobilized friction angle")
    return out


def _release_shear(cell, pk) -> int:
    """Periodic cell: servo every component (normal -pressure, shear 0) until within tolerance."""
    nv, dim, p = cell.nv, cell.dim, pk["pressure"]
    tgt = np.zeros(nv)
    tgt[:dim] = -p
    steps = 0
    while steps < pk["max_steps"]:
        r = cell.deform(np.zeros(nv), stress_target=tgt, steps=pk["check_every"])
        steps += pk["check_every"]
        if np.max(np.abs(r.stress - tgt)) / p < pk["tol"] and r.indicators["unbalanced_force"] < pk["unbalanced_tol"]:
            cell.sim.cell.L[:] = 0.0
            return steps
    cell.sim.cell.L[:] = 0.0
    raise RuntimeError(f"packing.shear_free: the shear stresses did not relax to zero in {pk['max_steps']} steps "
                       f"(stress {np.round(r.stress, 6).tolist()}); raise packing.max_steps or set shear_free = false")


# ------------------------------------------------------------------------------------------------
# the run
# ------------------------------------------------------------------------------------------------
def estimate_rve_scene(sc: RVEScene):
    """An :class:`rve.util.cost.Estimate` of a validated scene: memory of its grains and templates,
    time of its packing and loading path (grains x steps at the engine's measured rate)."""
    from .util.cost import PACKING_STEPS, Estimate, rve_cost

    steps = min(sc.packing["max_steps"], PACKING_STEPS) + sum(
        s.increments * (s.steps_per_increment or sc.knobs.steps_per_increment) for s in sc.path)
    grids = sum(t.cells_across ** sc.dim * 8.0 for t in sc.templates if t.levelset)
    b, sec = rve_cost(sc.dim, sc.n, steps, not sc.all_analytic, grids)
    kind = "level-set grains" if not sc.all_analytic else ("discs" if sc.dim == 2 else "spheres")
    return Estimate(b, sec, [f"{sc.n} {kind}, {len(sc.templates)} template(s), about {steps:.3g} DEM steps"])


def _progress_record(ck_dir: str, sc: RVEScene) -> tuple[dict | None, list]:
    """The newest checkpoint record whose checkpoint file is intact (``progress.json``, else the
    per-checkpoint records newest first), and notes on the ones passed over."""
    notes, cands = [], [os.path.join(ck_dir, PROGRESS_FILE)]
    try:
        recs = [os.path.join(ck_dir, f) for f in os.listdir(ck_dir) if f.endswith(".progress.json")]
    except OSError:
        recs = []
    cands += sorted(recs, key=os.path.getmtime, reverse=True)
    for path in cands:
        if not os.path.exists(path):
            continue
        try:
            with open(path) as fh:
                rec = json.load(fh)
            ck = os.path.join(ck_dir, rec["checkpoint"])
            with np.load(ck, allow_pickle=False) as z:
                z.files  # noqa: B018 - reads the zip directory: a truncated file fails here
                for k in z.files:
                    z[k]
            return rec, notes
        except Exception as exc:  # noqa: BLE001 - any unreadable record or checkpoint falls back
            notes.append(f"{os.path.basename(path)} (or its checkpoint) is unreadable ({type(exc).__name__}); "
                         "falling back to an older checkpoint")
    return None, notes


#: scene fields that decide the physics of a run: a restart may not change them
_PHYSICS = ("dim", "mode", "seed", "templates", "sizes", "n", "density", "law", "stiffness_ratio", "engine",
            "packing", "knobs")


def _leaves(obj, prefix: str, out: dict) -> dict:
    if isinstance(obj, dict):
        for k, v in obj.items():
            _leaves(v, f"{prefix}.{k}", out)
    elif isinstance(obj, list) and any(isinstance(v, (dict, list)) for v in obj):
        for k, v in enumerate(obj):
            _leaves(v, f"{prefix}[{k}]", out)
    else:
        out[prefix] = obj
    return out


def _physics_changes(old: dict, sc: RVEScene, done: int) -> list:
    """``key: old -> new`` for each physics leaf (and each completed stage) that changed."""
    new = _scene_echo(sc)
    a, b = {}, {}
    for k in _PHYSICS:
        if k in old:
            _leaves(old[k], k, a)
            _leaves(new[k], k, b)
    for i in range(done + 1):
        _leaves(old.get("path", [])[i] if i < len(old.get("path", [])) else None, f"path[{i}]", a)
        _leaves(new["path"][i], f"path[{i}]", b)
    return [f"{k}: {json.dumps(a.get(k))} -> {json.dumps(b.get(k))}" for k in sorted(set(a) | set(b))
            if a.get(k) != b.get(k)]


def run_rve_scene(scene, out_dir=None, progress: bool = True, restart: bool = False,
                  preset: str | None = None, log=None) -> RunResult:
    """Validate and run a standalone RVE scene (TOML path, dict or :class:`RVEScene`).

    out_dir overrides ``output.dir``. restart=True continues from the last intact checkpoint in
    ``<out_dir>/checkpoints`` (after packing or after a completed stage); without one it is an
    error, as is a scene whose physics or completed stages changed. ``log`` (e.g. ``print``):
    called with a start-up line and one line per increment (for runs without a progress bar).
    A new run in a folder with older results replaces their CSV and ``scene.json`` only when it
    has its first row. Returns a :class:`RunResult`.
    """
    from tqdm.auto import tqdm

    from .cell import Cell
    from .packing import consolidate, generate

    t_start = time.perf_counter()
    sc = scene if isinstance(scene, RVEScene) else load_rve_scene(scene, preset=preset)
    out = os.path.abspath(out_dir or sc.output.dir)
    ck_dir = os.path.join(out, "checkpoints")
    vtu_dir = os.path.join(out, "vtu")
    os.makedirs(out, exist_ok=True)
    if sc.output.checkpoint:
        os.makedirs(ck_dir, exist_ok=True)
    dim = sc.dim
    names = VOIGT_NAMES[dim]
    axis = _plot_axis(sc)
    timings = {}
    tracker = _make_tracker(sc)
    cols = _columns(sc, tracker.outputs if tracker is not None else ())
    vtu_kw = dict(surface=sc.output.vtu_surface, disc_segments=sc.output.disc_segments,
                  sphere_points=sc.output.sphere_points)
    from .vtk import PVDCollection

    prog_path = os.path.join(ck_dir, PROGRESS_FILE)
    state = None
    if restart:
        state, notes = _progress_record(ck_dir, sc)
        if state is None:
            raise SceneError(f"restart: no intact checkpoint in {ck_dir!r}" + (f" ({'; '.join(notes)})" if notes else "")
                             + "; allowed: a folder a run with output.checkpoint = true wrote into; or run "
                             "without --restart to start from the beginning")
        for note in notes:
            warnings.warn(f"restart: {note}", RuntimeWarning, stacklevel=2)
        if state.get("scene") != sc.name:
            raise SceneError(f"restart: the checkpoints in {ck_dir} belong to scene {state.get('scene')!r}, "
                             f"not {sc.name!r}; allowed: the same scene, or restart = false")
        if state["done"] >= len(sc.path):
            raise SceneError(f"restart: {ck_dir} records {state['done'] + 1} completed stages but the scene has "
                             f"{len(sc.path)}; allowed: the scene the checkpoints were written for")
        changed = _physics_changes(state["echo"], sc, state["done"]) if "echo" in state else []
        if changed:
            raise SceneError("restart: the scene's physics changed since the checkpoint: " + "; ".join(changed)
                             + "; allowed: changes to [output] and stages after the checkpoint; undo the change, "
                             "or run without --restart to start again")
    csv_path = os.path.join(out, "rve.csv") if sc.output.csv else None
    series = _Series(csv_path, cols, keep_rows=state["rows"] if state else None,
                     on_first=lambda: _atomic_json(os.path.join(out, "scene.json"), _scene_echo(sc)))
    pvd = PVDCollection(os.path.join(vtu_dir, "grains.pvd"), [tuple(e) for e in state["pvd"]] if state else ())
    checkpoints = list(state["checkpoints"]) if state else []
    stage_info = list(state["stages"]) if state else []
    restarted_from = None

    def checkpoint(tag, done, inc):
        if not sc.output.checkpoint:
            return
        p = os.path.join(ck_dir, f"{tag}.npz")
        cell.save(p)
        checkpoints.append(os.path.basename(p))
        rec = {"scene": sc.name, "done": done, "checkpoint": os.path.basename(p), "rows": len(series.rows),
               "increment": inc, "echo": _scene_echo(sc),
               "pvd": pvd.entries, "packing": pack_summary, "checkpoints": checkpoints, "stages": stage_info,
               "diagnostics": tracker.state_dict() if tracker is not None else None}
        # one record per checkpoint (to go back to any of them: copy it over progress.json), then the latest
        _atomic_json(os.path.join(ck_dir, f"{tag}.progress.json"), rec)
        _atomic_json(prog_path, rec)

    def snapshot(inc):
        if sc.output.vtu:
            pvd.add(cell.sim, f"grains_{inc:06d}.vtu", **vtu_kw)

    try:
        if state is not None:
            restarted_from = os.path.join(ck_dir, state["checkpoint"])
            cell = Cell.load(restarted_from)
            cell.knobs = sc.knobs
            pack_summary = state["packing"]
            first_stage, inc = state["done"] + 1, state["increment"]
            if tracker is not None and state.get("diagnostics") is not None:
                tracker.load_state_dict(state["diagnostics"])
        else:
            t0 = time.perf_counter()
            bank = build_bank(sc)
            timings["templates"] = time.perf_counter() - t0
            t0 = time.perf_counter()
            sim_kw = {k: v for k, v in sc.engine.items() if v is not None}
            cell = generate(bank, sc.packing_spec(), sc.law, density=sc.density, mode=sc.mode, **sim_kw)
            pk = sc.packing
            cell.knobs = dataclasses.replace(cell.knobs, servo_gain=pk["servo_gain"])
            bar = tqdm(desc=f"{sc.name}: packing", unit="step", disable=not progress, leave=False)

            def cb(steps, r):
                bar.update(steps - bar.n)
                bar.set_postfix(p=f"{r.diagnostics['p']:.4g}", unbalanced=f"{r.indicators['unbalanced_force']:.2g}")

            try:
                summ = consolidate(cell, pk["pressure"], compaction_mu=pk["compaction_mu"], tol=pk["tol"],
                                   max_steps=pk["max_steps"], check_every=pk["check_every"],
                                   unbalanced_tol=pk["unbalanced_tol"], progress=cb,
                                   servo_gain=pk["servo_gain"])
            finally:
                bar.close()
            if pk["shear_free"]:
                summ["steps"] += _release_shear(cell, pk)
            timings["packing"] = time.perf_counter() - t0
            cell.knobs = sc.knobs
            cell.strain[:] = 0.0
            r = cell.response()
            pack_summary = {"steps": summ["steps"], "p": r.diagnostics["p"], "void_ratio": r.diagnostics["void_ratio"],
                            "coordination": r.diagnostics["coordination"], "stress": r.stress.tolist(),
                            "dt": cell.sim.dt, "n": cell.sim.state.n, "law": dataclasses.asdict(sc.law)}
            inc = 0
            diag = tracker.evaluate(cell) if tracker is not None else None  # the reference state
            series.add(_row(cell, r, -1, 0, 0, axis, names, diag))
            snapshot(0)
            checkpoint("packed", -1, 0)
            first_stage = 0

        t0 = time.perf_counter()
        total = sum(s.increments for s in sc.path[first_stage:])
        bar = tqdm(total=total, desc=sc.name, unit="inc", disable=not progress)
        try:
            for st in sc.path[first_stage:]:
                de_tot, tgt = stage_controls(st, dim)
                spin_tot = stage_spin(st, dim)
                mask = np.isfinite(tgt)
                s0 = cell.response().stress
                n = st.increments
                row0 = len(series.rows)
                steps0 = cell.sim.step_count
                for k in range(1, n + 1):
                    target = np.where(mask, s0 + (np.where(mask, tgt, 0.0) - s0) * (k / n), np.nan) \
                        if mask.any() else None
                    r = cell.deform(de_tot / n, stress_target=target, steps=st.steps_per_increment,
                                    spin=spin_tot / n)
                    inc += 1
                    # every increment (rates refer to the previous one), written with the row
                    diag = tracker.evaluate(cell, strain_increment=r.strain) if tracker is not None else None
                    if k % sc.output.every == 0 or k == n:
                        series.add(_row(cell, r, st.index, inc, k, axis, names, diag))
                    if sc.output.vtu and ((sc.output.vtu_every and inc % sc.output.vtu_every == 0) or k == n):
                        snapshot(inc)
                    if log is not None:
                        log(f"{st.name} {k}/{n} (increment {inc}): p = {r.diagnostics['p']:.4g}, q/p = "
                            f"{r.diagnostics['q'] / max(r.diagnostics['p'], 1e-300):.4f}, phi = "
                            f"{r.diagnostics['friction_angle']:.2f} deg, unbalanced = "
                            f"{r.indicators['unbalanced_force']:.2g}")
                    bar.update(1)
                    bar.set_postfix(stage=st.name, q_p=f"{r.diagnostics['q'] / max(r.diagnostics['p'], 1e-300):.3f}",
                                    phi=f"{r.diagnostics['friction_angle']:.1f}")
                stage_info.append({"index": st.index, "name": st.name, "kind": st.kind,
                                   "rows": [row0, len(series.rows)], "steps": cell.sim.step_count - steps0,
                                   "final_stress": r.stress.tolist()})
                checkpoint(f"stage_{st.index:02d}_{st.name}", st.index, inc)
        finally:
            bar.close()
        timings["path"] = time.perf_counter() - t0
    finally:
        series.close()

    t0 = time.perf_counter()
    columns = series.arrays()
    plots = _plots(sc, columns, out) if sc.output.plots else []
    timings["plots"] = time.perf_counter() - t0
    timings["total"] = time.perf_counter() - t_start
    folder = os.path.dirname(pvd.path)
    return RunResult(scene=sc, out_dir=out, columns=columns, csv=csv_path, plots=plots,
                     vtu=[os.path.join(folder, f) for _, f in pvd.entries], pvd=pvd.path if pvd.entries else None,
                     checkpoints=[os.path.join(ck_dir, c) for c in checkpoints], packing=pack_summary,
                     stages=stage_info, cell=cell, timings=timings,
                     restarted_from=restarted_from)
