"""The FE² hand-over of a cell: exact state (snapshot / restore, arrays, files) and the
trial / commit / rollback contract of a material point.

:class:`FE2HandOver` is that part of :class:`rve.cell.Cell` (a mixin): ``trial`` applies an
increment from the committed state over :meth:`~FE2HandOver.steps_for` steps (the
inertial-number bound) and, with ``knobs.tangent = "perturbation"``, probes the tangent from the
committed state; ``commit`` keeps it, ``rollback`` drops it.
"""

from __future__ import annotations

import copy
import json
from dataclasses import asdict
from typing import TYPE_CHECKING

import numpy as np

from ..engine import Simulation
from ..util.files import atomic_write
from .knobs import CellKnobs, Response

if TYPE_CHECKING:
    from .cell import Cell

__all__ = ["FE2HandOver"]


class FE2HandOver:
    """State and the FE² contract of :class:`rve.cell.Cell` (see the module docstring)."""

    def snapshot(self) -> dict:
        return {
            "sim": self.sim.snapshot(),
            "strain": self.strain.copy(),
            "walls_target": [(w.target_force, w.gain) for w in self.sim.walls],
        }

    def restore(self, snap: dict):
        self.sim.restore(snap["sim"])
        self.strain = snap["strain"].copy()
        for w, (tf, g) in zip(self.sim.walls, snap["walls_target"]):
            w.target_force, w.gain = tf, g

    def clone(self) -> Cell:
        """An independent copy sharing the (immutable) template bank."""
        memo = {id(self.sim.bank): self.sim.bank}
        return copy.deepcopy(self, memo)

    def state_arrays(self) -> dict:
        """Flat dict of numpy arrays: the simulation snapshot plus the accumulated strain."""
        d = self.sim.state_arrays()
        d["cell.strain"] = self.strain.copy()
        return d

    def load_state_arrays(self, d: dict):
        self.sim.load_state_arrays(d)
        self.strain = np.array(d["cell.strain"])

    @property
    def in_trial(self) -> bool:
        """Whether a :meth:`trial` is pending (one since the last :meth:`commit` / :meth:`rollback`;
        also after a trial that raised)."""
        return self._in_trial

    def commit(self):
        self._committed = self.snapshot()
        self._in_trial = False

    def rollback(self):
        if self._committed is None:
            raise RuntimeError("Cell.rollback: nothing committed yet")
        self.restore(self._committed)
        self._in_trial = False

    def steps_for(self, strain_increment, pressure: float, max_inertial_number: float) -> int:
        """DEM steps for a strain increment: ``knobs.steps_per_increment``, or more where the
        inertial number of the imposed rate, I = (|de|_max / (n dt)) d_mean sqrt(rho / p), would
        exceed ``max_inertial_number`` (``pressure`` p: the mean pressure the increment starts
        from, compression positive; none when p <= 0)."""
        n = self.knobs.steps_per_increment
        if pressure > 0:
            sim = self.sim
            dmean = 2.0 * float(np.mean(sim.radius))
            rho = float(np.mean(sim.state.density))
            need = (
                float(np.max(np.abs(strain_increment)))
                * dmean
                * np.sqrt(rho / pressure)
                / (max_inertial_number * sim.dt)
            )
            n = max(n, int(np.ceil(need)))
        return n

    def trial(self, strain_increment, *, pressure: float, max_inertial_number: float) -> Response:
        """A trial increment from the committed state, the FE² material point's one call.

        A pending trial (one since the last :meth:`commit` / :meth:`rollback`) is rolled back
        first; the increment (Voigt, measured from the committed state) is applied over
        :meth:`steps_for` steps; with ``knobs.tangent = "perturbation"`` the tangent is probed
        from the committed state and the trial state restored (the probes' DEM steps are in
        ``indicators["probe_steps"]``). :meth:`commit` keeps the trial, :meth:`rollback` drops it;
        an exception (an overlap) leaves it pending, to be rolled back."""
        if self._committed is None:
            raise RuntimeError("Cell.trial: nothing committed yet")
        if self._in_trial:
            self.rollback()
        self._in_trial = True
        r = self.deform(
            strain_increment, steps=self.steps_for(strain_increment, pressure, max_inertial_number)
        )
        if r.tangent is None:  # perturbation tangent from the committed state
            snap = self.snapshot()
            self.restore(self._committed)
            r.tangent, probe_steps = self.perturbation_tangent(return_steps=True)
            self.restore(snap)
            r.indicators["probe_steps"] = probe_steps
        self._in_trial = True
        return r

    def perturbation_tangent(self, steps=None, return_steps=False):
        """Finite-difference tangent from the current state: one probe per Voigt component
        (plus a probe at zero strain as the base).

        The state is restored exactly after each probe (snapshot/restore). With
        ``return_steps`` the result is (D, DEM steps the probes took)."""
        snap = self.snapshot()
        r = self.deform(np.zeros(self.nv), steps=steps, tangent="contact")
        base, taken = r.stress, r.steps
        self.restore(snap)
        D = np.empty((self.nv, self.nv))
        h = self.knobs.perturbation
        for b in range(self.nv):
            e = np.zeros(self.nv)
            e[b] = h
            r = self.deform(e, steps=steps, tangent="contact")
            D[:, b] = (r.stress - base) / h
            taken += r.steps
            self.restore(snap)
        return (D, taken) if return_steps else D

    def save(self, path):
        """The cell (simulation + cell knobs + accumulated strain) in one file, atomically."""
        self.sim.save(path)
        # the cell's own data travel in a side-car JSON written atomically after the simulation
        meta = {
            "format": "femdem-rve-cell",
            "version": 1,
            "mode": self.mode,
            "strain": self.strain.tolist(),
            "knobs": asdict(self.knobs),
        }
        atomic_write(str(path) + ".cell.json", json.dumps(meta), what="a cell file")

    @classmethod
    def load(cls, path) -> Cell:
        with open(str(path) + ".cell.json") as f:
            meta = json.load(f)
        if meta.get("format") != "femdem-rve-cell" or meta.get("version") != 1:
            raise ValueError(f"{path}.cell.json: not a version-1 femdem cell file")
        sim = Simulation.load(path)
        cell = cls(sim, CellKnobs(**meta["knobs"]), mode=meta["mode"])
        cell.strain = np.array(meta["strain"])
        return cell
