"""The representative volume element: a periodic (or wall-bounded) cell driven by strain.

``Cell.deform(strain_increment)`` applies a macroscopic small-strain increment (Voigt, engineering
shear; see :mod:`rve.homogenize`) through the cell's velocity gradient over a number of DEM steps,
optionally relaxes to equilibrium, and returns a :class:`Response` with the homogenized stress
(Eq. 2.1), a tangent and the quasi-static indicators. Components may instead be stress-controlled
(mixed control): a servo on the cell's velocity gradient drives them to a target.

This is what the FE² solver calls at each Gauss point: ``snapshot()`` / ``restore()`` go back to
the last converged state exactly, ``save()`` / ``load()`` persist it.
"""

from __future__ import annotations

import copy
import json
import math
from dataclasses import asdict, dataclass

import numpy as np

from .engine import PeriodicCell, Simulation, Wall
from .engine.servo import STATUS_SERVO_CHECK, Servo
from .homogenize import (
    VOIGT,
    contact_tangent,
    invariants,
    n_voigt,
    strain_to_tensor,
    stress_asymmetry,
    tangent_from_sum,
    tensor_to_strain_voigt,
    tensor_to_stress_voigt,
)
from .util.files import atomic_write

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


class Cell:
    """A periodic RVE around a :class:`rve.engine.Simulation` (or a wall-bounded box).

    mode "periodic": the simulation's cell must be periodic on every axis.
    mode "box": the simulation has 2 dim axis-aligned frictionless walls (order: -x, +x, -y, +y
    (, -z, +z)) that move to impose normal strains or servo normal stresses; shear components
    must stay zero.
    """

    def __init__(self, sim: Simulation, knobs: CellKnobs | None = None, mode: str = "periodic"):
        self.sim = sim
        self.knobs = knobs or CellKnobs()
        self.dim = sim.state.dim
        self.nv = n_voigt(self.dim)
        if mode not in ("periodic", "box"):
            raise ValueError(f"cell mode: {mode!r}; allowed: 'periodic' or 'box'")
        self.mode = mode
        if mode == "periodic" and not all(sim.cell.periodic):
            raise ValueError("cell mode 'periodic': the simulation's cell is not periodic on every axis")
        if mode == "box" and len(sim.walls) != 2 * self.dim:
            raise ValueError(
                f"cell mode 'box': needs {2 * self.dim} walls (-x, +x, -y, +y(, -z, +z)), "
                f"found {len(sim.walls)}"
            )
        self.strain = np.zeros(self.nv)  # accumulated macroscopic strain (engineering shear)
        self._committed = None
        self._in_trial = False  # a trial() since the last commit() / rollback()
        self.history = []

    # ---------------------------------------------------------------- geometry
    def volume(self) -> float:
        if self.mode == "periodic":
            return self.sim.cell.volume
        w = self.sim.walls
        return float(np.prod([abs((w[2 * a + 1].point - w[2 * a].point)[a]) for a in range(self.dim)]))

    def solid_volume(self) -> float:
        st, b = self.sim.state, self.sim.bank
        return float(np.sum(b.volume[st.template] * st.scale**self.dim))

    def void_ratio(self) -> float:
        vs = self.solid_volume()
        return (self.volume() - vs) / vs

    # ---------------------------------------------------------------- stress
    def stress_tensor(self, fresh: bool = True) -> np.ndarray:
        """Full homogenized stress (Eq. 2.1) from grain-grain contacts (and walls in box mode).

        fresh=False uses the forces of the last step (no extra force evaluation)."""
        s = -self.sim.branch_force_sum(fresh) / self.volume()  # = contact_stress of contacts(fresh)
        if self.mode == "box":
            # wall contacts: branch from the grain centre to the contact point on the wall
            o = self.sim._wout
            pos = self.sim.state.pos
            for k, w in enumerate(self.sim.walls):
                f = o["f"][:, k, :]  # force on the grain by the wall
                m = o["nc"][:, k] > 0
                if not np.any(m):
                    continue
                # lever from the grain to the wall plane along the normal
                gap = (pos[m] - w.point) @ w.normal
                d = -gap[:, None] * w.normal[None, :]
                # the wall acts on the grain: a "contact" with d from the grain to the wall, force on
                # the wall = -f -> contributes -(1/V) d (x) (-f)
                s += np.einsum("ci,cj->ij", d, f[m]) / self.volume()
        return s

    def wall_stress(self) -> np.ndarray:
        """Box mode: normal stresses from the wall reactions (compression negative)."""
        wf = self.sim.wall_forces()
        out = np.zeros(self.dim)
        V = self.volume()
        for a in range(self.dim):
            length = abs((self.sim.walls[2 * a + 1].point - self.sim.walls[2 * a].point)[a])
            area = V / length
            push = 0.5 * (
                -(wf[2 * a] @ self.sim.walls[2 * a].normal)
                - (wf[2 * a + 1] @ self.sim.walls[2 * a + 1].normal)
            )
            out[a] = -push / area
        return out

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

    # ---------------------------------------------------------------- loading
    def _n_steps(self, de) -> int:
        k = self.knobs
        if k.strain_rate is None:
            return k.steps_per_increment
        emax = float(np.max(np.abs(de))) if np.size(de) else 0.0
        return max(k.min_steps, int(math.ceil(emax / (k.strain_rate * self.sim.dt))))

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
        self._apply_rate(L)
        self.sim.step()
        self.strain += _strain_of_rate(L, self.sim.dt)

    def stress_error(self, mask, target) -> float:
        """Largest |stress - target| of the stress-controlled components, relative to the
        largest |target| (or the mean pressure where the targets are 0)."""
        if not np.any(mask):
            return 0.0
        sig = tensor_to_stress_voigt(self.stress_tensor(fresh=False))
        scale = max(float(np.max(np.abs(target[mask]))), abs(float(np.mean(sig[: self.dim]))), 1e-300)
        return float(np.max(np.abs(sig[mask] - target[mask]))) / scale

    def deform(
        self, strain_increment=None, stress_target=None, steps=None, tangent=None, spin=None
    ) -> Response:
        """Apply a strain increment (Voigt) with optional stress-controlled components.

        stress_target: None or an array (nv,) with NaN for strain-controlled components and the
        target stress (tension positive) for stress-controlled ones; the strain increment's
        entries for those components are ignored. spin: None or the increment of the skew part W
        of the displacement gradient, applied with the strain (periodic cells only): 2D a number
        w = W_xy (W_yx = -w), 3D three numbers in the order of the Voigt shear components,
        (W_yz, W_xz, W_xy). Simple shear u_i = gamma x_j is the engineering shear strain gamma
        plus the spin W_ij = gamma / 2 (``rve.scene.stage_spin``). The strain the cell records
        stays the symmetric part; the spin rotates the cell and the affine field. Returns the
        response at the end.
        """
        dim, nv = self.dim, self.nv
        de = (
            np.zeros(nv)
            if strain_increment is None
            else np.asarray(strain_increment, dtype=np.float64).copy()
        )
        if de.shape != (nv,):
            raise ValueError(f"strain_increment: shape {de.shape}; allowed: ({nv},) Voigt")
        if not np.all(np.isfinite(de)):
            raise ValueError("strain_increment: contains NaN or inf")
        mask, target = self._target(stress_target)
        de[mask] = 0.0
        W = self._spin_tensor(spin)
        if self.mode == "box" and (np.any(de[dim:] != 0) or np.any(W != 0)):
            raise ValueError(
                "cell mode 'box': shear strain increments and spin must be 0 (walls are axis-aligned)"
            )
        n = int(steps) if steps is not None else self._n_steps(de)
        dt = self.sim.dt
        rate_e = de / (n * dt)
        L0 = (strain_to_tensor(de, dim) + W) / (n * dt)
        e_start = self.strain.copy()
        if not mask.any():
            # pure strain control: one rate for the whole increment, stepped in one go
            self._apply_rate(L0)
            self.sim.step(n)
            self.strain += n * _strain_of_rate(L0, dt)
        else:
            self._servo_steps(n, L0, mask, target, rate_e)
        taken = n
        if self.knobs.relax:
            taken += self.relax(stress_target)
        return self.response(tangent=tangent, strain=self.strain - e_start, steps=taken)

    # ---------------------------------------------------------------- FE² hand-over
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

    def _spin_tensor(self, spin) -> np.ndarray:
        """The skew tensor W (dim, dim) of a ``deform`` spin (see there)."""
        dim = self.dim
        W = np.zeros((dim, dim))
        if spin is None:
            return W
        w = np.atleast_1d(np.asarray(spin, dtype=np.float64))
        ns = 1 if dim == 2 else 3
        if w.shape != (ns,):
            allowed = "a number (W_xy)" if dim == 2 else "3 numbers (W_yz, W_xz, W_xy)"
            raise ValueError(f"spin: shape {np.shape(spin)}; allowed: {allowed}")
        if not np.all(np.isfinite(w)):
            raise ValueError("spin: contains NaN or inf")
        for k, (a, b) in enumerate(VOIGT[dim][dim:]):
            W[a, b], W[b, a] = w[k], -w[k]
        return W

    def _apply_rate(self, L):
        if self.mode == "periodic":
            a = float(np.abs(L).max()) * self.sim.dt
            # I + L dt keeps every direction's sense (x . F x > 0, so det(h) stays > 0) for sure when
            # a < 1 / dim (Gershgorin on its symmetric part); beyond, the exact test
            if a >= 1.0 / self.dim or not np.isfinite(a):
                self._check_one_step(L)
            self.sim.cell.L = L
        else:
            for a in range(self.dim):
                lo, hi = self.sim.walls[2 * a], self.sim.walls[2 * a + 1]
                centre = 0.5 * (lo.point[a] + hi.point[a])
                for w in (lo, hi):
                    v = np.zeros(self.dim)
                    v[a] = L[a, a] * (w.point[a] - centre)
                    w.velocity = v
                    w.target_force = None

    def _check_one_step(self, L):
        F = np.eye(self.dim) + self.sim.dt * L  # the cell's deformation over one step
        stretch = float(np.linalg.eigvalsh(0.5 * (F + F.T))[0]) if np.all(np.isfinite(F)) else float("nan")
        if not stretch > 0:  # some direction reversed: det(h) <= 0, or h flipped through 0
            raise ValueError(
                f"velocity gradient: one step would turn the periodic cell inside out "
                f"(det(I + L dt) = {np.linalg.det(F):.4g}, smallest stretch {stretch:.4g} <= 0, "
                f"|L| dt = {np.abs(L).max() * self.sim.dt:.3g}); allowed: a strain per step well "
                "below 1 (more steps per strain_increment, or a lower max_servo_strain_rate / "
                "max_servo_strain)"
            )

    def unbalanced(self) -> float:
        """The larger of the unbalanced-force and unbalanced-torque ratios: how far from
        equilibrium, forces and moments (Simulation.unbalanced_force_ratio / _torque_ratio)."""
        return max(self.sim.unbalanced_force_ratio(), self.sim.unbalanced_torque_ratio())

    def relax(self, stress_target=None) -> int:
        """Step until the unbalanced-force and unbalanced-torque ratios are below
        ``unbalanced_tol`` (or ``max_relax_steps``); returns the steps taken.

        Strain-controlled components are frozen (L = 0). Under mixed control (``stress_target``
        as in :meth:`deform`) the stress-controlled components stay servoed to their targets,
        and relaxation also waits until they are within ``unbalanced_tol`` of them
        (:meth:`stress_error`)."""
        mask, target = self._target(stress_target)
        zero = np.zeros((self.dim, self.dim))
        self._apply_rate(zero)
        k = self.knobs
        taken = 0
        while taken < k.max_relax_steps:
            if mask.any():
                self._servo_steps(k.relax_check_every, zero, mask, target, np.zeros(self.nv))
            else:
                self.sim.step(k.relax_check_every)
            taken += k.relax_check_every
            if self.unbalanced() < k.unbalanced_tol and self.stress_error(mask, target) < k.unbalanced_tol:
                break
        return taken

    # ---------------------------------------------------------------- response
    def response(self, tangent=None, strain=None, steps=0) -> Response:
        sim = self.sim
        c = sim.contacts()
        V = self.volume()
        sig = self.stress_tensor()
        kind = tangent or self.knobs.tangent
        if kind == "contact":
            D = contact_tangent(c.branch, c.normal, c.kn, c.kt, V)
        elif kind == "contact_all":
            ratio = (
                np.where(c.kn > 0, 1.0, 0.0)
                * (sim.state.kt[c.i] + sim.state.kt[c.j])
                / (sim.state.kn[c.i] + sim.state.kn[c.j])
            )
            D = contact_tangent(c.branch, c.normal, c.kn, c.kn * ratio, V)
        else:
            D = None  # computed by perturbation_tangent() from the committed state
        inv = invariants(sig)
        ke = sim.kinetic_energy(synchronized=False)
        ee = sim.elastic_energy()
        st = sim.state
        # inertial number I = gamma_dot d sqrt(rho / p)
        rate = float(np.linalg.norm(sim.cell.L)) if self.mode == "periodic" else 0.0
        dmean = 2.0 * float(np.mean(sim.radius))
        rho = float(np.mean(st.density))
        inertial = (
            rate * dmean * math.sqrt(rho / inv["p"]) if inv["p"] > 0 else float("inf") if rate > 0 else 0.0
        )
        free = np.all(st.dof_free[:, : self.dim], axis=1)
        # coordination: contacts per grain (each contact counted for both grains)
        ncont = c.n
        z = 2.0 * ncont / max(int(free.sum()), 1)
        nodes = c.n_nodes.sum()
        diag = {
            "p": inv["p"],
            "q": inv["q"],
            "friction_angle": inv["friction_angle"],
            "void_ratio": self.void_ratio(),
            "coordination": z,
            "n_contacts": ncont,
            "sliding_fraction": float(c.n_sliding.sum() / nodes) if nodes else 0.0,
        }
        ind = {
            "inertial_number": inertial,
            "kinetic_to_elastic": ke / ee if ee > 0 else float("inf") if ke > 0 else 0.0,
            "unbalanced_force": sim.unbalanced_force_ratio(),
            "unbalanced_torque": sim.unbalanced_torque_ratio(),
            "kinetic_energy": ke,
            "elastic_energy": ee,
        }
        return Response(
            stress=tensor_to_stress_voigt(sig),
            stress_tensor=sig,
            asymmetry=stress_asymmetry(sig),
            tangent=D,
            indicators=ind,
            diagnostics=diag,
            strain=np.zeros(self.nv) if strain is None else strain,
            steps=steps,
        )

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

    # ---------------------------------------------------------------- state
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


def _strain_of_rate(L, dt) -> np.ndarray:
    return tensor_to_strain_voigt(L * dt)


def box_walls(lo, hi, kn=None, kt=None) -> list:
    """The 2 dim frictionless walls of an axis-aligned box [lo, hi] (order -x, +x, -y, +y, ...)."""
    lo = np.asarray(lo, float)
    hi = np.asarray(hi, float)
    dim = lo.shape[0]
    walls = []
    names = "xyz"
    for a in range(dim):
        n = np.zeros(dim)
        n[a] = 1.0
        walls.append(Wall(lo.copy(), n, mu=0.0, kn=kn, kt=kt, name=f"-{names[a]}"))
        walls.append(Wall(hi.copy(), -n, mu=0.0, kn=kn, kt=kt, name=f"+{names[a]}"))
    return walls


__all__ = ["Cell", "CellKnobs", "Response", "box_walls", "VOIGT", "PeriodicCell"]
