"""The 2D grain-pair kernel (see :mod:`rve.engine.pairs`: conventions, outputs)."""

from __future__ import annotations

import numba as nb
import numpy as np

from ..levelset import _bank_interp2
from . import laws
from .laws import KEYBASE
from .laws.common import (
    coulomb,
    damping,
    dashpot,
    find_old,
    node_energy,
    pair_dashpot,
    shear_energy,
    shear_force,
)


@nb.njit(cache=True, parallel=True)
def pairs_2d(g, b, pr, cell, kb, old, new, out, overflow):
    """2D pair forces. Records: g Grains, b Bank, pr Pairs, cell CellRec, kb Knobs, old/new
    History, out PairOut; overflow (1,) set when a pair has more node contacts than the history
    holds."""
    pos = g.pos
    vel = g.vel
    omg = g.omega
    rot = g.rot
    tmpl = g.template
    scale = g.scale
    mass = g.mass
    kn_g = g.kn
    kt_g = g.kt
    mu_g = g.mu
    is_disc = b.is_disc
    disc_r = b.disc_radius
    t_radius = b.radius
    phi_flat = b.phi_flat
    phi_off = b.phi_offset
    phi_shape = b.phi_shape
    phi_origin = b.phi_origin
    phi_spacing = b.phi_spacing
    node_flat = b.node_flat
    node_w = b.node_weight
    node_off = b.node_offset
    node_cnt = b.node_count
    pi = pr.i
    pj = pr.j
    ps = pr.shift
    h = cell.h
    L = cell.L_last  # the affine motion of the step that led to this configuration
    spin = 0.5 * (L[1, 0] - L[0, 1])  # its angular velocity: the grains' omega is relative to it
    law = kb.law
    zeta = kb.zeta
    dt = kb.dt
    old_n = old.n
    old_key = old.key
    old_ft = old.ft
    new_n = new.n
    new_key = new.key
    new_ft = new.ft
    out_f = out.f
    out_ti = out.ti
    out_tj = out.tj
    out_cp = out.cp
    out_nrm = out.nrm
    out_kn = out.kn
    out_kt = out.kt
    out_nc = out.nc
    out_nsl = out.nsl
    out_en = out.en
    out_dmax = out.dmax
    out_nchk = out.nchk
    P = pi.shape[0]
    cap = new_key.shape[1]
    for p in nb.prange(P):
        i = pi[p]
        j = pj[p]
        shx = h[0, 0] * ps[p, 0] + h[0, 1] * ps[p, 1]
        shy = h[1, 0] * ps[p, 0] + h[1, 1] * ps[p, 1]
        xi0 = pos[i, 0]
        xi1 = pos[i, 1]
        xj0 = pos[j, 0] + shx
        xj1 = pos[j, 1] + shy
        bx = xj0 - xi0
        by = xj1 - xi1
        dist = np.sqrt(bx * bx + by * by)
        ti = tmpl[i]
        tj = tmpl[j]
        ri = t_radius[ti] * scale[i]
        rj = t_radius[tj] * scale[j]
        fjx = 0.0
        fjy = 0.0
        tqi = 0.0
        tqj = 0.0
        cpx = 0.0
        cpy = 0.0
        cw = 0.0
        nrx = 0.0
        nry = 0.0
        ksum = 0.0
        ktsum = 0.0
        nc = 0
        nsl = 0
        en = 0.0
        nn = 0
        nchk = 0
        dmax = 0.0
        if dist < ri + rj:
            kn = 2.0 * kn_g[i] * kn_g[j] / (kn_g[i] + kn_g[j])
            kt = 2.0 * kt_g[i] * kt_g[j] / (kt_g[i] + kt_g[j])
            mu = min(mu_g[i], mu_g[j])
            meff = mass[i] * mass[j] / (mass[i] + mass[j])
            n_old = old_n[p]
            q = 0
            if is_disc[ti] and is_disc[tj]:
                # ---------------------------------------------- analytic disc-disc contact
                ri = disc_r[ti] * scale[i]
                rj = disc_r[tj] * scale[j]
                if dist < ri + rj and dist > 0.0:
                    nx = bx / dist
                    ny = by / dist
                    delta = ri + rj - dist
                    dmax = delta
                    fn, ka = laws.pair_normal(law, kn, ri, rj, dist, 2)
                    kta = laws.tangential_stiffness(law, kt, ka, kn)
                    # contact point: middle of the overlap along the centre line
                    c = ri - 0.5 * delta
                    px = xi0 + c * nx
                    py = xi1 + c * ny
                    rix = px - xi0
                    riy = py - xi1
                    rjx = px - xj0
                    rjy = py - xj1
                    # velocity of j's material point relative to i's (B.12), with the affine field
                    wi = omg[i, 0] + spin
                    wj = omg[j, 0] + spin
                    vrx = (vel[j, 0] - wj * rjy) - (vel[i, 0] - wi * riy) + L[0, 0] * bx + L[0, 1] * by
                    vry = (vel[j, 1] + wj * rjx) - (vel[i, 1] + wi * rix) + L[1, 0] * bx + L[1, 1] * by
                    vn = vrx * nx + vry * ny
                    q, found = find_old(old_key[p], n_old, q, 0)
                    ox = old_ft[p, q, 0] if found else 0.0
                    oy = old_ft[p, q, 1] if found else 0.0
                    # shear force on j (opposes relative tangential motion of j), B.13-B.14
                    ftx, fty, ftz = shear_force(
                        found, ox, oy, 0.0, nx, ny, 0.0, vrx, vry, 0.0, vn, kta, dt, 0.0
                    )
                    fnd = dashpot(fn, damping(zeta, meff, ka), vn)
                    ftx, fty, ftz, sl = coulomb(ftx, fty, ftz, mu * fn)
                    new_key[p, 0] = 0
                    new_ft[p, 0, 0] = ftx
                    new_ft[p, 0, 1] = fty
                    nn = 1
                    fjx = fnd * nx + ftx
                    fjy = fnd * ny + fty
                    tqj = rjx * fjy - rjy * fjx
                    tqi = -(rix * fjy - riy * fjx)
                    cpx = px
                    cpy = py
                    cw = 1.0
                    nrx = nx
                    nry = ny
                    ksum = ka
                    nc = 1
                    if sl:
                        nsl = 1
                    else:
                        ktsum = kta
                    en = laws.energy(law, fn, delta, 2) + shear_energy(ftx, fty, ftz, kta)
            else:
                # ---------------------------------------------- level-set node-to-surface
                kv = 0.0  # sum_a k_a v_n,a, and the viscous force and torques per unit factor
                vfx = 0.0
                vfy = 0.0
                vti = 0.0
                vtj = 0.0
                for direction in range(2):
                    if direction == 0:
                        m = i
                        s = j
                        xm0 = xi0
                        xm1 = xi1
                        xs0 = xj0
                        xs1 = xj1
                    else:
                        m = j
                        s = i
                        xm0 = xj0
                        xm1 = xj1
                        xs0 = xi0
                        xs1 = xi1
                    tm = tmpl[m]
                    tsl = tmpl[s]
                    scm = scale[m]
                    scs = scale[s]
                    rs = t_radius[tsl] * scs
                    rs2 = rs * rs
                    Rm00 = rot[m, 0, 0]
                    Rm01 = rot[m, 0, 1]
                    Rm10 = rot[m, 1, 0]
                    Rm11 = rot[m, 1, 1]
                    Rs00 = rot[s, 0, 0]
                    Rs01 = rot[s, 0, 1]
                    Rs10 = rot[s, 1, 0]
                    Rs11 = rot[s, 1, 1]
                    offs = phi_off[tsl]
                    gnx = phi_shape[tsl, 0]
                    gny = phi_shape[tsl, 1]
                    gox = phi_origin[tsl, 0]
                    goy = phi_origin[tsl, 1]
                    gg = phi_spacing[tsl]
                    noff = node_off[tm]
                    ncnt = node_cnt[tm]
                    wm = omg[m, 0] + spin
                    ws = omg[s, 0] + spin
                    vm0 = vel[m, 0]
                    vm1 = vel[m, 1]
                    vs0 = vel[s, 0]
                    vs1 = vel[s, 1]
                    bms0 = xm0 - xs0
                    bms1 = xm1 - xs1
                    lx0 = L[0, 0] * bms0 + L[0, 1] * bms1
                    lx1 = L[1, 0] * bms0 + L[1, 1] * bms1
                    # the slave's bounding circle in the master's unscaled body frame: nodes
                    # outside it are rejected before any transformation
                    cx = (Rm00 * (xs0 - xm0) + Rm10 * (xs1 - xm1)) / scm
                    cy = (Rm01 * (xs0 - xm0) + Rm11 * (xs1 - xm1)) / scm
                    rsb2 = rs2 / (scm * scm)
                    for a in range(ncnt):
                        b0 = node_flat[noff + a, 0]
                        b1 = node_flat[noff + a, 1]
                        if (b0 - cx) * (b0 - cx) + (b1 - cy) * (b1 - cy) > rsb2:
                            continue
                        n0 = b0 * scm
                        n1 = b1 * scm
                        px = xm0 + Rm00 * n0 + Rm01 * n1
                        py = xm1 + Rm10 * n0 + Rm11 * n1
                        dx = px - xs0
                        dy = py - xs1
                        lxx = (Rs00 * dx + Rs10 * dy) / scs
                        lyy = (Rs01 * dx + Rs11 * dy) / scs
                        nchk += 1
                        phi, gx, gy = _bank_interp2(phi_flat, offs, gnx, gny, gox, goy, gg, lxx, lyy)
                        if phi >= 0.0:
                            continue
                        gn = np.sqrt(gx * gx + gy * gy)
                        if gn == 0.0:
                            continue
                        depth = -phi * scs
                        if depth > dmax:
                            dmax = depth
                        # slave's outward normal in the world frame (B.7)
                        nwx = (Rs00 * gx + Rs01 * gy) / gn
                        nwy = (Rs10 * gx + Rs11 * gy) / gn
                        ka, kta = laws.node_stiffness(law, kn, kt, 0.5 * node_w[noff + a] * scm)
                        fn = ka * depth  # B.8, on the master along the slave's outward normal
                        rmx = px - xm0
                        rmy = py - xm1
                        # relative velocity of the master's point to the slave's (B.12)
                        vrx = (vm0 - wm * rmy) - (vs0 - ws * dy) + lx0
                        vry = (vm1 + wm * rmx) - (vs1 + ws * dx) + lx1
                        vn = vrx * nwx + vry * nwy
                        key = direction * KEYBASE + a
                        q, found = find_old(old_key[p], n_old, q, key)
                        ox = old_ft[p, q, 0] if found else 0.0
                        oy = old_ft[p, q, 1] if found else 0.0
                        ftx, fty, ftz = shear_force(
                            found, ox, oy, 0.0, nwx, nwy, 0.0, vrx, vry, 0.0, vn, kta, dt, 0.0
                        )
                        ftx, fty, ftz, sl = coulomb(ftx, fty, ftz, mu * fn)  # B.15
                        if nn < cap:
                            new_key[p, nn] = key
                            new_ft[p, nn, 0] = ftx
                            new_ft[p, nn, 1] = fty
                        else:
                            overflow[0] = 1
                        nn += 1
                        Fx = fn * nwx + ftx  # elastic, on the master
                        Fy = fn * nwy + fty
                        tm_ = rmx * Fy - rmy * Fx  # B.10, B.17
                        ts_ = -(dx * Fy - dy * Fx)  # B.11, B.18
                        # the node's share of the pair's dashpot, k_a v_n n_a (scaled after the loop)
                        kvn = ka * vn
                        kv += kvn
                        Vx = kvn * nwx
                        Vy = kvn * nwy
                        tmv = rmx * Vy - rmy * Vx
                        tsv = -(dx * Vy - dy * Vx)
                        if direction == 0:
                            fjx -= Fx
                            fjy -= Fy
                            tqi += tm_
                            tqj += ts_
                            nrx -= ka * nwx
                            nry -= ka * nwy
                            vfx -= Vx
                            vfy -= Vy
                            vti += tmv
                            vtj += tsv
                        else:
                            fjx += Fx
                            fjy += Fy
                            tqj += tm_
                            tqi += ts_
                            nrx += ka * nwx
                            nry += ka * nwy
                            vfx += Vx
                            vfy += Vy
                            vtj += tmv
                            vti += tsv
                        cpx += fn * px
                        cpy += fn * py
                        cw += fn
                        ksum += ka
                        nc += 1
                        if sl:
                            nsl += 1
                        else:
                            ktsum += kta
                        en += node_energy(ka, depth) + shear_energy(ftx, fty, ftz, kta)
                fv = pair_dashpot(zeta, meff, ksum, cw, kv)
                fjx += fv * vfx
                fjy += fv * vfy
                tqi += fv * vti
                tqj += fv * vtj
        new_n[p] = min(nn, cap)
        out_f[p, 0] = fjx
        out_f[p, 1] = fjy
        out_ti[p, 0] = tqi
        out_tj[p, 0] = tqj
        if cw > 0.0:
            out_cp[p, 0] = cpx / cw
            out_cp[p, 1] = cpy / cw
        else:
            out_cp[p, 0] = 0.5 * (xi0 + xj0)
            out_cp[p, 1] = 0.5 * (xi1 + xj1)
        nrm = np.sqrt(nrx * nrx + nry * nry)
        if nrm > 0.0:
            out_nrm[p, 0] = nrx / nrm
            out_nrm[p, 1] = nry / nrm
        else:
            out_nrm[p, 0] = 0.0
            out_nrm[p, 1] = 0.0
        out_kn[p] = ksum
        out_kt[p] = ktsum
        out_nc[p] = nc
        out_nsl[p] = nsl
        out_en[p] = en
        out_dmax[p] = dmax
        out_nchk[p] = nchk
