"""The history of an FE² run: one row per load step, the columns of ``reactions.csv``.

:func:`history_columns` names the columns for the reaction probes of a scene;
:func:`history_row` measures one committed step (the probes' displacements and reactions, the
step's Newton counts, the rank-max material and FE times, the imbalances, the RVE moves);
:func:`rve_work` counts the RVE work of this rank so far, whose difference over a step feeds
``rve_imbalance`` and ``rve_moves``. The columns are documented in :mod:`femdem.io.output`.
"""

from __future__ import annotations

from typing import Any

from .._fenics import MPI

__all__ = ["history_columns", "history_row", "rve_work"]

#: the columns after the probes', in their order in reactions.csv
STEP_COLUMNS = (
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
)


def history_columns(probes) -> list[str]:
    """step, load_factor, u_/F_<side>_<c> of every probe, then :data:`STEP_COLUMNS`."""
    columns = ["step", "load_factor"]
    for p in probes:
        for c in p.components:
            columns += [f"u_{p.side}_{c}", f"F_{p.side}_{c}"]
    columns += list(STEP_COLUMNS)
    return columns


def history_row(step: int, lam: float, probes, problem, stats: dict, timers: dict) -> dict:
    """The row of committed load step ``step`` at load factor ``lam`` (collective over
    ``problem.comm``). ``stats``: the load step's counts (empty for the initial state);
    ``timers``: its seconds (``material``, ``fe``) and RVE work (``dem_steps``, ``moves``)."""
    comm = problem.comm
    row: dict[str, Any] = {"step": step, "load_factor": lam}
    for p in probes:
        forces, disps = p.measure(problem.R, problem.u)
        for c, f, d in zip(p.components, forces, disps):
            row[f"u_{p.side}_{c}"] = d
            row[f"F_{p.side}_{c}"] = f
    tmat = comm.allgather(timers["material"])
    steps = comm.allgather(timers.get("dem_steps", 0))  # RVE cost hosted by each rank
    msteps = sum(steps) / len(steps)
    tfe = comm.allreduce(timers["fe"], op=MPI.MAX)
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


def rve_work(regions) -> tuple[int, int]:
    """(DEM steps computed on this rank, RVEs moved between ranks) so far, all regions."""
    models = [r.model for r in regions]
    return (
        sum(int(getattr(m, "dem_steps", 0)) for m in models),
        sum(int(getattr(m, "moves", 0)) for m in models),
    )
