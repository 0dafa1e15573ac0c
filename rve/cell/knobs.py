"""The cell's value objects: its numerical knobs (:class:`CellKnobs`) and what an increment
returns (:class:`Response`)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["TANGENTS", "SERVO_TIME_FRACTION", "SERVO_MODEL_EVERY", "CellKnobs", "Response"]

TANGENTS = ("contact", "contact_all", "perturbation")

#: the servo's reference time is max(dt, SERVO_TIME_FRACTION x dt_critical) (Cell.servo_time)
SERVO_TIME_FRACTION = 0.2
#: steps between two refreshes of the servo's model (modulus estimate, feed-forward)
SERVO_MODEL_EVERY = 20


@dataclass(frozen=True)
class CellKnobs:
    """Numerical knobs of a cell (named, with defaults).

    steps_per_increment  DEM steps over which an increment is applied (200). Ignored when
                         ``strain_rate`` is set.
    strain_rate          if set, the number of steps is |de|_max / (strain_rate dt), at least
                         ``min_steps``.
    relax                after the increment, step until the unbalanced-force ratio and the
                         unbalanced-torque ratio (net torques over a grain radius) are below
                         ``unbalanced_tol`` (or ``max_relax_steps``): strain-controlled components
                         frozen (L = 0), stress-controlled ones still servoed to their targets
                         until they are within ``unbalanced_tol`` of them too (False).
    servo_gain           fraction of the stress error corrected per servo time for stress-controlled
                         components, divided by the current modulus estimate (0.2). The servo time
                         is max(dt, 0.2 dt_critical) (:meth:`Cell.servo_time`): one DEM step at the
                         default time step, so that below it the servo's strain rate per unit time
                         does not depend on dt.
    max_servo_strain_rate  cap on |L| from the servo (1/s) (None: ``max_servo_strain`` per servo
                         time).
    max_servo_strain     the default cap: largest servo strain per servo time (3e-2). A target far
                         from the current stress otherwise asks for 0.3-2 per step (an
                         OverlapError at once, a collapsed or flipped cell); ordinary runs ask
                         for <= 0.028 (consolidation at k_n / p = 100: 0.02; the first increment
                         of a drained test at servo_gain 0.2: 0.028) and are not affected.
    tangent              "contact" (contact stiffnesses, sliding contacts' tangential term
                         dropped), "contact_all" (YADE's: sliding contacts counted) or
                         "perturbation" (finite differences from the committed state) ("contact").
    perturbation         strain of each finite-difference probe (1e-5).
    """

    steps_per_increment: int = 200
    strain_rate: float | None = None
    min_steps: int = 10
    relax: bool = False
    unbalanced_tol: float = 1e-2
    max_relax_steps: int = 20000
    relax_check_every: int = 50
    servo_gain: float = 0.2
    max_servo_strain_rate: float | None = None
    max_servo_strain: float = 3e-2
    tangent: str = "contact"
    perturbation: float = 1e-5

    def __post_init__(self):
        if self.steps_per_increment < 1:
            raise ValueError(f"steps_per_increment: {self.steps_per_increment}; allowed: >= 1")
        if self.strain_rate is not None and not self.strain_rate > 0:
            raise ValueError(f"strain_rate: {self.strain_rate}; allowed: > 0 or None")
        if self.tangent not in TANGENTS:
            raise ValueError(f"tangent: {self.tangent!r}; allowed: {TANGENTS}")
        if not (0 < self.servo_gain < 1):
            raise ValueError(f"servo_gain: {self.servo_gain}; allowed: 0 < gain < 1")
        if self.max_servo_strain_rate is not None and not self.max_servo_strain_rate > 0:
            raise ValueError(f"max_servo_strain_rate: {self.max_servo_strain_rate}; allowed: > 0 or None")
        if not (0 < self.max_servo_strain < 0.5):
            raise ValueError(
                f"max_servo_strain: {self.max_servo_strain}; allowed: 0 < value < 0.5 (strain per servo time)"
            )
        if not self.unbalanced_tol > 0:
            raise ValueError(f"unbalanced_tol: {self.unbalanced_tol}; allowed: > 0")
        if not self.perturbation > 0:
            raise ValueError(f"perturbation: {self.perturbation}; allowed: > 0")


@dataclass
class Response:
    """What a cell returns after an increment.

    The stress and tangent are the quasi-static response of the state reached: the contact
    forces of the final configuration without the normal dashpot (no rate term), whose shear
    springs hold the relative motion of the steps taken (no look-ahead increment).

    stress (nv,) symmetric part in Voigt order; stress_tensor (dim, dim) full tensor; asymmetry
    |skew|/|sym|; tangent (nv, nv) or None; indicators: inertial_number, kinetic_to_elastic,
    unbalanced_force, unbalanced_torque; diagnostics: p, q, friction_angle, void_ratio, coordination,
    sliding_fraction,
    n_contacts, ... ; steps: DEM steps taken.
    """

    stress: np.ndarray
    stress_tensor: np.ndarray
    asymmetry: float
    tangent: np.ndarray | None
    indicators: dict
    diagnostics: dict
    strain: np.ndarray
    steps: int
