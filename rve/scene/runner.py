"""Run a standalone RVE scene: pack, consolidate, follow the loading path, write the results.

:func:`run_rve_scene` takes a TOML scene (:mod:`rve.scene.schema`) and

1. builds the grain templates and their bank (:mod:`rve.scene.builder`);
2. generates a random packing and consolidates it isotropically to ``packing.pressure``
   (:func:`rve.packing.generate`, :func:`rve.packing.consolidate`); strains are measured from
   this consolidated state (``Cell.strain`` is reset to zero);
3. follows the ``[[path]]`` stages increment by increment with :meth:`rve.cell.Cell.deform`, each
   stage's controls from its loading path (:mod:`rve.loading`), stress targets ramped linearly
   from the stress at the start of the stage;
4. writes into ``output.dir``: ``rve.csv`` and the PNG plots (:mod:`rve.scene.outputs`),
   ``vtu/grains.pvd`` (:mod:`rve.scene.vtu`), ``checkpoints/`` with a progress record each
   (:mod:`rve.scene.restart`; ``restart=True`` continues from the latest) and ``scene.json``,
   the validated scene with every default filled in.
"""

from __future__ import annotations

import dataclasses
import os
import time
import warnings
from dataclasses import dataclass, field

import numpy as np

from ..loading import VOIGT_NAMES, stage_controls, stage_spin
from ..util.validation import SceneError
from .builder import build_cell
from .outputs import TimeSeries, columns_of, plot_axis, row_of, scene_echo, write_json, write_plots
from .restart import PROGRESS_FILE, physics_changes, progress_record
from .schema import RVEScene, load_rve_scene
from .vtu import PVDCollection

__all__ = ["RunResult", "run_rve_scene"]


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


def _ramped_target(s0, tgt, mask, k, n):
    """The stress targets of increment k of n: linear from the stage's initial stress s0 to tgt."""
    return np.where(mask, s0 + (np.where(mask, tgt, 0.0) - s0) * (k / n), np.nan) if mask.any() else None


def _checked_restart_record(ck_dir: str, sc: RVEScene) -> dict:
    """The progress record to restart from, or a SceneError saying why there is none."""
    state, notes = progress_record(ck_dir, sc)
    if state is None:
        raise SceneError(
            f"restart: no intact checkpoint in {ck_dir!r}"
            + (f" ({'; '.join(notes)})" if notes else "")
            + "; allowed: a folder a run with output.checkpoint = true wrote into; or run "
            "without --restart to start from the beginning"
        )
    for note in notes:
        warnings.warn(f"restart: {note}", RuntimeWarning, stacklevel=4)
    if state.get("scene") != sc.name:
        raise SceneError(
            f"restart: the checkpoints in {ck_dir} belong to scene {state.get('scene')!r}, "
            f"not {sc.name!r}; allowed: the same scene, or restart = false"
        )
    if state["done"] >= len(sc.path):
        raise SceneError(
            f"restart: {ck_dir} records {state['done'] + 1} completed stages but the scene has "
            f"{len(sc.path)}; allowed: the scene the checkpoints were written for"
        )
    changed = physics_changes(state["echo"], sc, state["done"]) if "echo" in state else []
    if changed:
        raise SceneError(
            "restart: the scene's physics changed since the checkpoint: "
            + "; ".join(changed)
            + "; allowed: changes to [output] and stages after the checkpoint; undo the change, "
            "or run without --restart to start again"
        )
    return state


class _SceneRun:
    """One run of a validated scene: its output files, checkpoints and the cell they follow."""

    def __init__(self, sc: RVEScene, out_dir, progress, restart, log):
        self.sc, self.progress, self.log = sc, progress, log
        self.out = os.path.abspath(out_dir or sc.output.dir)
        self.ck_dir = os.path.join(self.out, "checkpoints")
        os.makedirs(self.out, exist_ok=True)
        if sc.output.checkpoint:
            os.makedirs(self.ck_dir, exist_ok=True)
        self.names = VOIGT_NAMES[sc.dim]
        self.axis = plot_axis(sc)
        self.timings = {}
        self.tracker = None
        if sc.output.diagnostics:
            from ..diagnostics import DiagnosticsTracker

            self.tracker = DiagnosticsTracker(list(sc.output.diagnostics), sc.dim)
        cols = columns_of(sc, self.tracker.outputs if self.tracker is not None else ())
        self.vtu_kw = dict(
            surface=sc.output.vtu_surface,
            disc_segments=sc.output.disc_segments,
            sphere_points=sc.output.sphere_points,
        )
        self.state = _checked_restart_record(self.ck_dir, sc) if restart else None
        state = self.state
        self.csv_path = os.path.join(self.out, "rve.csv") if sc.output.csv else None
        self.series = TimeSeries(
            self.csv_path,
            cols,
            keep_rows=state["rows"] if state else None,
            on_first=lambda: write_json(os.path.join(self.out, "scene.json"), scene_echo(sc)),
        )
        self.pvd = PVDCollection(
            os.path.join(self.out, "vtu", "grains.pvd"), [tuple(e) for e in state["pvd"]] if state else ()
        )
        self.checkpoints = list(state["checkpoints"]) if state else []
        self.stage_info = list(state["stages"]) if state else []
        self.restarted_from = None
        self.cell = None
        self.pack_summary = None

    def checkpoint(self, tag, done, inc):
        if not self.sc.output.checkpoint:
            return
        p = os.path.join(self.ck_dir, f"{tag}.npz")
        self.cell.save(p)
        self.checkpoints.append(os.path.basename(p))
        rec = {
            "scene": self.sc.name,
            "done": done,
            "checkpoint": os.path.basename(p),
            "rows": len(self.series.rows),
            "increment": inc,
            "echo": scene_echo(self.sc),
            "pvd": self.pvd.entries,
            "packing": self.pack_summary,
            "checkpoints": self.checkpoints,
            "stages": self.stage_info,
            "diagnostics": self.tracker.state_dict() if self.tracker is not None else None,
        }
        # one record per checkpoint (to go back to any of them: copy it over progress.json), then the latest
        write_json(os.path.join(self.ck_dir, f"{tag}.progress.json"), rec)
        write_json(os.path.join(self.ck_dir, PROGRESS_FILE), rec)

    def snapshot(self, inc):
        if self.sc.output.vtu:
            self.pvd.add(self.cell.sim, f"grains_{inc:06d}.vtu", **self.vtu_kw)

    def resume(self):
        """The cell and counters of the restart record: (first stage to run, increments done)."""
        from ..cell import Cell

        state = self.state
        self.restarted_from = os.path.join(self.ck_dir, state["checkpoint"])
        self.cell = Cell.load(self.restarted_from)
        self.cell.knobs = self.sc.knobs
        self.pack_summary = state["packing"]
        if self.tracker is not None and state.get("diagnostics") is not None:
            self.tracker.load_state_dict(state["diagnostics"])
        return state["done"] + 1, state["increment"]

    def pack(self):
        """Build, generate and consolidate the packing; its row, snapshot and checkpoint. (0, 0)."""
        from tqdm.auto import tqdm

        sc = self.sc
        bar = tqdm(desc=f"{sc.name}: packing", unit="step", disable=not self.progress, leave=False)

        def cb(steps, r):
            bar.update(steps - bar.n)
            bar.set_postfix(
                p=f"{r.diagnostics['p']:.4g}", unbalanced=f"{r.indicators['unbalanced_force']:.2g}"
            )

        try:
            cell, summ = build_cell(sc, progress=cb, timings=self.timings)
        finally:
            bar.close()
        self.cell = cell
        r = cell.response()
        self.pack_summary = {
            "steps": summ["steps"],
            "p": r.diagnostics["p"],
            "void_ratio": r.diagnostics["void_ratio"],
            "coordination": r.diagnostics["coordination"],
            "stress": r.stress.tolist(),
            "dt": cell.sim.dt,
            "n": cell.sim.state.n,
            "law": dataclasses.asdict(sc.law),
        }
        diag = self.tracker.evaluate(cell) if self.tracker is not None else None  # the reference state
        self.series.add(row_of(cell, r, -1, 0, 0, self.axis, self.names, diag))
        self.snapshot(0)
        self.checkpoint("packed", -1, 0)
        return 0, 0

    def follow_path(self, first_stage, inc):
        """The stages from ``first_stage`` on, increment by increment (``inc`` increments done)."""
        from tqdm.auto import tqdm

        sc, cell, tracker, out = self.sc, self.cell, self.tracker, self.sc.output
        t0 = time.perf_counter()
        total = sum(s.increments for s in sc.path[first_stage:])
        bar = tqdm(total=total, desc=sc.name, unit="inc", disable=not self.progress)
        try:
            for st in sc.path[first_stage:]:
                de_tot, tgt = stage_controls(st, sc.dim)
                spin_tot = stage_spin(st, sc.dim)
                mask = np.isfinite(tgt)
                s0 = cell.response().stress
                n = st.increments
                row0 = len(self.series.rows)
                steps0 = cell.sim.step_count
                for k in range(1, n + 1):
                    r = cell.deform(
                        de_tot / n,
                        stress_target=_ramped_target(s0, tgt, mask, k, n),
                        steps=st.steps_per_increment,
                        spin=spin_tot / n,
                    )
                    inc += 1
                    # every increment (rates refer to the previous one), written with the row
                    diag = tracker.evaluate(cell, strain_increment=r.strain) if tracker is not None else None
                    if k % out.every == 0 or k == n:
                        self.series.add(row_of(cell, r, st.index, inc, k, self.axis, self.names, diag))
                    if out.vtu and ((out.vtu_every and inc % out.vtu_every == 0) or k == n):
                        self.snapshot(inc)
                    d = r.diagnostics
                    if self.log is not None:
                        self.log(
                            f"{st.name} {k}/{n} (increment {inc}): p = {d['p']:.4g}, q/p = "
                            f"{d['q'] / max(d['p'], 1e-300):.4f}, phi = {d['friction_angle']:.2f} deg, "
                            f"unbalanced = {r.indicators['unbalanced_force']:.2g}"
                        )
                    bar.update(1)
                    bar.set_postfix(
                        stage=st.name,
                        q_p=f"{d['q'] / max(d['p'], 1e-300):.3f}",
                        phi=f"{d['friction_angle']:.1f}",
                    )
                self.stage_info.append(
                    {
                        "index": st.index,
                        "name": st.name,
                        "kind": st.kind,
                        "rows": [row0, len(self.series.rows)],
                        "steps": cell.sim.step_count - steps0,
                        "final_stress": r.stress.tolist(),
                    }
                )
                self.checkpoint(f"stage_{st.index:02d}_{st.name}", st.index, inc)
        finally:
            bar.close()
        self.timings["path"] = time.perf_counter() - t0

    def result(self, t_start) -> RunResult:
        t0 = time.perf_counter()
        columns = self.series.arrays()
        plots = write_plots(self.sc, columns, self.out) if self.sc.output.plots else []
        self.timings["plots"] = time.perf_counter() - t0
        self.timings["total"] = time.perf_counter() - t_start
        pvd = self.pvd
        folder = os.path.dirname(pvd.path)
        return RunResult(
            scene=self.sc,
            out_dir=self.out,
            columns=columns,
            csv=self.csv_path,
            plots=plots,
            vtu=[os.path.join(folder, f) for _, f in pvd.entries],
            pvd=pvd.path if pvd.entries else None,
            checkpoints=[os.path.join(self.ck_dir, c) for c in self.checkpoints],
            packing=self.pack_summary,
            stages=self.stage_info,
            cell=self.cell,
            timings=self.timings,
            restarted_from=self.restarted_from,
        )


def run_rve_scene(
    scene, out_dir=None, progress: bool = True, restart: bool = False, preset: str | None = None, log=None
) -> RunResult:
    """Validate and run a standalone RVE scene (TOML path, dict or :class:`RVEScene`).

    out_dir overrides ``output.dir``. restart=True continues from the last intact checkpoint in
    ``<out_dir>/checkpoints`` (after packing or after a completed stage); without one it is an
    error, as is a scene whose physics or completed stages changed. ``log`` (e.g. ``print``):
    called with a start-up line and one line per increment (for runs without a progress bar).
    A new run in a folder with older results replaces their CSV and ``scene.json`` only when it
    has its first row. Returns a :class:`RunResult`.
    """
    t_start = time.perf_counter()
    sc = scene if isinstance(scene, RVEScene) else load_rve_scene(scene, preset=preset)
    run = _SceneRun(sc, out_dir, progress, restart, log)
    try:
        first_stage, inc = run.resume() if run.state is not None else run.pack()
        run.follow_path(first_stage, inc)
    finally:
        run.series.close()
    return run.result(t_start)
