"""Macroscale FE² load stepping: the load steps of a scene, each in substeps.

This module steps the load; the pieces it drives live in their own modules:

- the problem (spaces, forms, residual, strain increments at the Gauss points, commit/rollback):
  :class:`femdem.fe.problem.FE2Problem`;
- one Newton increment and its decisions: :mod:`femdem.newton` (with ``solver.method =
  "dynamic_relaxation"``, a load step of :mod:`femdem.relaxation` instead);
- the history rows :mod:`femdem.io.history`, the files of a run (fields, ``reactions.csv``,
  ``reactions.png``) :mod:`femdem.io.run_files`, the start-up summary and the step lines
  :mod:`femdem.io.progress`, checkpoints :mod:`femdem.io.state`.

A load step lambda_n -> lambda_target is taken in substeps, each one Newton increment from the
committed state (:func:`femdem.newton.solve_increment`). After a converged substep (or one
accepted at the noise floor) every model ``commit()``s and the increment grows by
``growth_factor``; after a failed one every model ``rollback()``s and the increment is multiplied
by ``cut_factor`` and retried; below ``min_load_increment`` a checkpoint is written and
:class:`ConvergenceError` raised (:func:`femdem.newton.after_attempt` decides).
"""

from __future__ import annotations

import logging
import os
import time
from dataclasses import dataclass

import numpy as np

from . import newton
from ._fenics import MPI
from .boundary import ReactionProbe
from .fe.problem import FE2Problem, default_quadrature_degree, strain_voigt
from .io.history import history_columns, history_row, rve_work
from .io.progress import StepProgress, run_summary
from .io.run_files import RunFiles
from .io.state import checkpoint_dir, load_run_checkpoint, save_run_checkpoint
from .scene import Scene, SolverOptions, load_scene

__all__ = [
    "FE2Solver",
    "RunResult",
    "ConvergenceError",
    "run_scene",
    "strain_voigt",
    "default_quadrature_degree",
    "SolverOptions",
]

log = logging.getLogger("femdem.solver")

# what FE2Solver forwards to its problem (read-only; the names the tests, examples and benchmarks use)
_PROBLEM_ATTRS = (
    "msh",
    "dim",
    "nv",
    "nqp",
    "n_cells",
    "V",
    "Qs",
    "Qt",
    "u",
    "u_c",
    "sig",
    "C",
    "q_blocks",
    "regions",
    "cell_centroids",
    "qp_coords",
    "qp_weights",
    "boundary",
    "geo",
    "R",
    "t_setup",
)


class ConvergenceError(RuntimeError):
    """A load step could not be completed even with the smallest allowed increment (every rank)."""

    collective = True


@dataclass
class RunResult:
    """What :func:`run_scene` returns.

    ``history``: one dict per load step (step 0 is the initial state) with ``load_factor``,
    ``u_<side>_<c>`` (mean displacement), ``F_<side>_<c>`` (reaction), ``substeps``,
    ``iterations``, ``residuals`` (per substep, the residual norms of every iterate), ``t_material``
    and ``t_fe`` (rank-max seconds), ``imbalance`` (max/mean of per-rank material time),
    ``rve_imbalance`` (max/mean of the DEM steps each rank computed in the step) and
    ``rve_moves`` (RVEs moved between ranks after the step's commits, ``rebalance_threshold``).
    """

    scene: str
    history: list[dict]
    columns: list[str]
    output_dir: str | None = None
    csv_path: str | None = None
    plot_path: str | None = None
    xdmf_path: str | None = None
    checkpoint_dir: str | None = None

    def column(self, name: str) -> np.ndarray:
        return np.array([r[name] for r in self.history], dtype=float)

    @property
    def load_factors(self) -> np.ndarray:
        return self.column("load_factor")

    def reaction(self, side: str, component: str) -> np.ndarray:
        return self.column(f"F_{side}_{component}")

    def displacement(self, side: str, component: str) -> np.ndarray:
        return self.column(f"u_{side}_{component}")


class FE2Solver:
    """The load stepping of one scene on one communicator.

    ``FE2Solver(scene, comm)`` builds the :class:`~femdem.fe.problem.FE2Problem` (mesh, spaces,
    regions and their models, BCs, forms); :meth:`run` does the load stepping. Models can be
    reached through ``solver.regions[i].model`` (the problem's attributes are forwarded).
    """

    def __init__(self, scene: Scene, comm=None):
        self.scene = scene
        self.problem = pb = FE2Problem(scene, comm)
        self.comm = pb.comm
        self.opts: SolverOptions = scene.solver
        self.probes = [ReactionProbe(pb.V, s, pb.geo) for s in scene.output.reactions]
        self.columns = history_columns(self.probes)

        # -- load-stepping state ------------------------------------------------------------------
        self.lam = 0.0  # committed load factor
        self.step = 0  # completed load steps
        self.sub = None  # current load-increment magnitude (None: the step's nominal)
        self.backtracks = 0  # line-search halvings so far (this run)
        self.trust_cuts = 0  # corrections shortened by max_strain_correction (this run)
        self.history: list[dict] = []
        self._initialized = False
        self.relaxation = None  # the dynamic-relaxation driver (solver.method)
        if self.opts.method == "dynamic_relaxation":
            from .relaxation import DynamicRelaxation

            self.relaxation = DynamicRelaxation(pb, self.opts)

    def __getattr__(self, name):
        if name in _PROBLEM_ATTRS:
            return getattr(self.__dict__["problem"], name)
        raise AttributeError(f"{type(self).__name__!r} object has no attribute {name!r}")

    def _cell_fields(self):
        return self.problem.cell_fields()

    # ---------------------------------------------------------------------------------------
    # one load step
    # ---------------------------------------------------------------------------------------
    def _load_step(self, lam_target: float, timers: dict) -> dict:
        """Advance the committed state from self.lam to lam_target (with cuts). Returns stats."""
        o, pb = self.opts, self.problem
        if self.relaxation is not None:
            return self._relaxation_step(lam_target, timers)
        sub = newton.first_increment(self.sub, abs(lam_target - self.lam))
        substeps = iterations = noisy = 0
        back0, trust0 = self.backtracks, self.trust_cuts
        worst = 0.0
        residuals = []
        failures = []
        while True:
            lam_new = newton.next_load(self.lam, lam_target, sub)
            if lam_new is None:
                break
            att = newton.solve_increment(pb, lam_new, o, timers, self.step + 1)
            iterations += att.iterations
            self.backtracks += att.backtracks
            self.trust_cuts += att.trust_cuts
            if att.ok:
                tm = time.perf_counter()
                pb.commit()
                timers["material"] += time.perf_counter() - tm
                self.lam = lam_new
                substeps += 1
                noisy += int(att.noise)
                worst = max(worst, att.ratio)
                residuals.append(att.residuals)
                sub, _ = newton.after_attempt(sub, True, o)
                self.sub = sub
                continue
            failures.append((self.lam, lam_new, att.reason, att.residuals))
            tm = time.perf_counter()
            pb.rollback()
            timers["material"] += time.perf_counter() - tm
            new_sub, give_up = newton.after_attempt(sub, False, o)
            if self.comm.rank == 0:
                log.info(
                    "step %d: increment %.3g -> %.3g failed (%s); cutting to %.3g",
                    self.step + 1,
                    self.lam,
                    lam_new,
                    att.reason,
                    new_sub,
                )
            if give_up:
                ck = self._failure_checkpoint()
                lines = "\n".join(
                    f"  {a:.6g} -> {b:.6g}: {why}; residuals {_short(rr)}" for a, b, why, rr in failures[-3:]
                )
                raise ConvergenceError(
                    f"load step {self.step + 1} (load factor {self.lam:.6g} -> {lam_target:.6g}) "
                    f"did not converge: the increment would drop to {new_sub:.3g} < "
                    f"solver.min_load_increment = {o.min_load_increment:g}; committed state (load factor "
                    f"{self.lam:.6g}) saved to {ck}: change the solver knobs (past a peak: solver.method = "
                    f'"dynamic_relaxation") and run again with --restart (restart=True) to continue. '
                    f"Last attempts:\n{lines}"
                )
            sub = new_sub
            self.sub = sub
        return {
            "substeps": substeps,
            "iterations": iterations,
            "residuals": residuals,
            "cuts": len(failures),
            "noise_substeps": noisy,
            "residual_ratio": worst,
            "backtracks": self.backtracks - back0,
            "trust_cuts": self.trust_cuts - trust0,
        }

    def _relaxation_step(self, lam_target: float, timers: dict) -> dict:
        """One load step by dynamic relaxation (femdem.relaxation); every macro step commits."""
        stats = self.relaxation.load_step(self.lam, lam_target, timers, self.step + 1)
        if stats.pop("ok"):
            self.lam = lam_target
            return stats
        # a point answered a non-finite stress: back to the last committed macro step
        self.problem.rollback()
        self.lam = stats["lam_committed"]
        ck = self._failure_checkpoint()
        raise ConvergenceError(
            f"load step {self.step + 1}: dynamic relaxation stopped at load factor {self.lam:.6g} "
            f"(macro step {stats['substeps']}): non-finite stress or tangent from the material model"
            f"{' of region(s) ' + stats['who'] if stats['who'] else ' (on another rank)'}; committed "
            f"state saved to {ck}; use more load steps or a larger solver.relaxation_steps (a smaller "
            f"increment per macro step) and run again with --restart"
        )

    # ---------------------------------------------------------------------------------------
    # measurements and outputs
    # ---------------------------------------------------------------------------------------
    def _record(self, stats: dict, timers: dict) -> dict:
        """The history row of the committed state (femdem.io.history; collective). A hook:
        examples wrap it to keep per-step fields."""
        return history_row(self.step, self.lam, self.probes, self.problem, stats, timers)

    # ---------------------------------------------------------------------------------------
    # checkpoints (femdem.io.state)
    # ---------------------------------------------------------------------------------------
    @property
    def checkpoint_dir(self) -> str:
        return checkpoint_dir(self.scene)

    def save_checkpoint(self, tag: str | None = None) -> str:
        """Write the committed state (collective). Returns the folder."""
        return save_run_checkpoint(self, tag)

    def _failure_checkpoint(self) -> str:
        try:
            return self.save_checkpoint(tag=f"step{self.step:07d}_partial")
        except Exception as e:  # noqa: BLE001 - the convergence error is the one to report
            return f"(checkpoint failed: {e})"

    def load_checkpoint(self) -> None:
        meta = load_run_checkpoint(self)
        self.step = int(meta["step"])
        self.lam = float(meta["lam"])
        self.sub = meta["sub"]
        self.history = meta["history"]
        self._initialized = True

    # ---------------------------------------------------------------------------------------
    # driver
    # ---------------------------------------------------------------------------------------
    def run(self, restart: bool = False, progress: bool = True) -> RunResult:
        sc = self.scene
        factors = list(sc.load.factors)
        n_steps = len(factors)
        restarted = False
        if restart:
            self.load_checkpoint()
            restarted = True
        elif not self._initialized:
            self.problem.initial_state()
            self._initialized = True
        else:
            restarted = self.step > 0  # a solver that loaded a checkpoint itself
        if self.opts.tangent == "initial":
            self.problem.assemble_initial_tangent()

        files = RunFiles(sc, self.problem, self.columns)
        files.prepare()
        summary = self.summary()  # collective counts
        if self.comm.rank == 0:
            log.info("%s", summary)
        self.comm.barrier()
        files.open_fields(keep_until=self.step if restarted else None)

        if not self.history:  # the initial state as step 0
            self.problem.residual_at(self.lam)
            self.history.append(self._record({}, {"material": 0.0, "fe": 0.0}))
        if not restarted:
            files.write_fields(self.step, self.lam)

        bar = StepProgress(self.comm, n_steps, self.step, f"fe2 {sc.name}", progress, sc.output.log_steps)
        try:
            while self.step < n_steps:
                target = factors[self.step]
                timers = {"material": 0.0, "fe": 0.0}
                tw = time.perf_counter()
                work0 = self._rve_work()
                stats = self._load_step(target, timers)
                timers["dem_steps"], timers["moves"] = (b - a for a, b in zip(work0, self._rve_work()))
                self.step += 1
                row = self._record(stats, timers)
                row["t_wall"] = self.comm.allreduce(time.perf_counter() - tw, op=MPI.MAX)
                self.history.append(row)
                files.after_step(self.step, self.lam, n_steps, self.history)
                if sc.checkpoint.every and self.step % sc.checkpoint.every == 0:
                    self.save_checkpoint()
                bar.step(self.step, self.lam, row, stats)
        finally:
            bar.close()
            files.close()
        files.finish(self.history)
        return RunResult(
            sc.name,
            self.history,
            self.columns,
            files.dir,
            files.csv_path,
            files.plot_path,
            files.xdmf_path,
            self.checkpoint_dir if sc.checkpoint.every else None,
        )

    def _rve_work(self) -> tuple[int, int]:
        """(DEM steps computed on this rank, RVEs moved between ranks) so far, all regions."""
        return rve_work(self.regions)

    def summary(self) -> str:
        """The start-up log line: mesh, material points, RVEs and grains, load steps (collective
        counts; call on every rank)."""
        return run_summary(self.scene, self.problem)


def _short(res: list) -> str:
    vals = [f"{x:.2e}" for x in res]
    return ", ".join(vals if len(vals) <= 8 else vals[:3] + ["..."] + vals[-4:])


def run_scene(
    scene: str | os.PathLike | dict | Scene,
    restart: bool = False,
    progress: bool = True,
    comm=None,
    preset: str | None = None,
) -> RunResult:
    """Validate ``scene`` (TOML path, dict or :class:`Scene`), solve it, return the history.

    Collective over ``comm`` (default ``MPI.COMM_WORLD``), so it runs unchanged under
    ``mpiexec -n N python -c "from femdem.solver import run_scene; run_scene('s.toml')"``.
    ``restart=True`` continues from the latest checkpoint of the scene. ``preset`` (fast,
    balanced, accurate) fills the knobs the scene leaves unset (femdem.scene.expand_presets).
    """
    if isinstance(scene, Scene):
        if preset is not None:
            raise ValueError("preset: give it with a TOML path or dict, not an already built Scene")
        sc = scene
    else:
        sc = load_scene(scene, preset=preset)
    solver = FE2Solver(sc, comm)
    return solver.run(restart=restart, progress=progress)
