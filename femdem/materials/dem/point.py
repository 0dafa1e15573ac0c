"""One Gauss point of a ``dem`` material: its RVE and its committed / trial record.

The cell (:class:`rve.cell.Cell`) holds the committed and the trial DEM state and knows whether a
trial is pending (:attr:`rve.cell.Cell.in_trial`); the record adds what the material point keeps
beside it: the committed response (stress, tangent, the pressure the next trial's inertial-number
bound starts from), the last trial response, the strain that the adaptive predictor applied but
the cell has not seen yet (committed and trial), the peak mobilized friction angle, and the
point's Broyden secant (:class:`.secant.BroydenSecant`, or None).
"""

from __future__ import annotations

import numpy as np

__all__ = ["PointRecord"]


class PointRecord:
    """One Gauss point: its cell and the responses and strains committed and tried on it."""

    __slots__ = (
        "cell",
        "committed",
        "trial",
        "pending",
        "trial_pending",
        "predicted",
        "peak_phi",
        "secant",
        "label",
        "cost",
        "last_cost",
    )

    def __init__(self, cell, nv: int):
        self.cell = cell
        self.committed = cell.response()
        self.trial = self.committed
        self.pending = np.zeros(nv)  # predicted strain the cell has not seen (committed)
        self.trial_pending = np.zeros(nv)  # ... and in the trial, when ``predicted``
        self.predicted = False  # the trial is a tangent prediction (no DEM run)
        self.peak_phi = max(self.committed.diagnostics["friction_angle"], 1e-12)
        self.secant = None
        self.label = ""  # how messages name the point (its global id)
        self.cost = 0  # DEM steps since the last commit (trials of every attempt, probes)
        self.last_cost = 0  # ... of the last committed step (what .balance weighs)

    # ---------------------------------------------------------------- trials
    def drop_trial(self) -> None:
        """Roll the cell's pending trial back (if any): the cell is at its committed state."""
        if self.cell.in_trial:
            self.cell.rollback()

    def steps_for(self, de, max_inertial_number: float) -> int:
        """DEM steps of a trial with strain ``de`` from the committed state (the cell's bound)."""
        return self.cell.steps_for(de, self.committed.diagnostics["p"], max_inertial_number)

    def run_trial(self, de, max_inertial_number: float):
        """The cell's trial with strain ``de`` from the committed state (:meth:`rve.cell.Cell.trial`)."""
        r = self.cell.trial(
            de, pressure=self.committed.diagnostics["p"], max_inertial_number=max_inertial_number
        )
        self.trial = r
        return r

    def predict(self, total) -> None:
        """The trial is a tangent prediction; the cell sees ``total`` at its next DEM run."""
        self.drop_trial()
        self.trial_pending = total
        self.predicted = True

    def tangent_of(self, response):
        """``response``'s tangent, else (a perturbation tangent is probed only by a trial) the
        contact tangent of the cell's current state."""
        return response.tangent if response.tangent is not None else self.committed_tangent()

    def committed_tangent(self):
        """The contact tangent of the cell's current state (for a committed response without one:
        the perturbation tangent is probed only by a trial)."""
        return self.cell.response(tangent="contact").tangent

    # ---------------------------------------------------------------- step end
    def commit(self) -> None:
        self.last_cost, self.cost = self.cost, 0
        if self.predicted:
            self.pending = self.trial_pending
            self.predicted = False
        elif self.cell.in_trial:
            self.cell.commit()
            self.committed = self.trial
            self.pending = np.zeros_like(self.pending)
            self.peak_phi = max(self.peak_phi, self.trial.diagnostics["friction_angle"])
        if self.secant is not None:
            self.secant.commit(self.committed.stress)

    def rollback(self) -> None:
        self.predicted = False
        if self.secant is not None:
            self.secant.rollback(self.committed.stress)
        self.drop_trial()

    def load(self, cell_arrays, pending, peak_phi) -> None:
        """The committed state of a checkpoint (:mod:`.state`)."""
        self.pending = np.array(pending, dtype=float)
        self.peak_phi = peak_phi
        self.predicted = False
        self.cell.load_state_arrays(cell_arrays)
        self.cell.commit()
        self.committed = self.cell.response()
