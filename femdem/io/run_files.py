"""The files of one FE² run in ``output.dir``: the XDMF fields, ``reactions.csv``, ``reactions.png``.

:class:`RunFiles` does, for the load stepping (:class:`femdem.solver.FE2Solver`), what these files
need on every rank: prepare the folder (rank 0 removes a killed run's temporaries), open the
crash-safe field writer (:mod:`femdem.io.fields`), write the fields every ``fields_every`` steps
and at the last one, rewrite the CSV after every step (:mod:`femdem.io.output`), and at the end
the CSV and the plot. Writes on one rank are shared with :func:`femdem.io.collective.on_rank0`,
so a failure is raised on every rank.
"""

from __future__ import annotations

import os

import numpy as np

from .collective import on_rank0

__all__ = ["RunFiles", "plot_options"]


def plot_options(scene, geo, dim: int) -> dict:
    """The keywords of :func:`femdem.io.output.plot_reactions` for ``output.plot_side``: the
    side, the specimen's length along its axis and width across it, and the confining pressure
    (the one constant pressure on the other sides, if there is one)."""
    out = scene.output
    if out.plot_side is None:
        return {}
    from ..predicates import side_axis

    ax = side_axis(out.plot_side)
    ext = geo.hi - geo.lo
    others = [ext[k] for k in range(dim) if k != ax]
    conf = [
        b.pressure
        for b in scene.bcs
        if b.kind == "pressure"
        and b.schedule.kind == "constant"
        and b.side is not None
        and side_axis(b.side) != ax
    ]
    return dict(
        side=out.plot_side,
        length=float(ext[ax]),
        width=float(np.prod(others)),
        confining=conf[0] if conf and len(set(conf)) == 1 else None,
    )


class RunFiles:
    """The output files of one run of ``scene`` on ``problem``'s communicator (collective calls)."""

    def __init__(self, scene, problem, columns: list[str]):
        self.scene = scene
        self.problem = problem
        self.comm = problem.comm
        self.columns = columns
        self.dir = scene.output.dir
        self.csv_path = os.path.join(self.dir, "reactions.csv") if scene.output.csv else None
        self.plot_path: str | None = None
        self.writer = None

    @property
    def xdmf_path(self) -> str | None:
        return self.writer.path if self.writer is not None else None

    def prepare(self) -> None:
        """Create the folder and remove the temporaries of a killed run (rank 0)."""
        folder = self.dir

        def prepare():
            from .fields import remove_temporaries

            os.makedirs(folder, exist_ok=True)
            remove_temporaries(folder)

        on_rank0(self.comm, prepare, folder, "the output folder")

    def open_fields(self, keep_until: int | None) -> None:
        """Open the field writer (``output.fields``); ``keep_until``: a restart's step."""
        if self.scene.output.fields:
            from .fields import FieldWriter

            self.writer = FieldWriter(self.dir, self.problem.u, keep_until=keep_until)

    def write_fields(self, step: int, lam: float) -> None:
        if self.writer is not None:
            stress, strain, diags = self.problem.cell_fields()
            self.writer.write(step, lam, stress, strain, diags)

    def after_step(self, step: int, lam: float, n_steps: int, history: list[dict]) -> None:
        """The fields (every ``fields_every`` steps and the last) and the CSV of a committed step."""
        if self.writer is not None and (step % self.scene.output.fields_every == 0 or step == n_steps):
            self.write_fields(step, lam)
        if self.csv_path:
            self.write_csv(history)

    def write_csv(self, history: list[dict]) -> None:
        from .output import write_csv

        path = self.csv_path
        on_rank0(self.comm, lambda: write_csv(path, self.columns, history), path, "the reaction CSV")

    def close(self) -> None:
        if self.writer is not None:
            self.writer.close()

    def finish(self, history: list[dict]) -> None:
        """The last CSV and the plot (``output.plot``); every rank waits for them."""
        if self.csv_path:
            self.write_csv(history)
        if self.scene.output.plot:
            self.plot_path = path = os.path.join(self.dir, "reactions.png")
            on_rank0(self.comm, lambda: self._plot(path, history), path, "the reaction plot")
        self.comm.barrier()

    def _plot(self, path: str, history: list[dict]) -> None:
        from .output import plot_reactions

        sc, out, pb = self.scene, self.scene.output, self.problem
        kw = plot_options(sc, pb.geo, pb.dim)
        plot_reactions(path, history, out.plot_x, out.plot_y, sc.name, dim=pb.dim, **kw)
