"""The LS-DEM simulation: grains, neighbours, contact, integration, boundaries (thesis Appendix B).

``Simulation`` wires the kernels of :mod:`rve.engine.neighbors`, :mod:`rve.engine.step` (which
calls :mod:`rve.engine.pairs`, :mod:`rve.engine.walls` and :mod:`rve.engine.integrate`) together;
it holds no physics of its own. Its methods live in four modules: this one (set-up, time steps,
forces, stepping), :mod:`rve.engine.sim_buffers` (neighbour list, buffers, kernel records),
:mod:`rve.engine.sim_observe` (energies, contacts, sums) and :mod:`rve.engine.sim_snapshot`
(snapshots and files).

One step (leapfrog):
  1. rebuild the Verlet list when grains or the cell have moved by more than half the skin
     (periodic positions are wrapped then, and the shear history follows its pairs);
  2. grain-pair and grain-wall contact forces (per-pair / per-grain buffers, race-free);
  3. per-grain sums over a fixed CSR (deterministic order), body forces, damping;
  4. integrate, move walls (prescribed or servo velocity), deform the cell (affine remap).

Units are the scene's (SI unless a scene chooses another consistent set).
"""

from __future__ import annotations

import numba as nb
import numpy as np

from . import lean as _lean
from . import servo as _servo
from . import step as _s
from .integrate import critical_timestep, max_dt_safety, stable_timestep
from .laws import TABLE, ContactLaw
from .records import BuildRef
from .sim_buffers import BuffersMixin
from .sim_observe import ObservablesMixin
from .sim_snapshot import SnapshotsMixin, compact_history, expand_history  # noqa: F401 (old paths)
from .state import OverlapError, PeriodicCell, State


class Simulation(BuffersMixin, ObservablesMixin, SnapshotsMixin):
    """An LS-DEM simulation of grains drawn from a template bank.

    Knobs (named, with defaults):
      dt            time step; None = ``dt_safety * critical_timestep()``. A dt above the packing
                    stability limit ``dt_stable`` is refused with a message.
      dt_safety     fraction of the (single-contact) critical step used when dt is None (0.2);
                    allowed up to ``max_dt_safety = dt_stable / dt_critical`` (2D discs, local
                    damping 0.3, restitution 0.5: 0.31; 3D: 0.259; see
                    :func:`rve.engine.integrate.stable_timestep`).
      local_damping Cundall's alpha (0).  global_damping: c in F -= c m v [1/s] (0).
      gravity       body acceleration (dim,) (0).
      skin          Verlet skin; None = 0.1 x the smallest bounding radius.
      max_overlap   largest overlap allowed, as a fraction of the smaller grain's bounding radius
                    (0.25); beyond it the step stops with OverlapError.
      overlap_ref   overlap (fraction of radius) at which the nonlinear laws' stiffness is taken
                    for the time-step estimate (0.05).
      rot_iterations fixed-point iterations of the 3D rotation update (3).
      parallel_threshold  grain count from which the threaded kernels are used (2000); below it
                    the serial twins run (thread start-up costs more than a small system's work;
                    under MPI set NUMBA_NUM_THREADS=1 anyway).
      fused         run small wall-free systems in compiled chunks of steps (True).
      sphere_orientation  integrate the orientation (quaternion) of spheres (True). A sphere's
                    orientation enters no force, torque or stress; False leaves the quaternions
                    of spheres as they are on the lean path (rve.engine.lean: wall-free sphere
                    systems), which saves about a third of its integration step. Not saved in
                    files (a loaded simulation has the default).
    """

    def __init__(
        self,
        bank,
        state: State,
        law: ContactLaw | None = None,
        cell: PeriodicCell | None = None,
        walls=(),
        dt=None,
        dt_safety=0.2,
        local_damping=0.0,
        global_damping=0.0,
        gravity=None,
        skin=None,
        max_overlap=0.25,
        overlap_ref=0.05,
        rot_iterations=3,
        pair_capacity=None,
        wall_capacity=None,
        parallel_threshold=2000,
        fused=True,
        sphere_orientation=True,
    ):
        self.bank = bank
        self.state = state
        self._rec = None  # the kernels' records (see _records)
        self.law = law or ContactLaw()
        dim = state.dim
        if bank.dim != dim:
            raise ValueError(f"state.pos: dimension {dim} differs from the template bank's {bank.dim}")
        nt = bank.radius.shape[0]
        if state.n and (state.template.min() < 0 or state.template.max() >= nt):
            raise ValueError(f"state.template: indices outside [0, {nt}) of the template bank")
        only_discs = bool(np.all(bank.is_disc[np.unique(state.template)])) if state.n else True
        if not TABLE[self.law.law].LEVELSET and not only_discs:
            raise ValueError(
                f"contact.law: {self.law.law!r} is defined for discs/spheres only; allowed for "
                "level-set grains: 'volumetric' (convergent) or 'node' (thesis per-node)"
            )
        self.uses_levelsets = not only_discs
        if not (0 <= local_damping < 1):
            raise ValueError(f"local_damping: {local_damping!r}; allowed: 0 <= alpha < 1")
        if not global_damping >= 0:
            raise ValueError(f"global_damping: {global_damping!r}; allowed: >= 0")
        if not (0 < max_overlap <= 1):
            raise ValueError(f"max_overlap: {max_overlap!r}; allowed: 0 < value <= 1")
        self.local_damping = float(local_damping)
        self.global_damping = float(global_damping)
        self.max_overlap = float(max_overlap)
        self.overlap_ref = float(overlap_ref)
        self.rot_iterations = int(rot_iterations)
        self.gravity = (
            np.zeros(3)
            if gravity is None
            else np.concatenate([np.asarray(gravity, float), np.zeros(3 - dim)])
        )
        if cell is None:
            lo = state.pos.min(axis=0) if state.n else np.zeros(dim)
            hi = state.pos.max(axis=0) if state.n else np.ones(dim)
            cell = PeriodicCell(np.diag(np.maximum(hi - lo, 1.0) * 1.5 + 1e-12), periodic=(False,) * dim)
        if cell.dim != dim:
            raise ValueError(f"cell: dimension {cell.dim} differs from the grains' {dim}")
        self.cell = cell
        self.walls = list(walls)
        for w in self.walls:
            if w.point.shape != (dim,):
                raise ValueError(f"wall {w.name!r}.point: dimension {w.point.shape} differs from {dim}")
        self.time = 0.0
        self.step_count = 0
        self.parallel_threshold = int(parallel_threshold)
        self.fused = bool(fused)
        self.sphere_orientation = bool(sphere_orientation)
        self._select_kernels()
        self._update_mass()
        rmin = float(np.min(self.radius)) if state.n else 1.0
        self.skin = 0.1 * rmin if skin is None else float(skin)
        if not self.skin > 0:
            raise ValueError(f"skin: {skin!r}; allowed: > 0")
        # per-pair / per-grain-wall node-contact capacity: grown (doubled) on overflow
        self.pair_capacity = int(pair_capacity or (1 if not self.uses_levelsets else 16))
        self.wall_capacity = int(wall_capacity or (1 if not self.uses_levelsets else 16))
        self.dt_critical = self.critical_timestep()
        self.dt_stable = self.stable_timestep(self.dt_critical)
        self.max_dt_safety = max_dt_safety(self.dt_stable, self.dt_critical)
        if dt is None:
            if not (np.isfinite(dt_safety) and 0 < dt_safety <= self.max_dt_safety):
                raise ValueError(
                    f"dt_safety: {dt_safety!r}; allowed: 0 < value <= {self.max_dt_safety:g}, the "
                    f"packing stability limit dt_stable / dt_critical for {dim}D grains with "
                    f"local_damping {self.local_damping:g}, restitution {self.law.restitution:g} "
                    f"and global_damping {self.global_damping:g} (above it the time integration "
                    "can gain energy without any error; docs/tradeoffs.md, 'Safe envelope')"
                )
            dt = dt_safety * self.dt_critical
        if not (np.isfinite(dt) and dt > 0):
            raise ValueError(f"dt: {dt!r}; allowed: a finite value > 0")
        if dt > self.dt_stable * (1 + 1e-12):
            raise ValueError(
                f"dt: {dt:.6g} is above the packing stability limit dt_stable = {self.dt_stable:.6g} "
                f"({self.dt_stable / self.dt_critical:.3g} x the critical time step "
                f"{self.dt_critical:.6g} of a single contact; dt is {dt / self.dt_critical:.3g} x); "
                f"allowed: dt <= dt_stable (or dt_safety <= {self.max_dt_safety:g})"
            )
        self.dt = float(dt)
        self._rot = np.zeros((state.n, dim, dim))
        # the velocity gradient of the last step taken (the affine relative motion of contacts)
        self._L_last = np.zeros((dim, dim))
        self._F = np.eye(dim)  # work space of the step's affine map and rotation
        self._R = np.eye(dim)
        rdim = 1 if dim == 2 else 3
        self.force = np.zeros((state.n, dim))
        self.torque = np.zeros((state.n, rdim))
        nw = len(self.walls)
        self._whist = [self._wall_hist(nw), self._wall_hist(nw)]
        self._wout = None
        self._alloc_wall_out(nw)
        self._pairs = None
        self._hist = None
        self._rebuild(first=True)
        self._forces_valid = False
        self._forces_viscous = True
        # False until forces have been evaluated for this configuration or a later step: the
        # buffers read by contacts(fresh=False) are then empty (after __init__ and restore)
        self._forces_evaluated = False

    def _select_kernels(self):
        par = self.state.n >= self.parallel_threshold
        self._k_forces = _s.forces_threaded if par else _s.forces
        self._k_step = _s.step_once_threaded if par else _s.step_once
        self._k_rot = _s._rot2 if self.state.dim == 2 else _s._rot3

    def _update_mass(self):
        self._invalidate_records()
        b, st = self.bank, self.state
        t = st.template
        s = st.scale
        dim = st.dim
        self.mass = st.density * b.volume[t] * s**dim
        self.radius = b.radius[t] * s
        self._rdisc = b.disc_radius[t] * s  # the lean disc/sphere path's contact radius
        if dim == 2:
            self.inertia = st.density * b.inertia[t, 0, 0] * s**4
            self.inertia_inv = 1.0 / self.inertia
            self._inertia_min = self.inertia
        else:
            self.inertia = st.density[:, None, None] * b.inertia[t] * (s**5)[:, None, None]
            self.inertia_inv = np.ascontiguousarray(b.inertia_inv[t] / (st.density * s**5)[:, None, None])
            self._inertia_min = np.linalg.eigvalsh(self.inertia)[:, 0] if st.n else np.ones(0)

    def critical_timestep(self) -> float:
        """Single-contact critical step (see :func:`rve.engine.integrate.critical_timestep`), with the
        stiffness of :meth:`contact_stiffness`."""
        if self.state.n == 0:
            return np.inf
        return critical_timestep(self.mass, self._inertia_min, self.radius, self.contact_stiffness())

    def stable_timestep(self, dt_critical=None) -> float:
        """Packing stability limit (see :func:`rve.engine.integrate.stable_timestep`): the densest
        packing's contacts per grain, the integrator's local and global damping and the normal
        dashpot of the contact law. ``dt_critical``: the single-contact step if already known."""
        if self.state.n == 0:
            return np.inf
        dtc = self.critical_timestep() if dt_critical is None else dt_critical
        return stable_timestep(
            dtc,
            self.state.dim,
            local_damping=self.local_damping,
            damping_ratio=self.damping_ratio,
            global_damping=self.global_damping,
        )

    @property
    def damping_ratio(self) -> float:
        """The normal dashpot's damping ratio: the law's for its restitution in this dimension
        and for these grains (ContactLaw.damping_ratio_for)."""
        return self.law.damping_ratio_for(self.state.dim, self.uses_levelsets)

    def contact_stiffness(self) -> np.ndarray:
        """Per-grain contact stiffness for the time-step limits.

        The contact stiffness is that of the law at an overlap of ``overlap_ref`` x radius
        (linear law: k_n; volumetric: k_n times the contact chord/area there; node law: k_n
        times the number of nodes that overlap can touch, from both sides; Hertz: 2 E* a and
        8 G* a), the larger of the normal and tangential ones, and the walls' where they are
        stiffer.
        """
        st, b = self.state, self.bank
        dim = st.dim
        r = self.radius
        kn = np.maximum(st.kn, st.kt)
        delta = self.overlap_ref * r
        if self.law.law == "linear":
            k = kn
        elif self.law.law == "volumetric":
            # two equal spheres/discs of radius r at overlap delta: chord 2 sqrt(r delta), area pi r delta
            reff = 0.5 * r
            k = kn * (2.0 * np.sqrt(2 * reff * delta) if dim == 2 else np.pi * 2 * reff * delta)
        elif self.law.law == "hertz":
            # equal grains: E* = k_n / 2, G* = k_t / 2, R* = r / 2, a = sqrt(R* delta)
            k = np.maximum(st.kn, 4.0 * st.kt) * np.sqrt(0.5 * r * delta)
        else:
            chord = 2.0 * np.sqrt(r * delta) if dim == 2 else np.pi * r * delta
            meas = (
                b.node_weight_flat.mean() * (st.scale if dim == 2 else st.scale**2)
                if b.node_weight_flat.size
                else r
            )
            k = kn * 2.0 * np.maximum(1.0, chord / meas)
        # walls may be stiffer than the grains
        for w in self.walls:
            if w.kn is not None:
                k = np.maximum(k, k * max(1.0, w.kn / float(np.min(st.kn))))
        return k

    def _rotations(self):
        self._k_rot(self.state.orient, self._rot)

    def compute_forces(self, viscous: bool = True):
        """Contact forces and moments for the current configuration (does not advance time).

        The tangential springs take the relative motion of the last step (its velocities and
        velocity gradient, ``L_last``). viscous=False leaves the normal dashpot out: the
        quasi-static forces of the state reached, which the cell's stress, tangent and
        indicators are made of (``contacts()``, ``branch_force_sum()``)."""
        if self._needs_rebuild():
            self._rebuild()
        while True:
            g, b, pr, cell, kb, out, w, wout, csr, (old, new), (wold, wnew) = self._records(viscous)
            status = self._k_forces(g, b, pr, cell, kb, old, new, out, w, wold, wnew, wout, csr)
            if not self._grow_for(status):
                break
        self._check_overlap()
        self._forces_valid = True
        self._forces_evaluated = True
        self._forces_viscous = bool(viscous)

    def _check_overlap(self):
        """Raise OverlapError if an overlap exceeds max_overlap x the smaller bounding radius
        (the criterion of the compiled step, rve.engine.step.overlap_exceeded)."""
        out = self._pout
        if out["dmax"].size:
            pi, pj, _ = self._pairs
            rmin = np.minimum(self.radius[pi], self.radius[pj])
            over = out["dmax"] > self.max_overlap * rmin
            if np.any(over):
                rel = np.where(over, out["dmax"] / rmin, 0.0)
                k = int(np.argmax(rel))
                raise OverlapError(
                    f"overlap {out['dmax'][k]:.4g} between grains {pi[k]} and {pj[k]} is {rel[k]:.3g} of the "
                    f"smaller bounding radius, above max_overlap={self.max_overlap}; allowed: overlaps below "
                    "that bound (lower the load or the time step, raise the stiffness, or raise max_overlap)"
                )

    def _grow_for(self, status) -> bool:
        """Grow the history buffer an OVERFLOW_* status names; False for any other status."""
        if status == _s.OVERFLOW_PAIRS:
            self._grow_pair_capacity()
        elif status == _s.OVERFLOW_WALLS:
            self._grow_wall_capacity()
        else:
            return False
        return True

    # ------------------------------------------------------------------ stepping
    def step(self, n: int = 1, L=None):
        """Advance n time steps under the velocity gradient ``L`` of the periodic cell.

        L: (dim, dim), the cell's affine motion over these steps; None keeps the one given last
        (the engine's own state: in snapshots, ``state_arrays`` and files, read back as
        :attr:`velocity_gradient`). ``step(0, L=...)`` sets it without stepping (what the next
        force evaluation and a snapshot see).

        Small systems without walls (serial kernels) take the fused path: whole chunks of steps
        in one compiled call (no Python per step), leaving it only to rebuild the neighbour list,
        to grow the contact buffers or to report an overlap."""
        if L is not None:
            self._set_velocity_gradient(L)
        n = int(n)
        if n > 0 and self._use_lean():
            self._step_lean(n)
            return
        if self.fused and not self.walls and self.state.n < self.parallel_threshold and n > 0:
            self._step_fused(n)
            return
        moving = self._own_cell_arrays()
        for _ in range(n):
            if self._needs_rebuild():
                self._rebuild()
            while True:
                g, b, pr, cell, kb, out, w, wout, csr, (old, new), (wold, wnew) = self._records()
                status = self._k_step(
                    g, b, pr, cell, kb, old, new, out, w, wold, wnew, wout, csr, self.max_overlap, moving
                )
                if not self._grow_for(status):
                    break
            self._forces_evaluated = True
            self._forces_viscous = True
            if status == _s.STATUS_OVERLAP:
                self._check_overlap()  # raises OverlapError with the details
            # the buffers just written become the history of the next step
            self._swap_histories()
            self._move_walls()
            self.time += self.dt
            self.step_count += 1
            self._forces_valid = False

    @property
    def velocity_gradient(self) -> np.ndarray:
        """The velocity gradient (dim, dim) the steps apply (a copy): the last ``step(L=...)``,
        or what the compiled servo (:meth:`step_servo`) set last. ``cell.L`` holds it; writing
        ``cell.L`` directly still works for one release but is superseded by ``step(n, L=...)``."""
        return np.array(self.cell.L, dtype=np.float64)

    def _set_velocity_gradient(self, L):
        dim = self.state.dim
        L = np.array(L, dtype=np.float64)
        if L.shape != (dim, dim):
            raise ValueError(f"L: shape {L.shape}; allowed: ({dim}, {dim}), the velocity gradient")
        self.cell.L = L

    def _own_cell_arrays(self) -> bool:
        """Give the cell its own contiguous h (the kernels update it in place; a caller's
        reference to the old one is left as it was) and L; return whether the cell moves."""
        self.cell.h = np.ascontiguousarray(self.cell.h, dtype=np.float64).copy()
        self.cell.L = np.ascontiguousarray(self.cell.L, dtype=np.float64)
        return bool(np.any(self.cell.L))

    def _use_lean(self) -> bool:
        """The lean disc/sphere chunks (rve.engine.lean): fused, no walls, no level-set grains,
        and serial kernels (below parallel_threshold, or one numba thread anyway)."""
        return (
            self.fused
            and not self.walls
            and not self.uses_levelsets
            and (self.state.n < self.parallel_threshold or nb.get_num_threads() == 1)
        )

    def _step_lean(self, n: int):
        """n steps in lean chunks: the history _hist[0] updated in place (no swap)."""
        moving = self._own_cell_arrays()
        remaining = n
        while remaining > 0:
            g, b, pr, cell, kb, out, w, wout, csr, (A, B), (wA, wB) = self._records(csr=False)
            ref = BuildRef(self._build_pos, self._build_hinv, self.skin, self._cutoff, self.max_overlap)
            done, status = _lean.chunk_lean(
                remaining, g, pr, cell, kb, self._rdisc, A, out, ref, moving, self.sphere_orientation
            )
            self.time += done * self.dt
            self.step_count += done
            remaining -= done
            self._forces_valid = False
            self._forces_viscous = True
            if status == _s.STATUS_REBUILD:
                self._rebuild()
            elif status == _s.STATUS_OVERLAP:
                self.compute_forces()  # raises OverlapError with the details

    def can_servo_compiled(self) -> bool:
        """Whether :meth:`step_servo` can run (the lean path: discs/spheres, no walls)."""
        return self._use_lean()

    def step_servo(self, n: int, servo) -> tuple[int, int]:
        """Up to n steps with the cell's stress servo in the compiled loop
        (:mod:`rve.engine.servo`; ``servo`` a :class:`rve.engine.servo.Servo`, its strain updated
        in place). Returns (steps done, status): fewer than n when the next step needs a
        neighbour-list rebuild (``Cell._servo_steps`` takes that step in Python) or when a velocity
        gradient would turn the cell inside out (STATUS_SERVO_CHECK). The stress of the first step
        is the last evaluation's: the caller makes sure there is one (``_ensure_forces(False)``,
        as ``Cell.stress_tensor(fresh=False)`` does)."""
        self.cell.h = np.ascontiguousarray(self.cell.h, dtype=np.float64).copy()
        self.cell.L = np.array(self.cell.L, dtype=np.float64)
        g, b, pr, cell, kb, out, w, wout, csr, (A, B), (wA, wB) = self._records(csr=False)
        ref = BuildRef(self._build_pos, self._build_hinv, self.skin, self._cutoff, self.max_overlap)
        done, status = _servo.chunk_servo(
            int(n), g, pr, cell, kb, self._rdisc, A, out, ref, servo, self.sphere_orientation
        )
        for _ in range(done):  # as many additions as ``step`` makes, one per step
            self.time += self.dt
        self.step_count += done
        if done:
            self._forces_valid = False
            self._forces_viscous = True
        if status == _s.STATUS_OVERLAP:
            self.compute_forces()  # raises OverlapError with the details
        return done, status

    def _step_fused(self, n: int):
        # Left as it was (issue 14): neither these chunks nor the lean ones mark their outputs as
        # the last evaluation (_forces_evaluated), so a reader after a rebuild gets a fresh
        # quasi-static evaluation. Marking them changes servo trajectories (not at round-off:
        # the servo then reads the last step's forces after a rebuild) and moved seeded tests off
        # their thresholds (tests/examples/test_clones_vs_parents.py, tests/rve/test_cell.py's
        # rigid rotation).
        moving = self._own_cell_arrays()
        remaining = n
        while remaining > 0:
            # no _needs_rebuild() here: the chunk checks before every step, its own first included
            g, b, pr, cell, kb, out, w, wout, csr, (A, B), (wA, wB) = self._records()
            ref = BuildRef(self._build_pos, self._build_hinv, self.skin, self._cutoff, self.max_overlap)
            done, status = _s.chunk(
                remaining, g, b, pr, cell, kb, A, B, out, w, wA, wB, wout, csr, ref, moving
            )
            if done % 2 == 1:
                self._swap_histories()
            self.time += done * self.dt
            self.step_count += done
            remaining -= done
            self._forces_valid = False
            self._forces_viscous = True
            if status == _s.STATUS_REBUILD:
                self._rebuild()
            elif status == _s.STATUS_OVERLAP:
                self.compute_forces()  # raises OverlapError with the details
            else:
                self._grow_for(status)

    def wall_forces(self) -> np.ndarray:
        """Force (nw, dim) the grains exert on each wall (after the last force evaluation)."""
        if not self.walls:
            return np.zeros((0, self.state.dim))
        return -self._wout["f"].sum(axis=0)

    def _move_walls(self):
        if not self.walls:
            return
        wf = self.wall_forces()
        for k, w in enumerate(self.walls):
            if w.target_force is not None:
                # grains push the wall along -normal; the servo moves it to balance the target
                push = -float(wf[k] @ w.normal)
                w.velocity = w.gain * (w.target_force - push) * w.normal
            w.point = w.point + w.velocity * self.dt
