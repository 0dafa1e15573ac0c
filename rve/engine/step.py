"""One DEM step as compiled functions, shared by the Python step loop and the fused chunks.

``forces``     rotation matrices, pair forces, wall forces, per-grain sums (a force evaluation);
``advance``    the leapfrog update of every grain (and of the cell matrix when it deforms);
``step_once``  one step: ``forces``, the overlap check, ``advance``;
``chunk``      up to n calls of ``step_once``, the history double buffer alternating by parity,
               leaving early when the neighbour list must be rebuilt, a history buffer is too
               small or an overlap is too large.

``Simulation.step`` calls ``step_once`` once per step (walls, large systems: its threaded variant
``step_once_threaded``), ``Simulation._step_fused`` calls ``chunk`` (small wall-free systems),
``Simulation.compute_forces`` calls ``forces``.
"""

from __future__ import annotations

import numba as nb
import numpy as np

from .._jit import serial_twin
from .integrate import (
    affine_maps,
    leapfrog_2d,
    leapfrog_2d_serial,
    leapfrog_3d,
    leapfrog_3d_serial,
    rotations_2d,
    rotations_2d_serial,
    rotations_3d,
    rotations_3d_serial,
)
from .pairs import pairs_2d, pairs_2d_serial, pairs_3d, pairs_3d_serial
from .walls import walls, walls_serial

STATUS_DONE = 0
STATUS_REBUILD = 1
STATUS_OVERLAP = 2
#: a pair / grain-wall history buffer is too small (also what ``forces`` returns then)
OVERFLOW_PAIRS = 3
OVERFLOW_WALLS = 4

# the kernels ``forces`` and ``advance`` call; their threaded variants replace these names
_rot2, _rot3, _pairs2, _pairs3, _walls = (
    rotations_2d_serial,
    rotations_3d_serial,
    pairs_2d_serial,
    pairs_3d_serial,
    walls_serial,
)
_leap2, _leap3 = leapfrog_2d_serial, leapfrog_3d_serial


@nb.njit(cache=True)
def gather(n, csr, out, wout, force, torque):
    """Per-grain sums of pair and wall forces and torques over the CSR (a fixed order)."""
    offsets, pidx, side = csr.offsets, csr.pair, csr.side
    out_f, out_ti, out_tj, wf, wt = out.f, out.ti, out.tj, wout.f, wout.t
    dim = out_f.shape[1]
    rdim = out_ti.shape[1]
    nw = wf.shape[1]
    for g in nb.prange(n):
        for a in range(dim):
            force[g, a] = 0.0
        for a in range(rdim):
            torque[g, a] = 0.0
        for k in range(offsets[g], offsets[g + 1]):
            p = pidx[k]
            if side[k] == 0:
                for a in range(dim):
                    force[g, a] -= out_f[p, a]
                for a in range(rdim):
                    torque[g, a] += out_ti[p, a]
            else:
                for a in range(dim):
                    force[g, a] += out_f[p, a]
                for a in range(rdim):
                    torque[g, a] += out_tj[p, a]
        for w in range(nw):
            for a in range(dim):
                force[g, a] += wf[g, w, a]
            for a in range(rdim):
                torque[g, a] += wt[g, w, a]


@nb.njit(cache=True, nogil=True)
def forces(g, b, pr, cell, kb, old, new, out, w, wold, wnew, wout, csr):
    """One force evaluation (records of :mod:`rve.engine.records`): rotation matrices, pair and
    wall forces (reading the old history, writing the new), g.force and g.torque. Returns 0, or
    OVERFLOW_PAIRS / OVERFLOW_WALLS when a pair / grain-wall list holds more node contacts than
    its history buffer (nothing is summed then: grow the buffer and evaluate again)."""
    dim = g.pos.shape[1]
    if dim == 2:
        _rot2(g.orient, g.rot)
    else:
        _rot3(g.orient, g.rot)
    overflow = np.zeros(1, np.int64)
    if pr.i.shape[0]:
        if dim == 2:
            _pairs2(g, b, pr, cell, kb, old, new, out, overflow)
        else:
            _pairs3(g, b, pr, cell, kb, old, new, out, overflow)
        if overflow[0]:
            return OVERFLOW_PAIRS
    if w.point.shape[0]:
        _walls(g, b, w, kb, wold, wnew, wout, overflow)
        if overflow[0]:
            return OVERFLOW_WALLS
    gather(g.pos.shape[0], csr, out, wout, g.force, g.torque)
    return 0


@nb.njit(cache=True)
def advance(g, cell, kb, moving_cell):
    """The leapfrog update of every grain with g.force, g.torque, under the step's affine map
    F = exp(L dt) (cell.F, with the rotation cell.R; the identity when the cell does not move);
    then the cell h <- F h. cell.L becomes cell.L_last: the next evaluation's affine motion."""
    if moving_cell:
        affine_maps(cell.L, kb.dt, cell.F, cell.R)
    else:
        cell.F[:, :] = np.eye(cell.F.shape[0])
        cell.R[:, :] = cell.F
    if g.pos.shape[1] == 2:
        _leap2(g, cell, kb)
    else:
        _leap3(g, cell, kb)
    if moving_cell:
        cell.h[:, :] = cell.F @ cell.h
    cell.L_last[:, :] = cell.L


@nb.njit(cache=True)
def must_rebuild(pos, build_pos, h, build_hinv, skin, cutoff):
    """Has some grain moved, relative to the cell's deformation since the build, by more than
    half the skin (or the cell deformed that much at the cutoff distance)?"""
    n, dim = pos.shape
    F = h @ build_hinv
    frob = 0.0
    for a in range(dim):
        for b in range(dim):
            d = F[a, b] - (1.0 if a == b else 0.0)
            frob += d * d
    dmax2 = 0.0
    for g in range(n):
        s = 0.0
        for a in range(dim):
            x = 0.0
            for b in range(dim):
                x += F[a, b] * build_pos[g, b]
            d = pos[g, a] - x
            s += d * d
        if s > dmax2:
            dmax2 = s
    return 2.0 * np.sqrt(dmax2) + np.sqrt(frob) * cutoff > skin


@nb.njit(cache=True)
def overlap_exceeded(dmax, pi, pj, radius, bound):
    for p in range(dmax.shape[0]):
        if dmax[p] > bound * min(radius[pi[p]], radius[pj[p]]):
            return True
    return False


@nb.njit(cache=True)
def step_once(g, b, pr, cell, kb, old, new, out, w, wold, wnew, wout, csr, max_overlap, moving_cell):
    """One step: forces, the overlap check (max_overlap: a fraction of the smaller bounding
    radius), the leapfrog update. Returns STATUS_DONE, STATUS_OVERLAP (forces evaluated, nothing
    moved) or an OVERFLOW_* code (nothing evaluated)."""
    s = forces(g, b, pr, cell, kb, old, new, out, w, wold, wnew, wout, csr)
    if s:
        return s
    if overlap_exceeded(out.dmax, pr.i, pr.j, g.radius, max_overlap):
        return STATUS_OVERLAP
    advance(g, cell, kb, moving_cell)
    return STATUS_DONE


@nb.njit(cache=True, nogil=True)
def chunk(nsteps, g, b, pr, cell, kb, hA, hB, out, w, whA, whB, wout, csr, ref, moving_cell):
    """Up to nsteps steps (serial kernels). Returns (steps done, status)."""
    for k in range(nsteps):
        if must_rebuild(g.pos, ref.pos, cell.h, ref.hinv, ref.skin, ref.cutoff):
            return k, STATUS_REBUILD
        if k % 2 == 0:
            s = step_once(
                g, b, pr, cell, kb, hA, hB, out, w, whA, whB, wout, csr, ref.max_overlap, moving_cell
            )
        else:
            s = step_once(
                g, b, pr, cell, kb, hB, hA, out, w, whB, whA, wout, csr, ref.max_overlap, moving_cell
            )
        if s != STATUS_DONE:
            return k, s
    return nsteps, STATUS_DONE


@nb.njit(cache=True)
def branch_force_sum(pos, pi, pj, ps, h, out_f, out_nc):
    """sum_c d^c (x) f^c over the pairs in contact (nc > 0), d^c = x_j + h s - x_i (the servo reads
    it every step: unrolled per dimension, the same operations in the same order)."""
    dim = pos.shape[1]
    acc = np.zeros((dim, dim))
    if dim == 3:
        a00 = a01 = a02 = a10 = a11 = a12 = a20 = a21 = a22 = 0.0
        for c in range(pi.shape[0]):
            if out_nc[c] <= 0:
                continue
            s0 = ps[c, 0]
            s1 = ps[c, 1]
            s2 = ps[c, 2]
            i = pi[c]
            j = pj[c]
            d0 = pos[j, 0] + (h[0, 0] * s0 + h[0, 1] * s1 + h[0, 2] * s2) - pos[i, 0]
            d1 = pos[j, 1] + (h[1, 0] * s0 + h[1, 1] * s1 + h[1, 2] * s2) - pos[i, 1]
            d2 = pos[j, 2] + (h[2, 0] * s0 + h[2, 1] * s1 + h[2, 2] * s2) - pos[i, 2]
            f0 = out_f[c, 0]
            f1 = out_f[c, 1]
            f2 = out_f[c, 2]
            a00 += d0 * f0
            a01 += d0 * f1
            a02 += d0 * f2
            a10 += d1 * f0
            a11 += d1 * f1
            a12 += d1 * f2
            a20 += d2 * f0
            a21 += d2 * f1
            a22 += d2 * f2
        acc[0, 0] = a00
        acc[0, 1] = a01
        acc[0, 2] = a02
        acc[1, 0] = a10
        acc[1, 1] = a11
        acc[1, 2] = a12
        acc[2, 0] = a20
        acc[2, 1] = a21
        acc[2, 2] = a22
        return acc
    d = np.empty(dim)
    for c in range(pi.shape[0]):
        if out_nc[c] <= 0:
            continue
        for a in range(dim):
            sh = 0.0
            for b in range(dim):
                sh += h[a, b] * ps[c, b]
            d[a] = pos[pj[c], a] + sh - pos[pi[c], a]
        for a in range(dim):
            for b in range(dim):
                acc[a, b] += d[a] * out_f[c, b]
    return acc


@nb.njit(cache=True, inline="always")
def _stiffness_add(C, d, n, kn, kt):
    """C_ijkl += d_i K_jk d_l, K = kn n (x) n + kt (I - n (x) n) (one contact, in a fixed order)."""
    dim = d.shape[0]
    for j in range(dim):
        for k in range(dim):
            nn = n[j] * n[k]
            K = kn * nn + kt * ((1.0 if j == k else 0.0) - nn)
            for i in range(dim):
                dK = d[i] * K
                for q in range(dim):
                    C[i, j, k, q] += dK * d[q]


@nb.njit(cache=True)
def stiffness_sum(branch, normal, kn, kt):
    """sum_c d_i K_jk d_l over a contact list (rve.homogenize.contact_tangent), contacts in order."""
    dim = branch.shape[1]
    C = np.zeros((dim, dim, dim, dim))
    for c in range(branch.shape[0]):
        _stiffness_add(C, branch[c], normal[c], kn[c], kt[c])
    return C


@nb.njit(cache=True)
def branch_stiffness_sum(pos, pi, pj, ps, h, nrm, kn, kt, nc):
    """:func:`stiffness_sum` over the pairs in contact (nc > 0) of a force evaluation's outputs,
    the branch vectors as :func:`branch_force_sum` makes them (no contact list built)."""
    dim = pos.shape[1]
    C = np.zeros((dim, dim, dim, dim))
    d = np.empty(dim)
    for c in range(pi.shape[0]):
        if nc[c] <= 0:
            continue
        for a in range(dim):
            sh = 0.0
            for b in range(dim):
                sh += h[a, b] * ps[c, b]
            d[a] = pos[pj[c], a] + sh - pos[pi[c], a]
        _stiffness_add(C, d, nrm[c], kn[c], kt[c])
    return C


forces_threaded = serial_twin(
    forces,
    "forces_threaded",
    _rot2=rotations_2d,
    _rot3=rotations_3d,
    _pairs2=pairs_2d,
    _pairs3=pairs_3d,
    _walls=walls,
)
advance_threaded = serial_twin(advance, "advance_threaded", _leap2=leapfrog_2d, _leap3=leapfrog_3d)
step_once_threaded = serial_twin(
    step_once, "step_once_threaded", forces=forces_threaded, advance=advance_threaded
)
