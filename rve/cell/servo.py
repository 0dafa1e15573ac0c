"""Mixed control of a cell: the stress servo on its velocity gradient.

The stress-controlled components of an increment (``Cell.deform(..., stress_target=...)``) are
driven to their targets by feed-forward (hold the stress against the imposed strain rate, from
the contact tangent) plus ``servo_gain`` x (target - stress) / modulus per servo time, capped;
in compiled chunks (:mod:`rve.engine.servo`, the same law bit for bit) where the simulation can.
:class:`ServoControl` is that part of :class:`rve.cell.Cell` (a mixin: it reads the cell's
``sim``, ``knobs``, ``dim``, ``nv``, ``mode`` and ``strain``).
"""

from __future__ import annotations

import numpy as np

from ..engine.servo import STATUS_SERVO_CHECK, Servo
from ..homogenize import (
    contact_tangent,
    strain_to_tensor,
    tangent_from_sum,
    tensor_to_strain_voigt,
    tensor_to_stress_voigt,
)
from .knobs import SERVO_MODEL_EVERY, SERVO_TIME_FRACTION

__all__ = ["ServoControl"]


def _strain_of_rate(L, dt) -> np.ndarray:
    return tensor_to_strain_voigt(L * dt)


class ServoControl:
    """The servo of :class:`rve.cell.Cell` (see the module docstring)."""

    def modulus_estimate(self, D=None) -> np.ndarray:
        """Diagonal of the contact tangent, floored by the grains' own stiffness scale (D: that
        tangent if the caller has it, of ``contacts(fresh=False)``)."""
        if D is None:
            c = self.sim.contacts(fresh=False)
            D = contact_tangent(c.branch, c.normal, c.kn, c.kt, self.volume())
        return np.maximum(np.diag(D), self._modulus_floor())

    def _modulus_floor(self) -> float:
        """The grains' own stiffness scale below which a modulus estimate is not taken."""
        r = float(np.mean(self.sim.radius))
        k = float(np.mean(self.sim.state.kn))
        keq = {"volumetric": k * r ** (self.dim - 1) * 0.1, "hertz": k * r * 0.1}.get(self.sim.law.law, k)
        return 0.05 * keq / r ** (self.dim - 2)

    def _servo_model(self, mask, rate_e):
        """Modulus estimates and the feed-forward rates of the stress-controlled components."""
        D = tangent_from_sum(self.sim.contact_stiffness_sum(fresh=False), self.volume())
        M = self.modulus_estimate(D)
        Dm = D[np.ix_(mask, mask)] + np.diag(np.maximum(M[mask] - np.diag(D)[mask], 0.0))
        ff = np.zeros(self.nv)
        free = ~mask
        if free.any():
            ff[mask] = -np.linalg.solve(Dm, D[np.ix_(mask, free)] @ rate_e[free])
        return M, ff

    def servo_time(self) -> float:
        """The time over which the servo corrects ``servo_gain`` of the stress error:
        max(dt, SERVO_TIME_FRACTION x dt_critical). At the default time step (0.2 dt_critical)
        and above it is one DEM step, as before; below it the servo's strain rate per unit time
        stays that of the default step instead of growing as 1 / dt."""
        return max(self.sim.dt, SERVO_TIME_FRACTION * self.sim.dt_critical)

    def servo_rate_cap(self) -> float:
        """Largest |servo strain rate| (1/s): ``max_servo_strain_rate``, or ``max_servo_strain``
        per servo time."""
        k = self.knobs
        return (
            k.max_servo_strain_rate
            if k.max_servo_strain_rate is not None
            else k.max_servo_strain / self.servo_time()
        )

    def _target(self, stress_target):
        """(mask, target) of a Voigt stress target with NaN where strain-controlled."""
        nv = self.nv
        if stress_target is None:
            return np.zeros(nv, bool), np.zeros(nv)
        t = np.asarray(stress_target, dtype=np.float64)
        if t.shape != (nv,):
            raise ValueError(
                f"stress_target: shape {t.shape}; allowed: ({nv},) with NaN where strain-controlled"
            )
        mask = np.isfinite(t)
        return mask, np.where(mask, t, 0.0)

    def _servo_steps(self, n, L0, mask, target, rate_e, compiled=None):
        """n DEM steps with the strain-controlled velocity gradient L0 and the servo on the
        stress-controlled components (mask): feed-forward (hold the stress against the imposed
        strain rate, from the contact tangent) plus servo_gain x (target - stress) / modulus per
        servo time, capped at servo_rate_cap(). The model (modulus, feed-forward) is refreshed
        every SERVO_MODEL_EVERY steps.

        compiled (None: whenever the simulation can): the steps run in compiled chunks
        (rve.engine.servo, the same law and model bit for bit), from one step that needs Python
        (a rebuild, a velocity gradient to check) to the next."""
        tau = self.servo_time()
        cap = self.servo_rate_cap()
        if compiled is None:
            compiled = self.mode == "periodic" and self.sim.can_servo_compiled()
        if compiled:
            self._servo_steps_compiled(n, L0, mask, target, rate_e, tau, cap)
            return
        for s in range(n):
            if s % SERVO_MODEL_EVERY == 0:
                M, ff = self._servo_model(mask, rate_e)
            self._servo_step(L0, mask, target, M, ff, tau, cap)

    def _servo_steps_compiled(self, n, L0, mask, target, rate_e, tau, cap):
        """_servo_steps in compiled chunks (rve.engine.servo.chunk_servo, which refreshes the
        model itself); the step after a neighbour-list rebuild is taken by _servo_step."""
        M = np.zeros(self.nv)
        ff = np.zeros(self.nv)
        sv = Servo(
            mask,
            target,
            ff,
            M,
            float(self.knobs.servo_gain),
            float(tau),
            float(cap),
            np.ascontiguousarray(L0, dtype=np.float64),
            self.strain,
            self._modulus_floor(),
            np.ascontiguousarray(rate_e, dtype=np.float64),
            0,
            SERVO_MODEL_EVERY,
        )
        s = 0
        while s < n:
            self.sim._ensure_forces(False)  # what stress_tensor(fresh=False) reads
            done, status = self.sim.step_servo(n - s, sv._replace(s0=s))
            s += done
            if s == n:
                break
            if status == STATUS_SERVO_CHECK:
                # a velocity gradient that fails the one-step test: the test raises its message
                self._check_one_step(self.sim.cell.L)
                raise RuntimeError(f"servo: the compiled chunk stopped after {s} of {n} steps")
            if s % SERVO_MODEL_EVERY == 0:
                M[:], ff[:] = self._servo_model(mask, rate_e)
            self._servo_step(L0, mask, target, M, ff, tau, cap)
            s += 1

    def _servo_step(self, L0, mask, target, M, ff, tau, cap):
        """One servo-controlled step in Python (the law of rve.engine.servo.chunk_servo)."""
        sig = tensor_to_stress_voigt(self.stress_tensor(fresh=False))
        rate = np.clip(ff + self.knobs.servo_gain * (target - sig) / M / tau, -cap, cap)
        L = L0 + strain_to_tensor(np.where(mask, rate, 0.0), self.dim)
        self.sim.step(L=self._apply_rate(L))
        self.strain += _strain_of_rate(L, self.sim.dt)

    def stress_error(self, mask, target) -> float:
        """Largest |stress - target| of the stress-controlled components, relative to the
        largest |target| (or the mean pressure where the targets are 0)."""
        if not np.any(mask):
            return 0.0
        sig = tensor_to_stress_voigt(self.stress_tensor(fresh=False))
        scale = max(float(np.max(np.abs(target[mask]))), abs(float(np.mean(sig[: self.dim]))), 1e-300)
        return float(np.max(np.abs(sig[mask] - target[mask]))) / scale
