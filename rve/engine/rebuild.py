"""The neighbour-list rebuild's compiled parts (issue 14, P1): the shear history and the last
force evaluation's per-pair outputs carried from the old Verlet list to the new one.

A rebuild wraps the positions into the cell (integer wraps W per grain), builds the new list
(:func:`rve.engine.neighbors.build_verlet`) and then finds, for every new pair (i, j, S), the old
pair (i, j, S') that is the same pair of grains seen after the wrap, S' = S_old + W_j - W_i. The
old list comes grouped by i (``build_verlet``'s order), so the search is a scan over grain i's
few old pairs: no keys, no sort, no Python per pair. What it carries is what the numpy key match
of ``Simulation._rebuild`` carried before (the current history buffer's counts, keys and forces),
and, new, the per-pair outputs (force, contact flag, normal, stiffnesses, ...), the contact
points moved with grain i's wrap (cp - h W_i). The Simulation does not read those yet: a reader
after a rebuild still gets a fresh evaluation (``_forces_evaluated`` is reset), because reading
the last step's forces there changes servo trajectories (docs/performance.md, "Tried and
reverted").
"""

from __future__ import annotations

import numba as nb
import numpy as np


@nb.njit(cache=True, nogil=True)
def remap(opi, opj, ops, W, pi, pj, ps, old_hist, new_hist, old_out, new_out, h, n_grains):
    """Carry history and outputs from the old list (opi, opj, ops) to the new one (pi, pj, ps);
    returns the number of old pairs in contact (out.nc > 0) that the new list does not hold
    (0 unless a grain moved by more than the skin in one step: then the outputs are incomplete)."""
    P_old = opi.shape[0]
    start = np.zeros(n_grains + 1, np.int64)
    for p in range(P_old):
        start[opi[p] + 1] += 1
    for g in range(n_grains):
        start[g + 1] += start[g]
    fill = start[:-1].copy()
    order = np.empty(P_old, np.int64)
    for p in range(P_old):
        order[fill[opi[p]]] = p
        fill[opi[p]] += 1
    cap = min(old_hist.key.shape[1], new_hist.key.shape[1])
    dim = old_out.f.shape[1]
    rdim = old_out.ti.shape[1]
    taken = np.zeros(P_old, np.bool_)
    for q in range(pi.shape[0]):
        i = pi[q]
        j = pj[q]
        for r in range(start[i], start[i + 1]):
            p = order[r]
            if opj[p] != j:
                continue
            if (
                ops[p, 0] + W[j, 0] - W[i, 0] != ps[q, 0]
                or ops[p, 1] + W[j, 1] - W[i, 1] != ps[q, 1]
                or ops[p, 2] + W[j, 2] - W[i, 2] != ps[q, 2]
            ):
                continue
            taken[p] = True
            new_hist.n[q] = old_hist.n[p]
            for c in range(cap):
                new_hist.key[q, c] = old_hist.key[p, c]
                for a in range(old_hist.ft.shape[2]):
                    new_hist.ft[q, c, a] = old_hist.ft[p, c, a]
            for a in range(dim):
                new_out.f[q, a] = old_out.f[p, a]
                new_out.nrm[q, a] = old_out.nrm[p, a]
                sh = 0.0
                for b in range(dim):
                    sh += h[a, b] * W[i, b]
                new_out.cp[q, a] = old_out.cp[p, a] - sh
            for a in range(rdim):
                new_out.ti[q, a] = old_out.ti[p, a]
                new_out.tj[q, a] = old_out.tj[p, a]
            new_out.kn[q] = old_out.kn[p]
            new_out.kt[q] = old_out.kt[p]
            new_out.nc[q] = old_out.nc[p]
            new_out.nsl[q] = old_out.nsl[p]
            new_out.en[q] = old_out.en[p]
            new_out.dmax[q] = old_out.dmax[p]
            new_out.nchk[q] = old_out.nchk[p]
            break
    lost = 0
    for p in range(P_old):
        if old_out.nc[p] > 0 and not taken[p]:
            lost += 1
    return lost
