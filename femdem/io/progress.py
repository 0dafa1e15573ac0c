"""What an FE² run tells its user while it runs: the start-up summary and one line per load step.

:func:`run_summary` is the start-up log line (mesh, material points, RVEs and grains, load steps);
:class:`StepProgress` shows the load steps on rank 0: a tqdm bar with the step's iterations and
times (``progress=True``; the step lines too with ``output.log_steps``), or, without a bar (a
batch job), one log line per step (:func:`step_line`). Log lines go to the ``femdem.solver``
logger.
"""

from __future__ import annotations

import logging

from ..scene import scene_summary

__all__ = ["run_summary", "step_line", "StepProgress"]

log = logging.getLogger("femdem.solver")


def run_summary(scene, problem) -> str:
    """The start-up log line: mesh, material points, RVEs and grains, load steps (collective
    counts over ``problem.comm``; call on every rank)."""
    sc, comm = scene, problem.comm
    cells = comm.allreduce(problem.n_cells)
    parts = [scene_summary(sc), f"{cells} cells x {problem.nqp} Gauss point(s) on {comm.size} rank(s)"]
    for r in problem.regions:
        n = comm.allreduce(r.n_points)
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


def step_line(step: int, n_steps: int, lam: float, row: dict, stats: dict) -> str:
    """The log line of a completed load step (its history ``row``, its Newton ``stats``)."""
    res = stats.get("residuals") or [[0.0]]
    return (
        f"step {step}/{n_steps} lambda={lam:.4g} substeps="
        f"{row['substeps']} cuts={row['cuts']} its={row['iterations']} "
        f"|R|={res[-1][-1]:.3e} |R|/F_ref={row['residual_ratio']:.2e} "
        f"t={row['t_wall']:.3g}s t_material={row['t_material']:.3g}s "
        f"t_fe={row['t_fe']:.3g}s imbalance={row['imbalance']:.2f} "
        f"rve_imbalance={row['rve_imbalance']:.2f} rve_moves={row['rve_moves']}"
    )


class StepProgress:
    """The load steps of a run on rank 0: a tqdm bar (``bar``) or log lines. Close it."""

    def __init__(self, comm, n_steps: int, initial: int, desc: str, bar: bool, log_steps: bool):
        self.rank0 = comm.rank == 0
        self.n_steps = n_steps
        self.log_steps = log_steps
        self.bar = None
        if bar and self.rank0:
            from tqdm import tqdm

            self.bar = tqdm(total=n_steps, initial=initial, desc=desc, unit="step")

    def step(self, step: int, lam: float, row: dict, stats: dict) -> None:
        """Show completed load step ``step`` (every rank may call it; rank 0 shows)."""
        if not self.rank0:
            return
        line = step_line(step, self.n_steps, lam, row, stats)
        if self.bar is not None:
            self.bar.update(1)
            self.bar.set_postfix_str(
                f"its={row['iterations']} "
                f"mat={row['t_material']:.2g}s "
                f"fe={row['t_fe']:.2g}s imb={row['imbalance']:.2f}"
            )
            if self.log_steps:
                self.bar.write(line)
        else:  # no bar (batch job): always one line per step
            log.info("%s", line)

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()
