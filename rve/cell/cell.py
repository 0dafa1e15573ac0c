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

import math

import numpy as np

from ..engine import PeriodicCell, Simulation, Wall
from ..homogenize import (
    VOIGT,
    contact_tangent,
    invariants,
    n_voigt,
    strain_to_tensor,
    stress_asymmetry,
    tensor_to_stress_voigt,
)
from .handover import FE2HandOver
from .knobs import CellKnobs, Response
from .servo import ServoControl, _strain_of_rate


class Cell(ServoControl, FE2HandOver):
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

    # ---------------------------------------------------------------- loading

    def _n_steps(self, de) -> int:
        k = self.knobs
        if k.strain_rate is None:
            return k.steps_per_increment
        emax = float(np.max(np.abs(de))) if np.size(de) else 0.0
        return max(k.min_steps, int(math.ceil(emax / (k.strain_rate * self.sim.dt))))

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
            self.sim.step(n, L=self._apply_rate(L0))
            self.strain += n * _strain_of_rate(L0, dt)
        else:
            self._servo_steps(n, L0, mask, target, rate_e)
        taken = n
        if self.knobs.relax:
            taken += self.relax(stress_target)
        return self.response(tangent=tangent, strain=self.strain - e_start, steps=taken)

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
        """The velocity gradient L for the next steps: periodic cells, L checked and returned for
        ``Simulation.step(n, L=...)``; box cells, the walls' velocities set and None returned."""
        if self.mode == "periodic":
            a = float(np.abs(L).max()) * self.sim.dt
            # I + L dt keeps every direction's sense (x . F x > 0, so det(h) stays > 0) for sure when
            # a < 1 / dim (Gershgorin on its symmetric part); beyond, the exact test
            if a >= 1.0 / self.dim or not np.isfinite(a):
                self._check_one_step(L)
            return L
        else:
            for a in range(self.dim):
                lo, hi = self.sim.walls[2 * a], self.sim.walls[2 * a + 1]
                centre = 0.5 * (lo.point[a] + hi.point[a])
                for w in (lo, hi):
                    v = np.zeros(self.dim)
                    v[a] = L[a, a] * (w.point[a] - centre)
                    w.velocity = v
                    w.target_force = None
            return None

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
        held = self._apply_rate(zero)
        self.sim.step(0, L=held)  # the strain-controlled motion stops before the first check
        k = self.knobs
        taken = 0
        while taken < k.max_relax_steps:
            if mask.any():
                self._servo_steps(k.relax_check_every, zero, mask, target, np.zeros(self.nv))
            else:
                self.sim.step(k.relax_check_every, L=held)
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
        rate = float(np.linalg.norm(sim.velocity_gradient)) if self.mode == "periodic" else 0.0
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
