"""The LS-DEM simulation: grains, neighbours, contact, integration, boundaries (thesis Appendix B).

``Simulation`` wires the kernels of :mod:`rve.engine.neighbors`, :mod:`rve.engine.step` (which
calls :mod:`rve.engine.pairs`, :mod:`rve.engine.walls` and :mod:`rve.engine.integrate`) together;
it holds no physics of its own.

One step (leapfrog):
  1. rebuild the Verlet list when grains or the cell have moved by more than half the skin
     (periodic positions are wrapped then, and the shear history follows its pairs);
  2. grain-pair and grain-wall contact forces (per-pair / per-grain buffers, race-free);
  3. per-grain sums over a fixed CSR (deterministic order), body forces, damping;
  4. integrate, move walls (prescribed or servo velocity), deform the cell (affine remap).

Units are the scene's (SI unless a scene chooses another consistent set).
"""

from __future__ import annotations

from dataclasses import fields

import numba as nb
import numpy as np

from . import files
from . import lean as _lean
from . import servo as _servo
from . import step as _s
from .integrate import critical_timestep, max_dt_safety, stable_timestep
from .laws import TABLE, ContactLaw
from .neighbors import build_verlet, grain_pair_csr, pair_keys
from .records import Bank, BuildRef, CellRec, Csr, Grains, History, Knobs, PairOut, Pairs, WallOut, WallSet
from .state import ContactSet, OverlapError, PeriodicCell, State

# the per-dimension fields of the Grains record that a dimension does not use
_EMPTY1 = np.zeros(0)
_EMPTY3 = np.zeros((0, 3, 3))
_NO_WALLS = WallSet(
    np.zeros((0, 3)), np.zeros((0, 3)), np.zeros((0, 3)), np.zeros(0), np.zeros(0), np.zeros(0)
)


def compact_history(h: dict) -> dict:
    """The contacts of a history buffer (n (S...), key (S..., cap), ft (S..., cap, dim)): slot
    (flat index of the slots with n > 0, int64), n (their counts, int32), key (int64) and ft
    (float64, (sum n, dim)) of their contacts in order. Copies."""
    n = h["n"].reshape(-1)
    slot = np.flatnonzero(n > 0)
    cnt = n[slot]
    cap = h["key"].shape[-1]
    key = h["key"].reshape(-1, cap)[slot]
    ft = h["ft"].reshape(-1, cap, h["ft"].shape[-1])[slot]
    take = np.arange(cap)[None, :] < cnt[:, None]
    return {
        "slot": slot.astype(np.int64),
        "n": cnt.astype(np.int32),
        "key": key[take].astype(np.int64),
        "ft": ft[take].astype(np.float64),
    }


def expand_history(c: dict, h: dict):
    """Write a compact history (compact_history) into a zeroed buffer h of a capacity at least
    its largest count."""
    cap = h["key"].shape[-1]
    n = h["n"].reshape(-1)
    key = h["key"].reshape(-1, cap)
    ft = h["ft"].reshape(-1, cap, h["ft"].shape[-1])
    slot = np.asarray(c["slot"], np.int64)
    cnt = np.asarray(c["n"], np.int64)
    if slot.size and cnt.max() > cap:
        raise ValueError(f"history: {cnt.max()} contacts in one slot, above the capacity {cap}")
    n[slot] = cnt
    take = np.arange(cap)[None, :] < cnt[:, None]
    rows = np.repeat(slot, cnt)
    cols = np.nonzero(take)[1]
    key[rows, cols] = c["key"]
    ft[rows, cols] = c["ft"]


class Simulation:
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

    # ------------------------------------------------------------------ setup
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

    def _wall_hist(self, nw):
        n, dim = self.state.n, self.state.dim
        cap = getattr(self, "wall_capacity", 1)
        return {
            "n": np.zeros((n, nw), np.int64),
            "key": np.zeros((n, nw, cap), np.int64),
            "ft": np.zeros((n, nw, cap, dim)),
        }

    def _alloc_wall_out(self, nw):
        self._invalidate_records()
        n, dim = self.state.n, self.state.dim
        rdim = 1 if dim == 2 else 3
        self._wout = {
            "f": np.zeros((n, nw, dim)),
            "t": np.zeros((n, nw, rdim)),
            "kn": np.zeros((n, nw)),
            "nc": np.zeros((n, nw), np.int64),
            "nsl": np.zeros((n, nw), np.int64),
            "en": np.zeros((n, nw)),
        }

    def _alloc_pair_buffers(self, P):
        dim = self.state.dim
        rdim = 1 if dim == 2 else 3
        cap = self.pair_capacity

        def hist():
            return {
                "n": np.zeros(P, np.int64),
                "key": np.zeros((P, cap), np.int64),
                "ft": np.zeros((P, cap, dim)),
            }

        out = {
            "f": np.zeros((P, dim)),
            "ti": np.zeros((P, rdim)),
            "tj": np.zeros((P, rdim)),
            "cp": np.zeros((P, dim)),
            "nrm": np.zeros((P, dim)),
            "kn": np.zeros(P),
            "kt": np.zeros(P),
            "nc": np.zeros(P, np.int64),
            "nsl": np.zeros(P, np.int64),
            "en": np.zeros(P),
            "dmax": np.zeros(P),
            "nchk": np.zeros(P, np.int64),
        }
        return [hist(), hist()], out

    def _wrap(self):
        """Wrap positions into the cell along periodic axes; return the integer wraps W (n, 3)."""
        st, cell = self.state, self.cell
        dim = st.dim
        W = np.zeros((st.n, 3), np.int64)
        if not any(cell.periodic) or st.n == 0:
            return W
        s = st.pos @ np.linalg.inv(cell.h).T
        for a in range(dim):
            if cell.periodic[a]:
                W[:, a] = np.floor(s[:, a]).astype(np.int64)
        if np.any(W):
            st.pos[:] -= W[:, :dim] @ cell.h.T
        return W

    def _rebuild(self, first=False):
        st, cell = self.state, self.cell
        W = self._wrap()
        pi, pj, ps = build_verlet(st.pos, self.radius, cell.h, cell.periodic, self.skin)
        P = pi.shape[0]
        hists, out = self._alloc_pair_buffers(P)
        if not first and self._pairs is not None and self._pairs[0].shape[0]:
            opi, opj, ops = self._pairs
            cur = self._hist[0]
            # the old list's shifts seen after this wrap: S' = S + W_j - W_i
            ops2 = (ops.astype(np.int64) + W[opj] - W[opi]).astype(np.int8)
            okeys = pair_keys(opi, opj, ops2, st.n)
            nkeys = pair_keys(pi, pj, ps, st.n)
            order = np.argsort(okeys, kind="stable")
            pos_ = np.searchsorted(okeys[order], nkeys)
            pos_ = np.minimum(pos_, max(len(okeys) - 1, 0))
            hit = okeys[order][pos_] == nkeys if len(okeys) else np.zeros(P, bool)
            src = order[pos_[hit]]
            cap = min(cur["key"].shape[1], self.pair_capacity)
            hists[0]["n"][hit] = cur["n"][src]
            hists[0]["key"][hit, :cap] = cur["key"][src, :cap]
            hists[0]["ft"][hit, :cap] = cur["ft"][src, :cap]
        self._pairs = (pi, pj, ps)
        self._hist = hists
        self._pout = out
        self._invalidate_records()
        self._forces_evaluated = False  # the new buffers hold no evaluation yet
        self._csr = grain_pair_csr(pi, pj, st.n)
        self._set_build_reference()
        self.n_rebuilds = getattr(self, "n_rebuilds", -1) + 1

    def _set_build_reference(self):
        self._build_pos = self.state.pos.copy()
        self._build_h = self.cell.h.copy()
        self._build_hinv = np.linalg.inv(self._build_h)
        self._build_h_static = True
        self._cutoff = 2.0 * float(np.max(self.radius)) + self.skin if self.state.n else self.skin

    def _needs_rebuild(self) -> bool:
        st = self.state
        if st.n == 0:
            return False
        if self._build_h_static and not np.any(self.cell.L):
            if np.array_equal(self.cell.h, self._build_h):
                disp = st.pos - self._build_pos
                return 2.0 * float(np.sqrt(np.max(np.einsum("ij,ij->i", disp, disp)))) > self.skin
        F = self.cell.h @ self._build_hinv
        disp = st.pos - self._build_pos @ F.T
        dmax = float(np.sqrt(np.max(np.einsum("ij,ij->i", disp, disp))))
        # Frobenius norm bounds the spectral norm of F - I
        return 2.0 * dmax + float(np.sqrt(np.sum((F - np.eye(st.dim)) ** 2))) * self._cutoff > self.skin

    # ------------------------------------------------------------------ forces
    def _rotations(self):
        self._k_rot(self.state.orient, self._rot)

    # ------------------------------------------------------------------ records for the kernels
    def _grains(self) -> Grains:
        st, dim = self.state, self.state.dim
        izz = self.inertia if dim == 2 else _EMPTY1
        inv = self.inertia_inv if dim == 3 else _EMPTY3
        return Grains(
            st.pos,
            st.vel,
            st.orient,
            st.omega,
            st.angmom,
            self._rot,
            st.template,
            st.scale,
            self.mass,
            izz,
            inv,
            st.kn,
            st.kt,
            st.mu,
            st.dof_free,
            self.radius,
            self.force,
            self.torque,
        )

    def _bank(self) -> Bank:
        b = self.bank
        return Bank(
            b.is_disc,
            b.disc_radius,
            b.radius,
            b.phi_flat,
            b.phi_offset,
            b.phi_shape,
            b.phi_origin,
            b.phi_spacing,
            b.node_flat,
            b.node_weight_flat,
            b.node_offset,
            b.node_count,
        )

    def _knobs(self, viscous=True) -> Knobs:
        zeta = self.damping_ratio if viscous else 0.0
        return Knobs(
            self.law.code,
            zeta,
            self.dt,
            self.local_damping,
            self.global_damping,
            self.gravity,
            self.rot_iterations,
        )

    def _walls_rec(self) -> WallSet:
        st, dim, nw = self.state, self.state.dim, len(self.walls)
        if not nw:
            return _NO_WALLS
        wpt = np.array([w.point for w in self.walls])
        wnrm = np.array([w.normal for w in self.walls])
        wvel = np.array([w.velocity for w in self.walls])
        if dim == 2:
            wnrm = np.hstack([wnrm, np.zeros((nw, 1))])
            wvel = np.hstack([wvel, np.zeros((nw, 1))])
        wkn = np.array([w.kn if w.kn is not None else float(np.max(st.kn)) for w in self.walls])
        wkt = np.array([w.kt if w.kt is not None else float(np.max(st.kt)) for w in self.walls])
        wmu = np.array([w.mu for w in self.walls])
        return WallSet(wpt, wnrm, wvel, wkn, wkt, wmu)

    def _records(self, viscous=True):
        """(grains, bank, pairs, cell, knobs, pair out, walls, wall out, csr, pair histories, wall
        histories) for the kernels. The records of arrays that only change at a rebuild, a
        restore or a buffer growth are kept until then (``_invalidate_records``); the histories
        in the order of ``_hist`` / ``_whist`` (``_swap_histories`` reverses both)."""
        if self._rec is None:
            self._rec = (
                self._grains(),
                self._bank(),
                Pairs(*self._pairs),
                PairOut(**self._pout),
                WallOut(**self._wout),
                Csr(*self._csr),
            )
            self._hrec = [History(**h) for h in self._hist]
            self._whrec = [History(**h) for h in self._whist]
        g, b, pr, out, wout, csr = self._rec
        cell = CellRec(self.cell.h, self.cell.L, self._L_last, self._F, self._R)
        return (
            g,
            b,
            pr,
            cell,
            self._knobs(viscous),
            out,
            self._walls_rec(),
            wout,
            csr,
            self._hrec,
            self._whrec,
        )

    def _invalidate_records(self):
        self._rec = None

    def _swap_histories(self):
        """The history buffers just written become the ones the next evaluation reads."""
        self._hist.reverse()
        self._whist.reverse()
        if self._rec is not None:
            self._hrec.reverse()
            self._whrec.reverse()

    # ------------------------------------------------------------------ forces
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

    def _grow_pair_capacity(self):
        self._invalidate_records()
        self.pair_capacity *= 2
        for h in self._hist:
            P, cap = h["key"].shape
            key = np.zeros((P, self.pair_capacity), np.int64)
            ft = np.zeros((P, self.pair_capacity, h["ft"].shape[2]))
            key[:, :cap] = h["key"]
            ft[:, :cap] = h["ft"]
            h["key"], h["ft"] = key, ft

    def _grow_wall_capacity(self):
        self._invalidate_records()
        self.wall_capacity *= 2
        for h in self._whist:
            n, nw, cap = h["key"].shape
            key = np.zeros((n, nw, self.wall_capacity), np.int64)
            ft = np.zeros((n, nw, self.wall_capacity, h["ft"].shape[3]))
            key[:, :, :cap] = h["key"]
            ft[:, :, :cap] = h["ft"]
            h["key"], h["ft"] = key, ft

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
            g, b, pr, cell, kb, out, w, wout, csr, (A, B), (wA, wB) = self._records()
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
        in place). Returns (steps done, status): fewer than n when the next step needs Python
        (a rebuild, a velocity gradient to check: ``Cell._servo_steps`` takes it). The stress of
        the first step is the last evaluation's: the caller makes sure there is one
        (``_ensure_forces(False)``, as ``Cell.stress_tensor(fresh=False)`` does)."""
        self.cell.h = np.ascontiguousarray(self.cell.h, dtype=np.float64).copy()
        self.cell.L = np.array(self.cell.L, dtype=np.float64)
        g, b, pr, cell, kb, out, w, wout, csr, (A, B), (wA, wB) = self._records()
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

    # ------------------------------------------------------------------ angular momentum (3D)
    def set_angular_velocity(self, omega):
        """Set omega (n, 3) (3D) or (n, 1) (2D), and the angular momentum consistent with it."""
        st = self.state
        st.omega[:] = omega
        if st.dim == 3:
            self._rotations()
            Iw = np.einsum("nij,njk,nlk->nil", self._rot, self.inertia, self._rot)
            st.angmom[:] = np.einsum("nij,nj->ni", Iw, st.omega)

    # ------------------------------------------------------------------ observables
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

    # ------------------------------------------------------------------ snapshots and files
    def snapshot(self) -> dict:
        """Everything that defines the future of the run, copied (cheap: arrays only).

        The shear history is the current buffer's contacts only (issue 14, P6): for each pair /
        grain-wall slot with node contacts, their keys and forces (``compact_history``); the
        other buffer of the double buffer is scratch that the next evaluation overwrites."""
        snap = {
            "state": self.state.copy(),
            "time": self.time,
            "step_count": self.step_count,
            "h": self.cell.h.copy(),
            "L": self.cell.L.copy(),
            "L_last": self._L_last.copy(),
            "dt": self.dt,
            "pairs": tuple(a.copy() for a in self._pairs),
            "hist": compact_history(self._hist[0]),
            "whist": compact_history(self._whist[0]),
            "build_pos": self._build_pos.copy(),
            "build_h": self._build_h.copy(),
            "walls": [(w.point.copy(), w.velocity.copy(), w.target_force) for w in self.walls],
            "pair_capacity": self.pair_capacity,
            "wall_capacity": self.wall_capacity,
        }
        return snap

    def restore(self, snap: dict):
        st = snap["state"]
        for f in fields(State):
            getattr(self.state, f.name)[...] = getattr(st, f.name)
        self.time = snap["time"]
        self.step_count = snap["step_count"]
        self.cell.h = snap["h"].copy()
        self.cell.L = snap["L"].copy()
        self._L_last[...] = snap["L_last"]
        self.dt = snap["dt"]
        self.pair_capacity = snap["pair_capacity"]
        self.wall_capacity = snap["wall_capacity"]
        self._pairs = tuple(a.copy() for a in snap["pairs"])
        self._hist, self._pout = self._alloc_pair_buffers(self._pairs[0].shape[0])
        self._whist = [self._wall_hist(len(self.walls)), self._wall_hist(len(self.walls))]
        expand_history(snap["hist"], self._hist[0])
        expand_history(snap["whist"], self._whist[0])
        self._csr = grain_pair_csr(self._pairs[0], self._pairs[1], self.state.n)
        self._invalidate_records()
        self._update_mass()
        self._set_build_reference()
        self._build_pos = snap["build_pos"].copy()
        self._build_h = snap["build_h"].copy()
        self._build_hinv = np.linalg.inv(self._build_h)
        for w, (p, v, tf) in zip(self.walls, snap["walls"]):
            w.point, w.velocity, w.target_force = p.copy(), v.copy(), tf
        self._update_mass()
        self._forces_valid = False
        self._forces_evaluated = False

    def state_arrays(self) -> dict:
        """The snapshot as a flat dict of numpy arrays (for checkpoints of many cells)."""
        snap = self.snapshot()
        arrays = {f"state.{f.name}": getattr(snap["state"], f.name) for f in fields(State)}
        for k in ("h", "L", "L_last", "build_pos", "build_h"):
            arrays[k] = snap[k]
        for n, a in zip(("pi", "pj", "ps"), snap["pairs"]):
            arrays[f"pairs.{n}"] = a
        for name in ("hist", "whist"):
            for k, v in snap[name].items():
                arrays[f"{name}.{k}"] = v
        arrays["scalars"] = np.array(
            [snap["time"], snap["step_count"], snap["dt"], snap["pair_capacity"], snap["wall_capacity"]],
            dtype=np.float64,
        )
        walls = snap["walls"]
        dim = self.state.dim
        arrays["walls.point"] = np.array([w[0] for w in walls]).reshape(len(walls), dim)
        arrays["walls.velocity"] = np.array([w[1] for w in walls]).reshape(len(walls), dim)
        arrays["walls.target"] = np.array([np.nan if w[2] is None else w[2] for w in walls], dtype=np.float64)
        return arrays

    def load_state_arrays(self, data: dict):
        """Inverse of :meth:`state_arrays` (same grains and walls). Also reads the arrays of
        files from before issue 14, which held both history buffers in full (hist0.*, hist1.*:
        the first is the current one)."""
        sc = np.asarray(data["scalars"])

        def hist(name):
            if f"{name}.slot" in data:
                return {k: np.array(data[f"{name}.{k}"]) for k in ("slot", "n", "key", "ft")}
            return compact_history({k: np.array(data[f"{name}0.{k}"]) for k in ("n", "key", "ft")})

        snap = {
            "state": State(**{f.name: np.array(data[f"state.{f.name}"]) for f in fields(State)}),
            "time": float(sc[0]),
            "step_count": int(sc[1]),
            "dt": float(sc[2]),
            "pair_capacity": int(sc[3]),
            "wall_capacity": int(sc[4]),
            "h": np.array(data["h"]),
            "L": np.array(data["L"]),
            # files from before issue 12 have no L_last: their force evaluations used L
            "L_last": np.array(data["L_last"] if "L_last" in data else data["L"]),
            "pairs": (np.array(data["pairs.pi"]), np.array(data["pairs.pj"]), np.array(data["pairs.ps"])),
            "hist": hist("hist"),
            "whist": hist("whist"),
            "build_pos": np.array(data["build_pos"]),
            "build_h": np.array(data["build_h"]),
            "walls": [
                (np.array(p), np.array(v), None if not np.isfinite(t) else float(t))
                for p, v, t in zip(data["walls.point"], data["walls.velocity"], data["walls.target"])
            ],
        }
        self.restore(snap)

    def save(self, path):
        """Write the whole simulation (bank, state, history, knobs) to one .npz, atomically."""
        files.save(self, path)

    @classmethod
    def load(cls, path) -> Simulation:
        """A simulation saved by :meth:`save`."""
        return files.load(cls, path)
