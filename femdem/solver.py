"""Macroscale FE² load stepping: the load steps of a scene, each in Newton substeps.

The problem (spaces, forms, residual, strain increments at the Gauss points, commit/rollback) is
:class:`femdem.fe.problem.FE2Problem`; one Newton increment and its decisions are
:mod:`femdem.newton`; outputs and checkpoints are :mod:`femdem.io`. This module steps the load.

Newton-Raphson per load (sub)step lambda_n -> lambda_{n+1} (u_c, models: last committed state):

    u^0 = u_c;  solve  K du = R(u^k)  with du = u^k - g(lambda_{n+1}) on Gamma_D  (lifting);
    u^{k+1} = u^k - du;  d_eps = B (u^{k+1} - u_c) -> model.update(d_eps) -> sigma_q, D_q.

K is the tangent ``full`` (D_q of the iterate), ``modified`` (committed D_q, once per substep) or
``initial`` (D_q of the initial state, factorized once). Converged when ||R_free|| <= max(atol,
rtol F_ref); F_ref = max(||predictor residual||, ||f_int(u_c)||, ||f_ext||). Diverged on a
non-finite stress/tangent/residual, ||R|| > divergence_factor F_ref, or max_iterations: every model
``rollback()``s, the load increment is multiplied by ``cut_factor`` and retried; below
``min_load_increment`` a checkpoint is written and :class:`ConvergenceError` raised. After a
converged substep every model ``commit()``s and the increment grows by ``growth_factor``.

Noise floor (``noise_rtol`` > 0). A DEM RVE's stress is a deterministic but non-smooth function of
its strain increment (a small packing rearranges chaotically), so past the peak Newton stalls at
a residual floor of order (stress noise / stress) F_ref instead of converging. When an attempt
stalls (an iterate above ``stagnation_ratio`` x its predecessor) or fails by growth or the
iteration limit, but its best iterate had ||R|| <= noise_rtol F_ref, the models are re-evaluated
at that iterate (same input, same output) and the substep is accepted. It is counted in the
``noise_substeps`` column, and ``residual_ratio`` records the worst accepted ||R|| / F_ref of
the step: a step accepted at the noise floor is never reported as converged at ``rtol``.

Line search (``line_search = true``): from the second iterate on, a correction that does not lower
||R|| is halved up to ``line_search_max`` times (each halving costs one model update). It guards
against tangents that are too soft in some direction (sliding contacts dropped at the peak).
Trust region (``max_strain_correction`` > 0): a correction that would change some point's strain
by more than that is scaled down to it (``trust_cuts`` column), so one bad tangent cannot throw
an RVE far from its committed state. On the first iterate only the part that corrects the
committed out-of-balance force is scaled; the Dirichlet lifting is applied whole.
"""

from __future__ import annotations

import logging
import os
import time
from dataclasses import dataclass
from typing import Any

import numpy as np

from . import newton
from ._fenics import MPI
from .boundary import ReactionProbe
from .fe.problem import FE2Problem, default_quadrature_degree, strain_voigt
from .io.collective import on_rank0
from .io.state import checkpoint_dir, load_run_checkpoint, save_run_checkpoint
from .scene import Scene, SolverOptions, load_scene, scene_summary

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
        self.columns = ["step", "load_factor"]
        for p in self.probes:
            for c in p.components:
                self.columns += [f"u_{p.side}_{c}", f"F_{p.side}_{c}"]
        self.columns += [
            "substeps",
            "iterations",
            "backtracks",
            "trust_cuts",
            "noise_substeps",
            "residual_ratio",
            "t_material",
            "t_fe",
            "imbalance",
            "rve_imbalance",
            "rve_moves",
        ]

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
        row: dict[str, Any] = {"step": self.step, "load_factor": self.lam}
        for p in self.probes:
            forces, disps = p.measure(self.problem.R, self.problem.u)
            for c, f, d in zip(p.components, forces, disps):
                row[f"u_{p.side}_{c}"] = d
                row[f"F_{p.side}_{c}"] = f
        tmat = self.comm.allgather(timers["material"])
        steps = self.comm.allgather(timers.get("dem_steps", 0))  # RVE cost hosted by each rank
        msteps = sum(steps) / len(steps)
        tfe = self.comm.allreduce(timers["fe"], op=MPI.MAX)
        mean = sum(tmat) / len(tmat)
        row.update(
            {
                "substeps": stats.get("substeps", 0),
                "iterations": stats.get("iterations", 0),
                "cuts": stats.get("cuts", 0),
                "residuals": stats.get("residuals", []),
                "noise_substeps": stats.get("noise_substeps", 0),
                "backtracks": stats.get("backtracks", 0),
                "trust_cuts": stats.get("trust_cuts", 0),
                "residual_ratio": stats.get("residual_ratio", 0.0),
                "t_material": max(tmat),
                "t_fe": tfe,
                "imbalance": (max(tmat) / mean) if mean > 0 else 1.0,
                "rve_imbalance": (max(steps) / msteps) if msteps > 0 else 1.0,
                "rve_moves": timers.get("moves", 0),
            }
        )
        return row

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
        out = sc.output
        rank0 = self.comm.rank == 0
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

        def prepare():
            from .io.fields import remove_temporaries

            os.makedirs(out.dir, exist_ok=True)
            remove_temporaries(out.dir)

        on_rank0(self.comm, prepare, out.dir, "the output folder")
        summary = self.summary()  # collective counts
        if rank0:
            log.info("%s", summary)
        self.comm.barrier()
        writer = None
        if out.fields:
            from .io.fields import FieldWriter

            writer = FieldWriter(out.dir, self.problem.u, keep_until=self.step if restarted else None)
        csv_path = os.path.join(out.dir, "reactions.csv") if out.csv else None

        if not self.history:  # the initial state as step 0
            self.problem.residual_at(self.lam)
            self.history.append(self._record({}, {"material": 0.0, "fe": 0.0}))
        if writer is not None and not restarted:
            self._write_fields(writer)

        bar = None
        if progress and rank0:
            from tqdm import tqdm

            bar = tqdm(total=n_steps, initial=self.step, desc=f"fe2 {sc.name}", unit="step")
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
                if writer is not None and (self.step % out.fields_every == 0 or self.step == n_steps):
                    self._write_fields(writer)
                if csv_path:
                    self._write_csv(csv_path)
                if sc.checkpoint.every and self.step % sc.checkpoint.every == 0:
                    self.save_checkpoint()
                if rank0:
                    res = stats.get("residuals") or [[0.0]]
                    line = (
                        f"step {self.step}/{n_steps} lambda={self.lam:.4g} substeps="
                        f"{row['substeps']} cuts={row['cuts']} its={row['iterations']} "
                        f"|R|={res[-1][-1]:.3e} |R|/F_ref={row['residual_ratio']:.2e} "
                        f"t={row['t_wall']:.3g}s t_material={row['t_material']:.3g}s "
                        f"t_fe={row['t_fe']:.3g}s imbalance={row['imbalance']:.2f} "
                        f"rve_imbalance={row['rve_imbalance']:.2f} rve_moves={row['rve_moves']}"
                    )
                    if bar is not None:
                        bar.update(1)
                        bar.set_postfix_str(
                            f"its={row['iterations']} "
                            f"mat={row['t_material']:.2g}s "
                            f"fe={row['t_fe']:.2g}s imb={row['imbalance']:.2f}"
                        )
                        if out.log_steps:
                            bar.write(line)
                    else:  # no bar (batch job): always one line per step
                        log.info("%s", line)
        finally:
            if bar is not None:
                bar.close()
            if writer is not None:
                writer.close()
        plot_path = None
        if csv_path:
            self._write_csv(csv_path)
        if out.plot:
            plot_path = os.path.join(out.dir, "reactions.png")
            on_rank0(self.comm, lambda: self._plot(plot_path), plot_path, "the reaction plot")
        self.comm.barrier()
        return RunResult(
            sc.name,
            self.history,
            self.columns,
            out.dir,
            csv_path,
            plot_path,
            writer.path if writer is not None else None,
            self.checkpoint_dir if sc.checkpoint.every else None,
        )

    def _rve_work(self) -> tuple[int, int]:
        """(DEM steps computed on this rank, RVEs moved between ranks) so far, all regions."""
        models = [r.model for r in self.regions]
        return (
            sum(int(getattr(m, "dem_steps", 0)) for m in models),
            sum(int(getattr(m, "moves", 0)) for m in models),
        )

    def summary(self) -> str:
        """The start-up log line: mesh, material points, RVEs and grains, load steps (collective
        counts; call on every rank)."""
        sc = self.scene
        cells = self.comm.allreduce(self.n_cells)
        parts = [scene_summary(sc), f"{cells} cells x {self.nqp} Gauss point(s) on {self.comm.size} rank(s)"]
        for r in self.regions:
            n = self.comm.allreduce(r.n_points)
            mat = sc.materials[r.material]
            if mat.model == "dem":
                p = mat.params
                parts.append(
                    f"region {r.name}: {n} RVEs of {p['n_grains']} {p['grains']} grains, "
                    f"{p['steps_per_increment']} DEM steps per increment, tangent {p['tangent']}"
                )
            else:
                parts.append(f"region {r.name}: {n} points, {mat.model}")
        return "; ".join(parts)

    def _write_csv(self, path: str) -> None:
        from .io.output import write_csv

        on_rank0(self.comm, lambda: write_csv(path, self.columns, self.history), path, "the reaction CSV")

    def _plot(self, path: str) -> None:
        from .io.output import plot_reactions

        sc, out = self.scene, self.scene.output
        kw = {}
        if out.plot_side is not None:
            from .predicates import side_axis

            ax = side_axis(out.plot_side)
            ext = self.geo.hi - self.geo.lo
            others = [ext[k] for k in range(self.dim) if k != ax]
            conf = [
                b.pressure
                for b in sc.bcs
                if b.kind == "pressure"
                and b.schedule.kind == "constant"
                and b.side is not None
                and side_axis(b.side) != ax
            ]
            kw = dict(
                side=out.plot_side,
                length=float(ext[ax]),
                width=float(np.prod(others)),
                confining=conf[0] if conf and len(set(conf)) == 1 else None,
            )
        plot_reactions(path, self.history, out.plot_x, out.plot_y, sc.name, dim=self.dim, **kw)

    def _write_fields(self, writer):
        stress, strain, diags = self.problem.cell_fields()
        writer.write(self.step, self.lam, stress, strain, diags)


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
