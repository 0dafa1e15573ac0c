"""Simulation's buffers: the neighbour list and its rebuild, the history and output buffers, the
records the kernels take (a mixin of :class:`rve.engine.simulation.Simulation`).

A rebuild wraps positions into the cell, builds the Verlet list in one compiled pass and carries
the current history and the last evaluation's outputs to the new list (:mod:`rve.engine.rebuild`);
the grain -> pair incidence of the general kernels' gather is built when one needs it.
"""

from __future__ import annotations

import numpy as np

from . import rebuild as _rb
from .neighbors import build_verlet, grain_pair_csr
from .records import Bank, CellRec, Csr, Grains, History, Knobs, PairOut, Pairs, WallOut, WallSet

# the per-dimension fields of the Grains record that a dimension does not use
_EMPTY1 = np.zeros(0)
_EMPTY3 = np.zeros((0, 3, 3))
_NO_WALLS = WallSet(
    np.zeros((0, 3)), np.zeros((0, 3)), np.zeros((0, 3)), np.zeros(0), np.zeros(0), np.zeros(0)
)
# what the lean kernels get for the grain -> pair incidence they do not read
_NO_CSR = Csr(np.zeros(1, np.int64), np.zeros(0, np.int64), np.zeros(0, np.int8))


class BuffersMixin:
    """The neighbour list, the buffers and the kernels' records of a Simulation."""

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
        P0 = self._pairs[0].shape[0] if self._pairs is not None else 8 * st.n
        pi, pj, ps = build_verlet(
            st.pos, self.radius, cell.h, cell.periodic, self.skin, capacity=P0 + P0 // 8 + 16
        )
        P = pi.shape[0]
        hists, out = self._alloc_pair_buffers(P)
        if not first and self._pairs is not None and self._pairs[0].shape[0]:
            # the current history and the last evaluation's outputs follow their pairs (the old
            # list's shifts seen after this wrap: S' = S + W_j - W_i; rve.engine.rebuild)
            opi, opj, ops = self._pairs
            _rb.remap(
                opi,
                opj,
                ops,
                W,
                pi,
                pj,
                ps,
                History(**self._hist[0]),
                History(**hists[0]),
                PairOut(**self._pout),
                PairOut(**out),
                np.ascontiguousarray(cell.h, dtype=np.float64),
                st.n,
            )
        self._pairs = (pi, pj, ps)
        self._hist = hists
        self._pout = out
        self._invalidate_records()
        # the carried outputs are not taken as the last evaluation: a reader after a rebuild gets a
        # fresh quasi-static evaluation, as before (Simulation._step_fused)
        self._forces_evaluated = False
        self._csr_cache = None  # the grain -> pair incidence, built when a general kernel needs it
        self._set_build_reference()
        self.n_rebuilds = getattr(self, "n_rebuilds", -1) + 1

    def _set_build_reference(self):
        self._build_pos = self.state.pos.copy()
        self._build_h = self.cell.h.copy()
        self._build_hinv = np.linalg.inv(self._build_h)
        self._build_h_static = True
        self._cutoff = 2.0 * float(np.max(self.radius)) + self.skin if self.state.n else self.skin

    @property
    def _csr(self):
        """(offsets, pair, side): grain -> pair incidence of the Verlet list (the general kernels'
        gather), built on first use after a rebuild (the lean path does not read it)."""
        if self._csr_cache is None:
            self._csr_cache = grain_pair_csr(self._pairs[0], self._pairs[1], self.state.n)
        return self._csr_cache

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

    def _records(self, viscous=True, csr=True):
        """(grains, bank, pairs, cell, knobs, pair out, walls, wall out, csr, pair histories, wall
        histories) for the kernels. The records of arrays that only change at a rebuild, a
        restore or a buffer growth are kept until then (``_invalidate_records``); the histories
        in the order of ``_hist`` / ``_whist`` (``_swap_histories`` reverses both). csr=False: an
        empty grain -> pair incidence (the lean kernels do not read it; not built for them)."""
        if self._rec is None:
            self._rec = (
                self._grains(),
                self._bank(),
                Pairs(*self._pairs),
                PairOut(**self._pout),
                WallOut(**self._wout),
            )
            self._csr_rec = None
            self._hrec = [History(**h) for h in self._hist]
            self._whrec = [History(**h) for h in self._whist]
        g, b, pr, out, wout = self._rec
        if csr:
            if self._csr_rec is None:
                self._csr_rec = Csr(*self._csr)
            csr = self._csr_rec
        else:
            csr = _NO_CSR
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
