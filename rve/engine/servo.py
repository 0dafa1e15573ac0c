"""The cell's stress servo inside the compiled loop of steps (issue 14, goal 2).

The servo law is :meth:`rve.cell.Cell._servo_steps`' (feed-forward plus ``servo_gain`` x
(target - stress) / modulus per servo time, capped), evaluated here with the same operations in
the same order, so that a compiled servo step is the Python one bit for bit:

1. the stress of the last force evaluation, -sum(branch (x) force) / det(h), the branch vectors
   of the current positions (``Cell.stress_tensor(fresh=False)``);
2. the servo rate of the stress-controlled components, the velocity gradient L = L0 + that rate;
3. one lean step (:mod:`rve.engine.lean`) under L, and the cell's strain += (L dt) in Voigt form.

The servo's model (the modulus estimate M and the feed-forward ff, from the contact tangent of
the last evaluation: ``Cell._servo_model``) is refreshed in the loop too, every ``every`` steps
(:func:`servo_model`, the same operations). The stress sum of step 1 runs inside the pair loop of
step 3 (:func:`rve.engine.lean.disc_pairs_3d`'s ``acc``): that loop reads the outputs of the last
evaluation before it overwrites them, and the evaluation takes the last step's velocity gradient
(``L_last``), not the one the servo sets. A chunk stops *before* a step that needs a neighbour-
list rebuild (STATUS_REBUILD: ``Cell._servo_steps`` takes that step in Python, as before) and at a
velocity gradient that would turn the cell inside out (``Cell._check_one_step``'s test:
STATUS_SERVO_CHECK, reported by Python).
"""

from __future__ import annotations

from collections import namedtuple

import numba as nb
import numpy as np

from .lean import OUT_ALL, OUT_FORCE, advance_lean, disc_pairs_2d, disc_pairs_3d, materials, plain_spheres
from .step import STATUS_DONE, STATUS_OVERLAP, STATUS_REBUILD, branch_stiffness_sum, must_rebuild

#: the chunk stopped at a step whose velocity gradient fails Cell._check_one_step's test (the step's
#: forces are evaluated, cell.L holds the gradient; Cell reports the error)
STATUS_SERVO_CHECK = 5

#: mask (nv,) bool: stress-controlled components; target (nv,); ff, M (nv,): the model, refreshed
#: in place; gain, tau, cap: scalars; L0 (dim, dim) the strain-controlled velocity gradient;
#: strain (nv,) updated in place; floor: the modulus floor (Cell._modulus_floor); rate_e (nv,) the
#: strain-controlled rates (the feed-forward's); s0: the increment's step index at the chunk's
#: start; every: steps between two refreshes of the model (at step indices that are multiples)
Servo = namedtuple(
    "Servo",
    ["mask", "target", "ff", "M", "gain", "tau", "cap", "L0", "strain", "floor", "rate_e", "s0", "every"],
)

_VA = np.array([[0, 1, 0, 0, 0, 0], [0, 1, 2, 1, 0, 0]], np.int64)  # Voigt pairs (rve.homogenize.VOIGT)
_VB = np.array([[0, 1, 1, 0, 0, 0], [0, 1, 2, 2, 2, 1]], np.int64)


@nb.njit(cache=True)
def servo_model(C, V, floor, mask, rate_e, M, ff):
    """Cell._servo_model from the stiffness sum C (Simulation.contact_stiffness_sum) and the
    volume V: the contact tangent D (rve.homogenize.tangent_from_sum), M = max(diag D, floor),
    ff on the stress-controlled components = -Dm^-1 D[mask, free] rate_e[free] with Dm the
    tangent's stress-controlled block, its diagonal raised to M. Writes M and ff."""
    dim = C.shape[0]
    nv = 3 if dim == 2 else 6
    va = _VA[dim - 2]
    vb = _VB[dim - 2]
    Cs = C / V
    D = np.empty((nv, nv))
    for a in range(nv):
        i = va[a]
        j = vb[a]
        for b in range(nv):
            k = va[b]
            m_ = vb[b]
            D[a, b] = 0.25 * (((Cs[i, j, k, m_] + Cs[j, i, k, m_]) + Cs[i, j, m_, k]) + Cs[j, i, m_, k])
    for a in range(nv):
        M[a] = D[a, a] if D[a, a] >= floor else floor
        ff[a] = 0.0
    idx = np.flatnonzero(mask)
    free = np.flatnonzero(~mask)
    m = idx.shape[0]
    if free.shape[0] == 0 or m == 0:
        return
    Dm = np.empty((m, m))
    rhs = np.zeros(m)
    for ii in range(m):
        a = idx[ii]
        for jj in range(m):
            b = idx[jj]
            Dm[ii, jj] = D[a, b] + (max(M[a] - D[a, a], 0.0) if ii == jj else 0.0)
        acc = 0.0
        for bb in range(free.shape[0]):
            acc += D[a, free[bb]] * rate_e[free[bb]]
        rhs[ii] = acc
    x = np.linalg.solve(Dm, rhs)
    for ii in range(m):
        ff[idx[ii]] = -x[ii]


@nb.njit(cache=True, nogil=True)
def _keeps_sense(L, dt):
    """Cell._check_one_step's test: the smallest eigenvalue of the symmetric part of I + L dt > 0."""
    dim = L.shape[0]
    F = np.eye(dim) + dt * L
    for i in range(dim):
        for j in range(dim):
            if not np.isfinite(F[i, j]):
                return False
    return np.linalg.eigvalsh(0.5 * (F + F.T))[0] > 0


@nb.njit(cache=True, nogil=True)
def chunk_servo(nsteps, g, pr, cell, kb, rdisc, hist, out, ref, sv, orientation):
    """Up to nsteps servo-controlled lean steps. Returns (steps done, status)."""
    mat = materials(g, pr, kb)
    dim = g.pos.shape[1]
    nv = 3 if dim == 2 else 6
    va = _VA[dim - 2]
    vb = _VB[dim - 2]
    L = cell.L
    dt = kb.dt
    every = sv.every
    spheres = plain_spheres(g, kb)
    acc = np.zeros((dim, dim))
    for k in range(nsteps):
        if must_rebuild(g.pos, ref.pos, cell.h, ref.hinv, ref.skin, ref.cutoff):
            return k, STATUS_REBUILD
        if (sv.s0 + k) % every == 0:
            C = branch_stiffness_sum(g.pos, pr.i, pr.j, pr.shift, cell.h, out.nrm, out.kn, out.kt, out.nc)
            servo_model(C, np.linalg.det(cell.h), sv.floor, sv.mask, sv.rate_e, sv.M, sv.ff)
        # the step's pair forces, and in the same loop the servo's stress sum over the last
        # evaluation's contacts (branch_force_sum, operation for operation): the evaluation reads
        # L_last, not the L the servo sets below, so it may come first
        mode = OUT_ALL if k == nsteps - 1 or (sv.s0 + k + 1) % every == 0 else OUT_FORCE
        if dim == 2:
            over = disc_pairs_2d(g, pr, cell, kb, rdisc, mat, ref.max_overlap, hist, out, mode, acc)
        else:
            over = disc_pairs_3d(g, pr, cell, kb, rdisc, mat, ref.max_overlap, hist, out, mode, acc)
        if over:
            return k, STATUS_OVERLAP
        V = np.linalg.det(cell.h)
        Lnew = sv.L0.copy()
        for a in range(nv):
            i = va[a]
            j = vb[a]
            sig = 0.5 * (-acc[i, j] / V + -acc[j, i] / V)
            rate = sv.ff[a] + sv.gain * (sv.target[a] - sig) / sv.M[a] / sv.tau
            rate = min(max(rate, -sv.cap), sv.cap)
            e = rate if sv.mask[a] else 0.0
            if i == j:
                Lnew[i, i] = sv.L0[i, i] + e
            else:
                Lnew[i, j] = sv.L0[i, j] + 0.5 * e
                Lnew[j, i] = sv.L0[j, i] + 0.5 * e
        big = 0.0
        for i in range(dim):
            for j in range(dim):
                big = max(big, abs(Lnew[i, j]))
        big *= dt
        moving = False
        for i in range(dim):
            for j in range(dim):
                L[i, j] = Lnew[i, j]
                if Lnew[i, j] != 0.0:
                    moving = True
        if (big >= 1.0 / dim or not np.isfinite(big)) and not _keeps_sense(Lnew, dt):
            # Cell._check_one_step's test fails: cell.L holds the gradient, Python reports it
            return k, STATUS_SERVO_CHECK
        advance_lean(g, cell, kb, moving, spheres, orientation)
        for a in range(nv):
            i = va[a]
            j = vb[a]
            sym = 0.5 * (Lnew[i, j] * dt + Lnew[j, i] * dt)
            sv.strain[a] += sym * (1.0 if i == j else 2.0)
    return nsteps, STATUS_DONE
