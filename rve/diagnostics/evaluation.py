"""The evaluation context of one tracker call: every quantity a diagnostic may read, computed once.

A registered diagnostic (:mod:`rve.diagnostics.registry`) receives one :class:`Evaluation`. Each
attribute is computed on first access and shared by every diagnostic of the call:

    cell, sim, dim, tracker, knobs  the cell, its simulation, 2 or 3, the tracker, its knobs
    contacts                        grain-grain contacts (``Simulation.contacts(fresh=True)``)
    all_contacts                    (branch, force, normal) with a box's walls as pseudo-contacts
    stress, inv                     the cell's stress tensor and its invariants (p, q, friction angle)
    dt                              the time the rates refer to
    applied_increment               the strain increment (dim, dim) since the previous evaluation
    eps_s, eps_v                    accumulated equivalent and volumetric strain
    rate(key, value)                backward-difference rate of a value kept by the tracker
    history                         the series kept for names that need "history"
    kin                             grain displacements / rotations over the interval ("kinematics")
    ccb_interval                    the CCB strain over the interval ("ccb")
"""

from __future__ import annotations

import numpy as np

from ..homogenize import invariants, strain_to_tensor
from . import ccb as _ccb
from .micro import ccb_kinematics, principal_2d, wall_pseudo_contacts

__all__ = ["Evaluation"]


class Evaluation:
    """Everything one evaluation may need, each piece computed on first access only."""

    def __init__(self, tracker, cell, strain_increment, dt_macro):
        self.tracker = tracker
        self.cell = cell
        self.sim = cell.sim
        self.dim = tracker.dim
        self._strain_increment = strain_increment
        self._dt_macro = dt_macro
        self._c = {}

    def _get(self, key, make):
        if key not in self._c:
            self._c[key] = make()
        return self._c[key]

    @property
    def knobs(self):
        return self.tracker.knobs

    @property
    def history(self) -> dict:
        """Lists by key (eps_s, eps_v, phi, e) up to this evaluation, for names that need "history"."""
        return self.tracker._hist

    @property
    def contacts(self):
        return self._get("contacts", lambda: self.sim.contacts(fresh=True))

    @property
    def stress(self):
        return self._get("stress", lambda: self.cell.stress_tensor(fresh=True))

    @property
    def inv(self):
        return self._get("inv", lambda: invariants(self.stress))

    @property
    def all_contacts(self):
        def make():
            c = self.contacts
            b, f, n = c.branch, c.force, c.normal
            if getattr(self.cell, "mode", "periodic") == "box":
                wb, wf, wn = wall_pseudo_contacts(self.sim)
                b, f, n = np.concatenate([b, wb]), np.concatenate([f, wf]), np.concatenate([n, wn])
            return b, f, n

        return self._get("all_contacts", make)

    @property
    def dt(self) -> float:
        t = self.tracker
        if self._dt_macro is not None:
            return float(self._dt_macro)
        if t._t_prev is None:
            return float("nan")
        return float(self.sim.time - t._t_prev)

    @property
    def applied_increment(self):
        """Applied strain increment (dim, dim) since the previous evaluation (None at the first)."""

        def make():
            if self._strain_increment is not None:
                return strain_to_tensor(np.asarray(self._strain_increment, float), self.dim)
            t = self.tracker
            if t._strain_prev is None or getattr(self.cell, "strain", None) is None:
                return None
            return strain_to_tensor(np.asarray(self.cell.strain, float) - t._strain_prev, self.dim)

        return self._get("de", make)

    @property
    def eps_s(self) -> float:
        de = self.applied_increment
        if de is None:
            return self.tracker._eps_s
        if self.dim == 2:
            e1, e2 = principal_2d(de)
        else:
            w = np.linalg.eigvalsh(de)
            e1, e2 = w[-1], w[0]
        return self.tracker._eps_s + 0.5 * float(e1 - e2)

    @property
    def eps_v(self) -> float:
        de = self.applied_increment
        return self.tracker._eps_v + (float(np.trace(de)) if de is not None else 0.0)

    def rate(self, key, value) -> float:
        prev = self.tracker._prev.get(key)
        dt = self.dt
        if prev is None or not dt > 0:
            return float("nan")
        return (value - prev) / dt

    # ------------------------------------------------------------------ kinematics
    @property
    def kin(self):
        """Grain displacements dx (n, dim) and rotations dth (n,) since the previous evaluation,
        and the new continuous positions; None at the first evaluation."""
        return self._get("kin", self.tracker._kinematics_step_of(self.sim))

    @property
    def ccb_interval(self):
        def make():
            t = self.tracker
            k = self.kin
            if t._loop is None or k is None:
                return None
            g = t._loop["grains"]
            p0 = t._loop["points"]
            du = k["dx"][g]
            u0 = (t._xu - t._xu_ref)[g]
            # displacements relative to the loop's mean translation (frame-free u_r, u_t)
            u0 = u0 - u0.mean(axis=0)
            du_rel = du - du.mean(axis=0)
            dt = self.dt
            eps, grad, area = _ccb.strain_increment(p0, p0 + du)
            kin = ccb_kinematics(p0, u0, du_rel, dt if dt > 0 else 1.0)
            return {"eps": eps, "grad": grad, "area": area, "links": g.shape[0], "kin": kin}

        return self._get("ccb_interval", make)
