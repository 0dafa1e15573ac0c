"""The ``dem`` material-point model: one LS-DEM RVE (:class:`rve.cell.Cell`) per Gauss point.

:class:`DEMModel` is the registry entry (``model = "dem"``; its Param schema is :mod:`.params`);
it builds the region's cells and runs the FE² contract over its points. What one point keeps is
in :mod:`.point`, the Broyden tangent in :mod:`.secant`, the adaptive predictor in
:mod:`.adaptive`, the VTU snapshots in :mod:`.snapshots`, the checkpoint layout in :mod:`.state`,
the RVE description (``rve`` table or flat keys) in :mod:`.rve_table`.

``update(de)`` hands each point's strain since its committed state to its cell
(:meth:`rve.cell.Cell.trial`: the cell rolls a pending trial back, bounds the rate by the
inertial number and probes the tangent) and returns the homogenized stress (thesis Eq. 2.1) and
the selected tangent; ``commit()`` keeps the trials, ``rollback()`` drops them. The DEM runs of
one update go to :mod:`.batch` (a pool of ``threads`` threads over the points; the same answers
whatever the count). Every RVE is a
deterministic function of its packing seed and the strain path, so results do not depend on the
number of MPI ranks.

Packings: ``variation = "none"`` consolidates one packing (seed ``seed``; under MPI on rank 0,
broadcast to the others) and copies it to every point (cheap; every point starts identical);
``"seed"`` gives point ``g`` the seed ``seed + global_id(g)`` (independent packings,
consolidated at start-up: expensive). A packing
can also come from a file written by :meth:`rve.cell.Cell.save` (``packing_file``), or from a
clone library (``grains = "library"``, ``library = path``).
"""

from __future__ import annotations

import importlib
import io
import pickle
import time

import numpy as np

from ...voigt import voigt_size
from ..base import PointContext
from . import state
from .adaptive import AdaptivePredictor
from .balance import Exchange
from .batch import TrialBatch
from .params import PARAMS, check_params
from .point import PointRecord
from .rve_table import rve_spec
from .secant import BroydenSecant
from .snapshots import SnapshotWriter

__all__ = ["DEMModel", "packed"]


def _module_attr(module: str, name: str):
    return getattr(importlib.import_module(module), name)


class _Pickler(pickle.Pickler):
    """Pickles a compiled kernel (a numba dispatcher) that is a module attribute by its name, as
    pickle does a plain function: numba's own reduction rebuilds a new dispatcher on the receiving
    side, which compiles every signature again (tens of seconds per rank), where the module's
    dispatcher loads from the on-disk cache once."""

    def reducer_override(self, obj):
        from numba.core.dispatcher import Dispatcher

        if isinstance(obj, Dispatcher):
            f = obj.py_func
            if getattr(importlib.import_module(f.__module__), f.__name__, None) is obj:
                return _module_attr, (f.__module__, f.__name__)
        return NotImplemented


def packed(obj) -> bytes:
    """``obj`` (a cell) as bytes for another process: ``pickle.loads`` gives an exact copy whose
    compiled kernels are that process's own (see :class:`_Pickler`)."""
    buf = io.BytesIO()
    _Pickler(buf, protocol=pickle.HIGHEST_PROTOCOL).dump(obj)
    return buf.getvalue()


class DEMModel:
    """FE² material-point model backed by DEM RVEs (see module docstring)."""

    PARAMS = PARAMS
    check_params = staticmethod(check_params)

    def __init__(self, dim: int, n_points: int, context: PointContext | None = None, **params):
        from rve.cell import Cell

        self.dim = int(dim)
        self.n_points = int(n_points)
        self.nv = voigt_size(self.dim)
        self.params = dict(params)
        self.context = context or PointContext.empty()
        p = self.params
        self.params.setdefault("rve", None)
        self.spec = rve_spec(p, self.dim)
        self.knobs = self.spec.knobs
        t0 = time.perf_counter()
        self.cells: list[Cell] = []
        comm = self.context.comm
        if not p["packing_file"] and p["variation"] == "none" and comm is not None and comm.size > 1:
            # collective: every rank takes part, also one without points of this region
            base = self._consolidated_once(p["seed"], comm)
            self.cells = [base.clone() for _ in range(self.n_points)]
        elif self.n_points:
            if p["packing_file"]:
                base = Cell.load(p["packing_file"])
                base.knobs = self.knobs
                self.cells = [base.clone() for _ in range(self.n_points)]
            elif p["variation"] == "none":
                base = self._consolidated(p["seed"])
                self.cells = [base.clone() for _ in range(self.n_points)]
            else:
                gids = np.asarray(self.context.global_ids, dtype=np.int64)
                self.cells = [self._consolidated(p["seed"] + int(g)) for g in gids]
        self.setup_seconds = time.perf_counter() - t0
        for c in self.cells:
            c.commit()
        self.points = [PointRecord(c, self.nv) for c in self.cells]
        gids = np.asarray(self.context.global_ids, dtype=np.int64)
        for k, pt in enumerate(self.points):
            pt.label = str(int(gids[k])) if gids.size == self.n_points else str(k)
        self.dem_steps = 0
        self.last_error = ""  # the last RVE failure (an OverlapError answered with NaN)
        self.rve_updates = 0
        self.tangent_updates = 0
        self._commits = 0
        self.batch = TrialBatch(p["threads"])  # the DEM runs of an update, over p["threads"] threads
        self.predictor = AdaptivePredictor(p["adaptive_strain"], p["adaptive_friction_ratio"])
        self._broyden = p["tangent_update"] == "broyden"
        if self._broyden:
            for pt in self.points:
                start = pt.tangent_of(pt.committed)  # the contact tangent before any trial
                pt.secant = BroydenSecant(start, pt.committed.stress, p["broyden_min_strain"])
        self._snapshots = SnapshotWriter(
            p["snapshot_points"], p["snapshot_every"], p["snapshot_dir"], self.context, self.n_points
        )
        if p["diagnostics"]:
            from rve.diagnostics import DiagnosticsTracker

            self._trackers = [DiagnosticsTracker(list(p["diagnostics"]), self.dim) for _ in self.cells]
        else:
            self._trackers = []
        # the RVEs with a snapshot or a diagnostics tracker stay at home (they are written there)
        pinned = [bool(self._trackers)] * self.n_points
        for k, _ in self._snapshots.owners:
            pinned[k] = True
        self.exchange = Exchange(
            self.points,
            np.asarray(self.context.global_ids, dtype=np.int64)[: self.n_points],
            self.context.comm,
            p["rebalance_threshold"],
            pinned,
            self._new_record if self.cells else None,
        )

    def _consolidated(self, seed: int):
        from rve.scene.builder import build_cell

        return build_cell(self.spec, seed)[0]

    def _consolidated_once(self, seed: int, comm):
        """The packing of ``variation = "none"`` under MPI: consolidated on rank 0 and broadcast
        (:func:`packed`), so that the set-up does not grow with the ranks. Every rank consolidating it
        would get the same bits (the packing is a function of the seed alone), so the results do
        not change with the rank count. A failure on rank 0 is raised on every rank."""
        data = err = None
        if comm.rank == 0:
            try:
                data = packed(self._consolidated(seed))
            except Exception as e:  # raised on every rank below, not only here
                err = e
        data, err = comm.bcast((data, err), root=0)
        if err is not None:
            raise err
        return pickle.loads(data)

    # -------------------------------------------------------------- contract
    def update(self, strain_increment):
        de = np.asarray(strain_increment, dtype=float)
        if de.shape != (self.n_points, self.nv):
            raise ValueError(f"strain_increment has shape {de.shape}, expected {(self.n_points, self.nv)}")
        # the points this rank computes (its own at home and the RVEs moved here, .balance)
        jobs = self.exchange.jobs(de)
        results = self._compute_jobs([(pt, d) for _, pt, d in jobs])
        return self.exchange.results(jobs, results, self.n_points, self.nv)

    def _compute_jobs(self, jobs):
        """[(stress (nv,), tangent (nv, nv))] of the jobs [(point record, strain increment)] this
        rank computes (its own points at home and the RVEs moved here, .balance); the DEM runs
        among them go to :mod:`.batch` (threads), their outcomes in job order."""
        nv = self.nv
        records = [pt for pt, _ in jobs]
        out = [None] * len(jobs)
        ran = {}  # job -> (strain from the point's committed state, response)
        dem = []  # (job, strain) of the DEM runs
        for i, (pt, de) in enumerate(jobs):
            total = pt.pending + de  # the strain the cell has not seen, from its committed state
            pt.predicted = False
            if not np.any(total):
                pt.drop_trial()
                ran[i] = (total, pt.committed)
                pt.trial = pt.committed
            elif self.predictor.applies(pt, total):
                # advanced by the committed tangent; the cell sees the strain at its next DEM run
                pt.predict(total)
                out[i] = self.predictor.predict(pt, total)
                self.tangent_updates += 1
            else:
                dem.append((i, total))
        for (i, total), res in zip(dem, self.batch.run(records, dem, self.params["max_inertial_number"])):
            if res.response is None:
                # an iterate too large for the packing: a non-finite answer makes the solver cut
                # the step (the cell is restored by rollback)
                self.last_error = f"point {records[i].label}: {res.error}"
                out[i] = (np.full(nv, np.nan), np.full((nv, nv), np.nan))
                continue
            r = res.response
            ran[i] = (total, r)
            steps = r.steps + r.indicators.get("probe_steps", 0)  # probes are DEM work too
            self.dem_steps += steps
            records[i].cost += steps
            self.rve_updates += 1
        for i in sorted(ran):
            pt, (total, r) = records[i], ran[i]
            stress = np.array(r.stress, dtype=float)
            tangent = pt.tangent_of(r)
            if pt.secant is not None:
                tangent = pt.secant.update(total, stress)
            out[i] = (stress, np.array(tangent, dtype=float))
        return out

    def commit(self):
        for _, pt in self.exchange.hosted():
            pt.commit()
        for t, cell in zip(self._trackers, self.cells):
            t.evaluate(cell)
        self._commits += 1
        self._snapshots.write(self.cells, self._commits)
        self.exchange.rebalance(self._pack, self._unpack)

    def rollback(self):
        for _, pt in self.exchange.hosted():
            pt.rollback()

    # ------------------------------------------------------------ moving RVEs (.balance)
    def _new_record(self):
        """An empty record to load a foreign RVE into (a copy of one of this rank's cells)."""
        pt = PointRecord(self.cells[0].clone(), self.nv)
        if self._broyden:
            pt.secant = BroydenSecant(np.zeros((self.nv, self.nv)), pt.committed.stress, 1.0)
            pt.secant.min_strain = self.params["broyden_min_strain"]
        return pt

    def _pack(self, pt) -> dict:
        """The committed state of a point, as it moves to another rank."""
        return {
            **state.point_state(pt, self._broyden),
            "committed": pt.committed,
            "last_cost": pt.last_cost,
            "label": pt.label,
        }

    def _unpack(self, pt, d) -> None:
        """Load a moved point: the cell as a restart loads it, the committed response as sent."""
        pt.load(d["cell"], d["pending"], d["peak_phi"])
        pt.committed = pt.trial = d["committed"]
        pt.last_cost, pt.cost, pt.label = d["last_cost"], 0, d["label"]
        if self._broyden:
            pt.secant.load(d["broyden"], pt.committed.stress)

    @property
    def moves(self) -> int:
        """RVEs moved between ranks so far (the same count on every rank)."""
        return self.exchange.moves

    # ------------------------------------------------------------ checkpoints, outputs
    def state_dict(self):
        away = self.exchange.fetch(lambda pt: state.point_state(pt, self._broyden))
        return state.state_dict(self.points, self.nv, self._broyden, away)

    def load_state_dict(self, d):
        self.exchange.reset()  # every RVE is loaded at its owner
        state.load_state_dict(self.points, self.nv, self._broyden, d)

    def diagnostics(self):
        keys = ("void_ratio", "coordination", "friction_angle", "sliding_fraction", "p", "q")
        away = self.exchange.fetch(lambda pt: pt.committed)
        committed = [away.get(k, pt.committed) for k, pt in enumerate(self.points)]
        out = {("rve_" + k): np.array([r.diagnostics[k] for r in committed], dtype=float) for k in keys}
        out["rve_unbalanced"] = np.array([r.indicators["unbalanced_force"] for r in committed])
        for t_idx, t in enumerate(self._trackers):
            for name, v in getattr(t, "last", {}).items():
                out.setdefault("rve_" + name, np.full(self.n_points, np.nan))[t_idx] = v
        return out
