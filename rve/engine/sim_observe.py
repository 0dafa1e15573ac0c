"""Simulation's observables: energies, contact lists, stress and stiffness sums, balance ratios
(a mixin of :class:`rve.engine.simulation.Simulation`)."""

from __future__ import annotations

import numpy as np

from . import step as _s
from .state import ContactSet


class ObservablesMixin:
    """What a Simulation reports of its state and of its last force evaluation."""

    def set_angular_velocity(self, omega):
        """Set omega (n, 3) (3D) or (n, 1) (2D), and the angular momentum consistent with it."""
        st = self.state
        st.omega[:] = omega
        if st.dim == 3:
            self._rotations()
            Iw = np.einsum("nij,njk,nlk->nil", self._rot, self.inertia, self._rot)
            st.angmom[:] = np.einsum("nij,nj->ni", Iw, st.omega)

    def kinetic_energy(self, synchronized: bool = True) -> float:
        """Kinetic energy (translation + rotation, fluctuating velocities).

        The leapfrog keeps velocities at half steps; ``synchronized`` (default) first moves them
        to the current whole step with half a step of the current forces, so that kinetic plus
        elastic energy is conserved to O(dt^2) rather than O(dt).
        """
        st = self.state
        vel, omg = st.vel, st.omega
        if synchronized:
            if not self._forces_valid:
                self.compute_forces()
            free = st.dof_free
            dim = st.dim
            vel = vel + 0.5 * self.dt * (self.force / self.mass[:, None] + self.gravity[:dim]) * free[:, :dim]
            if dim == 2:
                omg = omg + 0.5 * self.dt * self.torque / self.inertia[:, None] * free[:, 2:3]
            else:
                Lh = st.angmom + 0.5 * self.dt * self.torque * free[:, 3:6]
                Iw_inv = np.einsum("nij,njk,nlk->nil", self._rot, self.inertia_inv, self._rot)
                omg = np.einsum("nij,nj->ni", Iw_inv, Lh)
                return 0.5 * float(np.sum(self.mass * np.einsum("ij,ij->i", vel, vel))) + 0.5 * float(
                    np.sum(np.einsum("ij,ij->i", Lh, omg))
                )
        e = 0.5 * float(np.sum(self.mass * np.einsum("ij,ij->i", vel, vel)))
        if st.dim == 2:
            e += 0.5 * float(np.sum(self.inertia * omg[:, 0] ** 2))
        else:
            e += 0.5 * float(np.sum(np.einsum("ij,ij->i", st.angmom, omg)))
        return e

    def elastic_energy(self) -> float:
        """Energy stored in the contact springs (normal and tangential), pairs and walls."""
        if not self._forces_valid:
            self.compute_forces(viscous=False)
        e = float(np.sum(self._pout["en"]))
        if self.walls:
            e += float(np.sum(self._wout["en"]))
        return e

    def _ensure_forces(self, fresh: bool):
        """What contacts() and branch_force_sum() read. fresh: the quasi-static forces of the
        current configuration (evaluated unless they are in the buffers); not fresh: whatever
        the last evaluation left (one step old after ``step``), or the quasi-static forces if
        there was none since the build, restore or last rebuild."""
        if fresh:
            if not self._forces_valid or self._forces_viscous:
                self.compute_forces(viscous=False)
        elif not self._forces_evaluated:
            self.compute_forces(viscous=False)

    def contacts(self, fresh: bool = True) -> ContactSet:
        """The pairs in contact.

        fresh=True: the quasi-static forces (no dashpot) of the current configuration, evaluated
        unless the last evaluation was that; fresh=False returns those of the last evaluation
        (one step old after ``step``: what a servo needs, at no cost), or evaluates them if
        there is none since the simulation was built or restored (a servo would otherwise see
        no contacts and zero stress in its first step)."""
        self._ensure_forces(fresh)
        pi, pj, ps = self._pairs
        out = self._pout
        m = out["nc"] > 0
        dim = self.state.dim
        shift = ps[m, :dim].astype(np.float64) @ self.cell.h.T
        branch = self.state.pos[pj[m]] + shift - self.state.pos[pi[m]]
        return ContactSet(
            i=pi[m],
            j=pj[m],
            shift=ps[m],
            branch=branch,
            force=out["f"][m].copy(),
            normal=out["nrm"][m].copy(),
            point=out["cp"][m].copy(),
            kn=out["kn"][m].copy(),
            kt=out["kt"][m].copy(),
            n_nodes=out["nc"][m].copy(),
            n_sliding=out["nsl"][m].copy(),
        )

    def branch_force_sum(self, fresh: bool = True) -> np.ndarray:
        """sum over the pairs in contact of branch (x) force, (dim, dim): the homogenized stress
        times -V, without building the contact list (the servo of a mixed-controlled cell reads
        it every step)."""
        self._ensure_forces(fresh)
        pi, pj, ps = self._pairs
        return _s.branch_force_sum(
            self.state.pos,
            pi,
            pj,
            ps,
            np.ascontiguousarray(self.cell.h, dtype=np.float64),
            self._pout["f"],
            self._pout["nc"],
        )

    def contact_stiffness_sum(self, fresh: bool = True) -> np.ndarray:
        """sum over the pairs in contact of d_i K_jk d_l (dim^4; rve.homogenize.tangent_from_sum
        makes the contact tangent of it), without building the contact list (the servo's model
        reads it every SERVO_MODEL_EVERY steps)."""
        self._ensure_forces(fresh)
        pi, pj, ps = self._pairs
        o = self._pout
        return _s.branch_stiffness_sum(
            self.state.pos,
            pi,
            pj,
            ps,
            np.ascontiguousarray(self.cell.h, dtype=np.float64),
            o["nrm"],
            o["kn"],
            o["kt"],
            o["nc"],
        )

    def node_checks(self) -> int:
        """Level-set evaluations (node-in-grid checks) in the last force evaluation."""
        return int(self._pout["nchk"].sum())

    def unbalanced_torque_ratio(self) -> float:
        """mean |net torque / r| over grains free to rotate, r their bounding radius, over mean
        |contact force| (0 at equilibrium), from the quasi-static forces of the current
        configuration: the moment balance beside :meth:`unbalanced_force_ratio`."""
        self._ensure_forces(True)
        c = self._pout
        fm = np.linalg.norm(c["f"][c["nc"] > 0], axis=1)
        st = self.state
        free = st.dof_free[:, 2] if st.dim == 2 else np.all(st.dof_free[:, 3:6], axis=1)
        if fm.size == 0 or not free.any():
            return 0.0
        net = np.linalg.norm(self.torque[free], axis=1) / self.radius[free]
        return float(net.mean() / fm.mean())

    def unbalanced_force_ratio(self) -> float:
        """mean |net force on free grains| / mean |contact force| (0 at equilibrium), from the
        quasi-static forces of the current configuration."""
        self._ensure_forces(True)
        c = self._pout
        fm = np.linalg.norm(c["f"][c["nc"] > 0], axis=1)
        if fm.size == 0:
            return 0.0
        free = np.all(self.state.dof_free[:, : self.state.dim], axis=1)
        net = np.linalg.norm(
            self.force[free] + self.mass[free, None] * self.gravity[: self.state.dim], axis=1
        )
        return float(net.mean() / fm.mean()) if free.any() else 0.0
