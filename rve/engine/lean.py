"""The lean disc/sphere path: pair forces of discs and spheres with no level-set work (issue 14, P1).

The same contact law as the disc branch of :mod:`rve.engine.pairs`, term for term (the same
inline functions of :mod:`rve.engine.laws`), so that its numbers are the general kernel's bit for
bit; what it leaves out is work the scene does not need:

* no template, level-set or ``is_disc`` reads: the disc radius of every grain (``Lean.rdisc``)
  is computed once per rebuild; a material shared by every grain (``Lean.const``) is combined
  once (the same harmonic mean and minimum, evaluated in Python) instead of per pair;
* forces and torques are summed into the grains in the pair loop, in pair order: for every
  grain the same additions, in the same order, as the CSR gather of the general path (whose
  grain -> pair incidence is sorted by pair), and race-free (the loop is serial);
* the shear history is one buffer updated in place (a disc pair has one contact: its slot is
  read and rewritten, no double buffer and no search for the old key);
* no rotation matrices (a disc/sphere contact does not turn with its grains);
* per-pair outputs only when asked for: ``mode`` OUT_NONE writes none, OUT_FORCE the force and
  the contact flag (what the stress of a servo reads), OUT_ALL every output of the general kernel
  (energy, contact point, normal, stiffnesses; the last step of a chunk, so that
  ``Simulation.contacts(fresh=False)`` reads what it read before);
* the overlap bound is checked in the loop (``overlap_exceeded`` of the general path).

``chunk_lean`` is the fused loop of steps over this kernel, with the cell's stress servo inside
(:mod:`rve.engine.servo`) when a servo record is active.
"""

from __future__ import annotations

import numba as nb
import numpy as np

from . import laws
from .integrate import _qmul, _rotvec_quat, affine_maps
from .laws.common import coulomb, damping, dashpot, shear_energy, shear_force
from .step import STATUS_DONE, STATUS_OVERLAP, STATUS_REBUILD, advance, must_rebuild

OUT_NONE = 0
OUT_FORCE = 1
OUT_ALL = 2


@nb.njit(cache=True)
def disc_pairs_2d(g, pr, cell, kb, rdisc, mat, bound, hist, out, mode, acc):
    """2D disc pairs (rdisc: disc radius per grain; mat: :func:`materials`); g.force and g.torque
    are overwritten with the sums, hist is updated in place. Returns True when an overlap exceeds
    bound x the smaller bounding radius (the general path's ``overlap_exceeded``).

    acc (dim, dim), or (0, 0) for none: set to sum d (x) f over the pairs that ``out`` holds in
    contact *before* this evaluation, d their branch vectors at the current positions (what
    :func:`rve.engine.step.branch_force_sum` returns for them, operation for operation: the
    servo's stress, read in the loop that overwrites those outputs; mode must not be OUT_NONE)."""
    pos = g.pos
    vel = g.vel
    omg = g.omega
    mass = g.mass
    radius = g.radius
    force = g.force
    torque = g.torque
    kn_g = g.kn
    kt_g = g.kt
    mu_g = g.mu
    pi = pr.i
    pj = pr.j
    ps = pr.shift
    h = cell.h
    L = cell.L_last
    spin = 0.5 * (L[1, 0] - L[0, 1])
    law = kb.law
    zeta = kb.zeta
    dt = kb.dt
    hn = hist.n
    hkey = hist.key
    hft = hist.ft
    const, kn_c, kt_c, mu_c, cdamp = mat
    cached = cdamp.shape[0] > 0
    over = False
    stress = acc.shape[0] > 0
    a00 = a01 = a10 = a11 = 0.0
    out_f = out.f
    out_nc = out.nc
    for k in range(force.shape[0]):
        force[k, 0] = 0.0
        force[k, 1] = 0.0
        torque[k, 0] = 0.0
    for p in range(pi.shape[0]):
        i = pi[p]
        j = pj[p]
        s0 = ps[p, 0]
        s1 = ps[p, 1]
        xi0 = pos[i, 0]
        xi1 = pos[i, 1]
        if s0 != 0 or s1 != 0:
            xj0 = pos[j, 0] + (h[0, 0] * s0 + h[0, 1] * s1)
            xj1 = pos[j, 1] + (h[1, 0] * s0 + h[1, 1] * s1)
        else:
            # h S of S = 0 is +0.0 (a cell's diagonal is positive): the same sums
            xj0 = pos[j, 0] + 0.0
            xj1 = pos[j, 1] + 0.0
        bx = xj0 - xi0
        by = xj1 - xi1
        if stress and out_nc[p] > 0:
            f0 = out_f[p, 0]
            f1 = out_f[p, 1]
            a00 += bx * f0
            a01 += bx * f1
            a10 += by * f0
            a11 += by * f1
        dist = np.sqrt(bx * bx + by * by)
        ri = rdisc[i]
        rj = rdisc[j]
        if dist < ri + rj and dist > 0.0:
            if const:
                kn = kn_c
                kt = kt_c
                mu = mu_c
            else:
                kn = 2.0 * kn_g[i] * kn_g[j] / (kn_g[i] + kn_g[j])
                kt = 2.0 * kt_g[i] * kt_g[j] / (kt_g[i] + kt_g[j])
                mu = min(mu_g[i], mu_g[j])
            nx = bx / dist
            ny = by / dist
            delta = ri + rj - dist
            if delta > bound * min(radius[i], radius[j]):
                over = True
            fn, ka = laws.pair_normal(law, kn, ri, rj, dist, 2)
            kta = laws.tangential_stiffness(law, kt, ka, kn)
            c = ri - 0.5 * delta
            px = xi0 + c * nx
            py = xi1 + c * ny
            rix = px - xi0
            riy = py - xi1
            rjx = px - xj0
            rjy = py - xj1
            wi = omg[i, 0] + spin
            wj = omg[j, 0] + spin
            vrx = (vel[j, 0] - wj * rjy) - (vel[i, 0] - wi * riy) + L[0, 0] * bx + L[0, 1] * by
            vry = (vel[j, 1] + wj * rjx) - (vel[i, 1] + wi * rix) + L[1, 0] * bx + L[1, 1] * by
            vn = vrx * nx + vry * ny
            found = hn[p] > 0 and hkey[p, 0] == 0
            ox = hft[p, 0, 0] if found else 0.0
            oy = hft[p, 0, 1] if found else 0.0
            ftx, fty, ftz = shear_force(found, ox, oy, 0.0, nx, ny, 0.0, vrx, vry, 0.0, vn, kta, dt, 0.0)
            if cached:
                cn = cdamp[p]
            else:
                cn = damping(zeta, mass[i] * mass[j] / (mass[i] + mass[j]), ka)
            fnd = dashpot(fn, cn, vn)
            ftx, fty, ftz, sl = coulomb(ftx, fty, ftz, mu * fn)
            if hn[p] != 1 or hkey[p, 0] != 0:  # written only when it changes
                hn[p] = 1
                hkey[p, 0] = 0
            hft[p, 0, 0] = ftx
            hft[p, 0, 1] = fty
            fjx = fnd * nx + ftx
            fjy = fnd * ny + fty
            tqj = rjx * fjy - rjy * fjx
            tqi = -(rix * fjy - riy * fjx)
            force[i, 0] -= fjx
            force[i, 1] -= fjy
            torque[i, 0] += tqi
            force[j, 0] += fjx
            force[j, 1] += fjy
            torque[j, 0] += tqj
            if mode != OUT_NONE:
                out.f[p, 0] = fjx
                out.f[p, 1] = fjy
                out.nc[p] = 1
            if mode == OUT_ALL:
                out.ti[p, 0] = tqi
                out.tj[p, 0] = tqj
                out.cp[p, 0] = px / 1.0
                out.cp[p, 1] = py / 1.0
                nrm = np.sqrt(nx * nx + ny * ny)
                out.nrm[p, 0] = nx / nrm
                out.nrm[p, 1] = ny / nrm
                out.kn[p] = ka
                out.kt[p] = 0.0 if sl else kta
                out.nsl[p] = 1 if sl else 0
                out.en[p] = laws.energy(law, fn, delta, 2) + shear_energy(ftx, fty, ftz, kta)
                out.dmax[p] = delta
                out.nchk[p] = 0
        else:
            if hn[p] != 0:
                hn[p] = 0
            if mode != OUT_NONE:
                out.f[p, 0] = 0.0
                out.f[p, 1] = 0.0
                out.nc[p] = 0
            if mode == OUT_ALL:
                out.ti[p, 0] = 0.0
                out.tj[p, 0] = 0.0
                out.cp[p, 0] = 0.5 * (xi0 + xj0)
                out.cp[p, 1] = 0.5 * (xi1 + xj1)
                out.nrm[p, 0] = 0.0
                out.nrm[p, 1] = 0.0
                out.kn[p] = 0.0
                out.kt[p] = 0.0
                out.nsl[p] = 0
                out.en[p] = 0.0
                out.dmax[p] = 0.0
                out.nchk[p] = 0
    if stress:
        acc[0, 0] = a00
        acc[0, 1] = a01
        acc[1, 0] = a10
        acc[1, 1] = a11
    return over


@nb.njit(cache=True)
def disc_pairs_3d(g, pr, cell, kb, rdisc, mat, bound, hist, out, mode, acc):
    """3D sphere pairs; as :func:`disc_pairs_2d`."""
    pos = g.pos
    vel = g.vel
    omg = g.omega
    mass = g.mass
    radius = g.radius
    force = g.force
    torque = g.torque
    kn_g = g.kn
    kt_g = g.kt
    mu_g = g.mu
    pi = pr.i
    pj = pr.j
    ps = pr.shift
    h = cell.h
    L = cell.L_last
    spin0 = 0.5 * (L[2, 1] - L[1, 2])
    spin1 = 0.5 * (L[0, 2] - L[2, 0])
    spin2 = 0.5 * (L[1, 0] - L[0, 1])
    law = kb.law
    zeta = kb.zeta
    dt = kb.dt
    hn = hist.n
    hkey = hist.key
    hft = hist.ft
    const, kn_c, kt_c, mu_c, cdamp = mat
    cached = cdamp.shape[0] > 0
    over = False
    stress = acc.shape[0] > 0
    a00 = a01 = a02 = a10 = a11 = a12 = a20 = a21 = a22 = 0.0
    out_f = out.f
    out_nc = out.nc
    for k in range(force.shape[0]):
        for a in range(3):
            force[k, a] = 0.0
            torque[k, a] = 0.0
    for p in range(pi.shape[0]):
        i = pi[p]
        j = pj[p]
        s0 = ps[p, 0]
        s1 = ps[p, 1]
        s2 = ps[p, 2]
        xi0 = pos[i, 0]
        xi1 = pos[i, 1]
        xi2 = pos[i, 2]
        if s0 != 0 or s1 != 0 or s2 != 0:
            xj0 = pos[j, 0] + (h[0, 0] * s0 + h[0, 1] * s1 + h[0, 2] * s2)
            xj1 = pos[j, 1] + (h[1, 0] * s0 + h[1, 1] * s1 + h[1, 2] * s2)
            xj2 = pos[j, 2] + (h[2, 0] * s0 + h[2, 1] * s1 + h[2, 2] * s2)
        else:
            # h S of S = 0 is +0.0 (a cell's diagonal is positive): the same sums
            xj0 = pos[j, 0] + 0.0
            xj1 = pos[j, 1] + 0.0
            xj2 = pos[j, 2] + 0.0
        bx = xj0 - xi0
        by = xj1 - xi1
        bz = xj2 - xi2
        if stress and out_nc[p] > 0:
            f0 = out_f[p, 0]
            f1 = out_f[p, 1]
            f2 = out_f[p, 2]
            a00 += bx * f0
            a01 += bx * f1
            a02 += bx * f2
            a10 += by * f0
            a11 += by * f1
            a12 += by * f2
            a20 += bz * f0
            a21 += bz * f1
            a22 += bz * f2
        dist = np.sqrt(bx * bx + by * by + bz * bz)
        ri = rdisc[i]
        rj = rdisc[j]
        if dist < ri + rj and dist > 0.0:
            if const:
                kn = kn_c
                kt = kt_c
                mu = mu_c
            else:
                kn = 2.0 * kn_g[i] * kn_g[j] / (kn_g[i] + kn_g[j])
                kt = 2.0 * kt_g[i] * kt_g[j] / (kt_g[i] + kt_g[j])
                mu = min(mu_g[i], mu_g[j])
            nx = bx / dist
            ny = by / dist
            nz = bz / dist
            delta = ri + rj - dist
            if delta > bound * min(radius[i], radius[j]):
                over = True
            fn, ka = laws.pair_normal(law, kn, ri, rj, dist, 3)
            kta = laws.tangential_stiffness(law, kt, ka, kn)
            c = ri - 0.5 * delta
            px = xi0 + c * nx
            py = xi1 + c * ny
            pz = xi2 + c * nz
            rix = px - xi0
            riy = py - xi1
            riz = pz - xi2
            rjx = px - xj0
            rjy = py - xj1
            rjz = pz - xj2
            wi0 = omg[i, 0] + spin0
            wi1 = omg[i, 1] + spin1
            wi2 = omg[i, 2] + spin2
            wj0 = omg[j, 0] + spin0
            wj1 = omg[j, 1] + spin1
            wj2 = omg[j, 2] + spin2
            vrx = (
                (vel[j, 0] + wj1 * rjz - wj2 * rjy)
                - (vel[i, 0] + wi1 * riz - wi2 * riy)
                + L[0, 0] * bx
                + L[0, 1] * by
                + L[0, 2] * bz
            )
            vry = (
                (vel[j, 1] + wj2 * rjx - wj0 * rjz)
                - (vel[i, 1] + wi2 * rix - wi0 * riz)
                + L[1, 0] * bx
                + L[1, 1] * by
                + L[1, 2] * bz
            )
            vrz = (
                (vel[j, 2] + wj0 * rjy - wj1 * rjx)
                - (vel[i, 2] + wi0 * riy - wi1 * rix)
                + L[2, 0] * bx
                + L[2, 1] * by
                + L[2, 2] * bz
            )
            vn = vrx * nx + vry * ny + vrz * nz
            found = hn[p] > 0 and hkey[p, 0] == 0
            ox = hft[p, 0, 0] if found else 0.0
            oy = hft[p, 0, 1] if found else 0.0
            oz = hft[p, 0, 2] if found else 0.0
            wn = 0.5 * ((wi0 + wj0) * nx + (wi1 + wj1) * ny + (wi2 + wj2) * nz)
            ftx, fty, ftz = shear_force(found, ox, oy, oz, nx, ny, nz, vrx, vry, vrz, vn, kta, dt, wn)
            ftx, fty, ftz, sl = coulomb(ftx, fty, ftz, mu * fn)
            if cached:
                cn = cdamp[p]
            else:
                cn = damping(zeta, mass[i] * mass[j] / (mass[i] + mass[j]), ka)
            fnd = dashpot(fn, cn, vn)
            if hn[p] != 1 or hkey[p, 0] != 0:  # written only when it changes
                hn[p] = 1
                hkey[p, 0] = 0
            hft[p, 0, 0] = ftx
            hft[p, 0, 1] = fty
            hft[p, 0, 2] = ftz
            f0 = fnd * nx + ftx
            f1 = fnd * ny + fty
            f2 = fnd * nz + ftz
            tj0 = rjy * f2 - rjz * f1
            tj1 = rjz * f0 - rjx * f2
            tj2 = rjx * f1 - rjy * f0
            ti0 = -(riy * f2 - riz * f1)
            ti1 = -(riz * f0 - rix * f2)
            ti2 = -(rix * f1 - riy * f0)
            force[i, 0] -= f0
            force[i, 1] -= f1
            force[i, 2] -= f2
            torque[i, 0] += ti0
            torque[i, 1] += ti1
            torque[i, 2] += ti2
            force[j, 0] += f0
            force[j, 1] += f1
            force[j, 2] += f2
            torque[j, 0] += tj0
            torque[j, 1] += tj1
            torque[j, 2] += tj2
            if mode != OUT_NONE:
                out.f[p, 0] = f0
                out.f[p, 1] = f1
                out.f[p, 2] = f2
                out.nc[p] = 1
            if mode == OUT_ALL:
                out.ti[p, 0] = ti0
                out.ti[p, 1] = ti1
                out.ti[p, 2] = ti2
                out.tj[p, 0] = tj0
                out.tj[p, 1] = tj1
                out.tj[p, 2] = tj2
                out.cp[p, 0] = px / 1.0
                out.cp[p, 1] = py / 1.0
                out.cp[p, 2] = pz / 1.0
                nrm = np.sqrt(nx * nx + ny * ny + nz * nz)
                out.nrm[p, 0] = nx / nrm
                out.nrm[p, 1] = ny / nrm
                out.nrm[p, 2] = nz / nrm
                out.kn[p] = ka
                out.kt[p] = 0.0 if sl else kta
                out.nsl[p] = 1 if sl else 0
                out.en[p] = laws.energy(law, fn, delta, 3) + shear_energy(ftx, fty, ftz, kta)
                out.dmax[p] = delta
                out.nchk[p] = 0
        else:
            if hn[p] != 0:
                hn[p] = 0
            if mode != OUT_NONE:
                out.f[p, 0] = 0.0
                out.f[p, 1] = 0.0
                out.f[p, 2] = 0.0
                out.nc[p] = 0
            if mode == OUT_ALL:
                for a in range(3):
                    out.ti[p, a] = 0.0
                    out.tj[p, a] = 0.0
                    out.nrm[p, a] = 0.0
                out.cp[p, 0] = 0.5 * (xi0 + xj0)
                out.cp[p, 1] = 0.5 * (xi1 + xj1)
                out.cp[p, 2] = 0.5 * (xi2 + xj2)
                out.kn[p] = 0.0
                out.kt[p] = 0.0
                out.nsl[p] = 0
                out.en[p] = 0.0
                out.dmax[p] = 0.0
                out.nchk[p] = 0
    if stress:
        acc[0, 0] = a00
        acc[0, 1] = a01
        acc[0, 2] = a02
        acc[1, 0] = a10
        acc[1, 1] = a11
        acc[1, 2] = a12
        acc[2, 0] = a20
        acc[2, 1] = a21
        acc[2, 2] = a22
    return over


@nb.njit(cache=True)
def materials(g, pr, kb):
    """(const, kn, kt, mu, cdamp): const when every grain has the same k_n, k_t and mu; then the
    pair values, combined as the general kernel combines them per pair (harmonic means, minimum).
    cdamp: for the linear law, whose normal stiffness is the pair's k_n at every overlap, the
    normal dashpot coefficient of every pair of ``pr`` (``damping(zeta, m_eff, k_n)``, the same
    operations as the kernel's, so its bits), computed once per list instead of once per pair
    and step; empty for the other laws (the kernel computes it from the contact's stiffness)."""
    kn = g.kn
    kt = g.kt
    mu = g.mu
    n = kn.shape[0]
    const = n > 0
    for k in range(1, n):
        if kn[k] != kn[0] or kt[k] != kt[0] or mu[k] != mu[0]:
            const = False
            break
    kn_c = kt_c = mu_c = 0.0
    if const:
        kn_c = 2.0 * kn[0] * kn[0] / (kn[0] + kn[0])
        kt_c = 2.0 * kt[0] * kt[0] / (kt[0] + kt[0])
        mu_c = min(mu[0], mu[0])
    if kb.law != laws.LAW_LINEAR:
        return const, kn_c, kt_c, mu_c, np.empty(0)
    pi = pr.i
    pj = pr.j
    mass = g.mass
    cdamp = np.empty(pi.shape[0])
    for p in range(pi.shape[0]):
        i = pi[p]
        j = pj[p]
        if const:
            kp = kn_c
        else:
            kp = 2.0 * kn[i] * kn[j] / (kn[i] + kn[j])
        cdamp[p] = damping(kb.zeta, mass[i] * mass[j] / (mass[i] + mass[j]), kp)
    return const, kn_c, kt_c, mu_c, cdamp


@nb.njit(cache=True)
def forces_lean(g, pr, cell, kb, rdisc, bound, hist, out, mode):
    """One lean force evaluation; returns the overlap flag."""
    mat = materials(g, pr, kb)
    acc = np.zeros((0, 0))
    if g.pos.shape[1] == 2:
        return disc_pairs_2d(g, pr, cell, kb, rdisc, mat, bound, hist, out, mode, acc)
    return disc_pairs_3d(g, pr, cell, kb, rdisc, mat, bound, hist, out, mode, acc)


@nb.njit(cache=True, nogil=True)
def chunk_lean(nsteps, g, pr, cell, kb, rdisc, hist, out, ref, moving_cell, orientation):
    """Up to nsteps steps of discs/spheres without walls; the history in place. The last step
    writes every per-pair output (what ``contacts(fresh=False)`` reads), the others none.
    Returns (steps done, status) as :func:`rve.engine.step.chunk`; on STATUS_OVERLAP the forces
    and the history of the step not taken have been evaluated."""
    mat = materials(g, pr, kb)
    dim = g.pos.shape[1]
    spheres = plain_spheres(g, kb)
    acc = np.zeros((0, 0))
    for k in range(nsteps):
        if must_rebuild(g.pos, ref.pos, cell.h, ref.hinv, ref.skin, ref.cutoff):
            return k, STATUS_REBUILD
        mode = OUT_ALL if k == nsteps - 1 else OUT_NONE
        if dim == 2:
            over = disc_pairs_2d(g, pr, cell, kb, rdisc, mat, ref.max_overlap, hist, out, mode, acc)
        else:
            over = disc_pairs_3d(g, pr, cell, kb, rdisc, mat, ref.max_overlap, hist, out, mode, acc)
        if over:
            return k, STATUS_OVERLAP
        advance_lean(g, cell, kb, moving_cell, spheres, orientation)
    return nsteps, STATUS_DONE


@nb.njit(cache=True)
def plain_spheres(g, kb):
    """Are the grains spheres with every degree of freedom free, isotropic inertia and no local or
    global damping? Then :func:`leapfrog_spheres` is the general 3D leapfrog."""
    if g.pos.shape[1] != 3 or kb.alpha != 0.0 or kb.cglob != 0.0:
        return False
    for k in range(g.pos.shape[0]):
        for a in range(6):
            if not g.dof_free[k, a]:
                return False
        Ii = g.inertia_inv[k]
        if not (
            Ii[0, 1] == 0.0
            and Ii[0, 2] == 0.0
            and Ii[1, 2] == 0.0
            and Ii[1, 0] == 0.0
            and Ii[2, 0] == 0.0
            and Ii[2, 1] == 0.0
            and Ii[0, 0] == Ii[1, 1]
            and Ii[1, 1] == Ii[2, 2]
        ):
            return False
    return True


@nb.njit(cache=True)
def leapfrog_spheres(g, cell, kb, orientation):
    """rve.engine.integrate.leapfrog_3d for :func:`plain_spheres` grains, term for term, without
    the per-grain tests it makes; ``orientation`` False leaves the quaternions as they are (a
    sphere's orientation enters no force: Simulation's ``sphere_orientation`` knob)."""
    pos = g.pos
    vel = g.vel
    quat = g.orient
    angmom = g.angmom
    omg = g.omega
    force = g.force
    torque = g.torque
    mass = g.mass
    inertia_inv = g.inertia_inv
    gravity = kb.gravity
    F = cell.F
    R3 = cell.R
    L = cell.L
    sx = 0.5 * (L[2, 1] - L[1, 2])
    sy = 0.5 * (L[0, 2] - L[2, 0])
    sz = 0.5 * (L[1, 0] - L[0, 1])
    dt = kb.dt
    g0 = gravity[0]
    g1 = gravity[1]
    g2 = gravity[2]
    for k in range(pos.shape[0]):
        m = mass[k]
        x0 = pos[k, 0]
        x1 = pos[k, 1]
        x2 = pos[k, 2]
        v0 = vel[k, 0] + (force[k, 0] + g0 * m) / m * dt
        v1 = vel[k, 1] + (force[k, 1] + g1 * m) / m * dt
        v2 = vel[k, 2] + (force[k, 2] + g2 * m) / m * dt
        w0 = R3[0, 0] * v0 + R3[0, 1] * v1 + R3[0, 2] * v2
        w1 = R3[1, 0] * v0 + R3[1, 1] * v1 + R3[1, 2] * v2
        w2 = R3[2, 0] * v0 + R3[2, 1] * v1 + R3[2, 2] * v2
        vel[k, 0] = w0
        vel[k, 1] = w1
        vel[k, 2] = w2
        pos[k, 0] = F[0, 0] * x0 + F[0, 1] * x1 + F[0, 2] * x2 + w0 * dt
        pos[k, 1] = F[1, 0] * x0 + F[1, 1] * x1 + F[1, 2] * x2 + w1 * dt
        pos[k, 2] = F[2, 0] * x0 + F[2, 1] * x1 + F[2, 2] * x2 + w2 * dt
        Lx = angmom[k, 0] + torque[k, 0] * dt
        Ly = angmom[k, 1] + torque[k, 1] * dt
        Lz = angmom[k, 2] + torque[k, 2] * dt
        angmom[k, 0] = Lx
        angmom[k, 1] = Ly
        angmom[k, 2] = Lz
        i0 = inertia_inv[k, 0, 0]
        wx = i0 * Lx
        wy = i0 * Ly
        wz = i0 * Lz
        omg[k, 0] = wx
        omg[k, 1] = wy
        omg[k, 2] = wz
        if orientation:
            d0, d1, d2, d3 = _rotvec_quat(wx + sx, wy + sy, wz + sz, dt)
            r0, r1, r2, r3 = _qmul(d0, d1, d2, d3, quat[k, 0], quat[k, 1], quat[k, 2], quat[k, 3])
            nq = np.sqrt(r0 * r0 + r1 * r1 + r2 * r2 + r3 * r3)
            quat[k, 0] = r0 / nq
            quat[k, 1] = r1 / nq
            quat[k, 2] = r2 / nq
            quat[k, 3] = r3 / nq


@nb.njit(cache=True)
def advance_lean(g, cell, kb, moving_cell, spheres, orientation):
    """rve.engine.step.advance, with :func:`leapfrog_spheres` when ``spheres`` (plain_spheres)."""
    if not spheres:
        advance(g, cell, kb, moving_cell)
        return
    if moving_cell:
        affine_maps(cell.L, kb.dt, cell.F, cell.R)
    else:
        cell.F[:, :] = np.eye(cell.F.shape[0])
        cell.R[:, :] = cell.F
    leapfrog_spheres(g, cell, kb, orientation)
    if moving_cell:
        cell.h[:, :] = cell.F @ cell.h
    cell.L_last[:, :] = cell.L
