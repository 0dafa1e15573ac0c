"""The 3D grain-pair kernel (see :mod:`rve.engine.pairs`: conventions, outputs)."""

from __future__ import annotations

import numba as nb
import numpy as np

from ..levelset import _bank_interp3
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
def pairs_3d(g, b, pr, cell, kb, old, new, out, overflow):
    """3D pair forces; the records as :func:`pairs_2d`."""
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
    spin0 = 0.5 * (L[2, 1] - L[1, 2])  # its angular velocity: the grains' omega is relative to it
    spin1 = 0.5 * (L[0, 2] - L[2, 0])
    spin2 = 0.5 * (L[1, 0] - L[0, 1])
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
        sh0 = h[0, 0] * ps[p, 0] + h[0, 1] * ps[p, 1] + h[0, 2] * ps[p, 2]
        sh1 = h[1, 0] * ps[p, 0] + h[1, 1] * ps[p, 1] + h[1, 2] * ps[p, 2]
        sh2 = h[2, 0] * ps[p, 0] + h[2, 1] * ps[p, 1] + h[2, 2] * ps[p, 2]
        xi = pos[i]
        xj0 = pos[j, 0] + sh0
        xj1 = pos[j, 1] + sh1
        xj2 = pos[j, 2] + sh2
        bx = xj0 - xi[0]
        by = xj1 - xi[1]
        bz = xj2 - xi[2]
        dist = np.sqrt(bx * bx + by * by + bz * bz)
        ti = tmpl[i]
        tj = tmpl[j]
        ri = t_radius[ti] * scale[i]
        rj = t_radius[tj] * scale[j]
        # accumulate straight into this pair's output rows (no allocation per pair)
        fj = out_f[p]
        tqi = out_ti[p]
        tqj = out_tj[p]
        cp = out_cp[p]
        nr = out_nrm[p]
        for a in range(3):
            fj[a] = 0.0
            tqi[a] = 0.0
            tqj[a] = 0.0
            cp[a] = 0.0
            nr[a] = 0.0
        nchk = 0
        cw = 0.0
        ksum = 0.0
        ktsum = 0.0
        nc = 0
        nsl = 0
        en = 0.0
        nn = 0
        dmax = 0.0
        if dist < ri + rj:
            kn = 2.0 * kn_g[i] * kn_g[j] / (kn_g[i] + kn_g[j])
            kt = 2.0 * kt_g[i] * kt_g[j] / (kt_g[i] + kt_g[j])
            mu = min(mu_g[i], mu_g[j])
            meff = mass[i] * mass[j] / (mass[i] + mass[j])
            n_old = old_n[p]
            q = 0
            if is_disc[ti] and is_disc[tj]:
                ri = disc_r[ti] * scale[i]
                rj = disc_r[tj] * scale[j]
                if dist < ri + rj and dist > 0.0:
                    nx = bx / dist
                    ny = by / dist
                    nz = bz / dist
                    delta = ri + rj - dist
                    dmax = delta
                    fn, ka = laws.pair_normal(law, kn, ri, rj, dist, 3)
                    kta = laws.tangential_stiffness(law, kt, ka, kn)
                    c = ri - 0.5 * delta
                    px = xi[0] + c * nx
                    py = xi[1] + c * ny
                    pz = xi[2] + c * nz
                    rix = px - xi[0]
                    riy = py - xi[1]
                    riz = pz - xi[2]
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
                    q, found = find_old(old_key[p], n_old, q, 0)
                    ox = old_ft[p, q, 0] if found else 0.0
                    oy = old_ft[p, q, 1] if found else 0.0
                    oz = old_ft[p, q, 2] if found else 0.0
                    # the contact's spin about n: the mean of the grains' (the tilt is in_plane's)
                    wn = 0.5 * ((wi0 + wj0) * nx + (wi1 + wj1) * ny + (wi2 + wj2) * nz)
                    ftx, fty, ftz = shear_force(found, ox, oy, oz, nx, ny, nz, vrx, vry, vrz, vn, kta, dt, wn)
                    ftx, fty, ftz, sl = coulomb(ftx, fty, ftz, mu * fn)
                    fnd = dashpot(fn, damping(zeta, meff, ka), vn)
                    new_key[p, 0] = 0
                    new_ft[p, 0, 0] = ftx
                    new_ft[p, 0, 1] = fty
                    new_ft[p, 0, 2] = ftz
                    nn = 1
                    fj[0] = fnd * nx + ftx
                    fj[1] = fnd * ny + fty
                    fj[2] = fnd * nz + ftz
                    tqj[0] = rjy * fj[2] - rjz * fj[1]
                    tqj[1] = rjz * fj[0] - rjx * fj[2]
                    tqj[2] = rjx * fj[1] - rjy * fj[0]
                    tqi[0] = -(riy * fj[2] - riz * fj[1])
                    tqi[1] = -(riz * fj[0] - rix * fj[2])
                    tqi[2] = -(rix * fj[1] - riy * fj[0])
                    cp[0] = px
                    cp[1] = py
                    cp[2] = pz
                    cw = 1.0
                    nr[0] = nx
                    nr[1] = ny
                    nr[2] = nz
                    ksum = ka
                    nc = 1
                    if sl:
                        nsl = 1
                    else:
                        ktsum = kta
                    en = laws.energy(law, fn, delta, 3) + shear_energy(ftx, fty, ftz, kta)
            else:
                kv = 0.0  # sum_a k_a v_n,a, and the viscous force and torques per unit factor
                vf0 = 0.0
                vf1 = 0.0
                vf2 = 0.0
                vi0 = 0.0
                vi1 = 0.0
                vi2 = 0.0
                vj0 = 0.0
                vj1 = 0.0
                vj2 = 0.0
                for direction in range(2):
                    if direction == 0:
                        m = i
                        s = j
                        xm0 = xi[0]
                        xm1 = xi[1]
                        xm2 = xi[2]
                        xs0 = xj0
                        xs1 = xj1
                        xs2 = xj2
                    else:
                        m = j
                        s = i
                        xm0 = xj0
                        xm1 = xj1
                        xm2 = xj2
                        xs0 = xi[0]
                        xs1 = xi[1]
                        xs2 = xi[2]
                    tm = tmpl[m]
                    tsl = tmpl[s]
                    scm = scale[m]
                    scs = scale[s]
                    rs = t_radius[tsl] * scs
                    rs2 = rs * rs
                    Rm = rot[m]
                    Rs = rot[s]
                    offs = phi_off[tsl]
                    gnx = phi_shape[tsl, 0]
                    gny = phi_shape[tsl, 1]
                    gnz = phi_shape[tsl, 2]
                    gox = phi_origin[tsl, 0]
                    goy = phi_origin[tsl, 1]
                    goz = phi_origin[tsl, 2]
                    gg = phi_spacing[tsl]
                    noff = node_off[tm]
                    ncnt = node_cnt[tm]
                    wm0 = omg[m, 0] + spin0
                    wm1 = omg[m, 1] + spin1
                    wm2 = omg[m, 2] + spin2
                    ws0 = omg[s, 0] + spin0
                    ws1 = omg[s, 1] + spin1
                    ws2 = omg[s, 2] + spin2
                    bms0 = xm0 - xs0
                    bms1 = xm1 - xs1
                    bms2 = xm2 - xs2
                    lx0 = L[0, 0] * bms0 + L[0, 1] * bms1 + L[0, 2] * bms2
                    lx1 = L[1, 0] * bms0 + L[1, 1] * bms1 + L[1, 2] * bms2
                    lx2 = L[2, 0] * bms0 + L[2, 1] * bms1 + L[2, 2] * bms2
                    # quick reject of the master's nodes against the slave's bounding sphere,
                    # in the master's unscaled body frame (no transformation per rejected node)
                    ex = xs0 - xm0
                    ey = xs1 - xm1
                    ez = xs2 - xm2
                    cx = (Rm[0, 0] * ex + Rm[1, 0] * ey + Rm[2, 0] * ez) / scm
                    cy = (Rm[0, 1] * ex + Rm[1, 1] * ey + Rm[2, 1] * ez) / scm
                    cz = (Rm[0, 2] * ex + Rm[1, 2] * ey + Rm[2, 2] * ez) / scm
                    rsb2 = rs2 / (scm * scm)
                    for a in range(ncnt):
                        b0 = node_flat[noff + a, 0]
                        b1 = node_flat[noff + a, 1]
                        b2 = node_flat[noff + a, 2]
                        if (b0 - cx) * (b0 - cx) + (b1 - cy) * (b1 - cy) + (b2 - cz) * (b2 - cz) > rsb2:
                            continue
                        n0 = b0 * scm
                        n1 = b1 * scm
                        n2 = b2 * scm
                        px = xm0 + Rm[0, 0] * n0 + Rm[0, 1] * n1 + Rm[0, 2] * n2
                        py = xm1 + Rm[1, 0] * n0 + Rm[1, 1] * n1 + Rm[1, 2] * n2
                        pz = xm2 + Rm[2, 0] * n0 + Rm[2, 1] * n1 + Rm[2, 2] * n2
                        dx = px - xs0
                        dy = py - xs1
                        dz = pz - xs2
                        lxx = (Rs[0, 0] * dx + Rs[1, 0] * dy + Rs[2, 0] * dz) / scs
                        lyy = (Rs[0, 1] * dx + Rs[1, 1] * dy + Rs[2, 1] * dz) / scs
                        lzz = (Rs[0, 2] * dx + Rs[1, 2] * dy + Rs[2, 2] * dz) / scs
                        nchk += 1
                        phi, gx, gy, gz = _bank_interp3(
                            phi_flat, offs, gnx, gny, gnz, gox, goy, goz, gg, lxx, lyy, lzz
                        )
                        if phi >= 0.0:
                            continue
                        gn = np.sqrt(gx * gx + gy * gy + gz * gz)
                        if gn == 0.0:
                            continue
                        depth = -phi * scs
                        if depth > dmax:
                            dmax = depth
                        nwx = (Rs[0, 0] * gx + Rs[0, 1] * gy + Rs[0, 2] * gz) / gn
                        nwy = (Rs[1, 0] * gx + Rs[1, 1] * gy + Rs[1, 2] * gz) / gn
                        nwz = (Rs[2, 0] * gx + Rs[2, 1] * gy + Rs[2, 2] * gz) / gn
                        ka, kta = laws.node_stiffness(law, kn, kt, 0.5 * node_w[noff + a] * scm * scm)
                        fn = ka * depth
                        rmx = px - xm0
                        rmy = py - xm1
                        rmz = pz - xm2
                        vrx = (vel[m, 0] + wm1 * rmz - wm2 * rmy) - (vel[s, 0] + ws1 * dz - ws2 * dy) + lx0
                        vry = (vel[m, 1] + wm2 * rmx - wm0 * rmz) - (vel[s, 1] + ws2 * dx - ws0 * dz) + lx1
                        vrz = (vel[m, 2] + wm0 * rmy - wm1 * rmx) - (vel[s, 2] + ws0 * dy - ws1 * dx) + lx2
                        vn = vrx * nwx + vry * nwy + vrz * nwz
                        key = direction * KEYBASE + a
                        q, found = find_old(old_key[p], n_old, q, key)
                        ox = old_ft[p, q, 0] if found else 0.0
                        oy = old_ft[p, q, 1] if found else 0.0
                        oz = old_ft[p, q, 2] if found else 0.0
                        wn = 0.5 * ((wm0 + ws0) * nwx + (wm1 + ws1) * nwy + (wm2 + ws2) * nwz)
                        ftx, fty, ftz = shear_force(
                            found, ox, oy, oz, nwx, nwy, nwz, vrx, vry, vrz, vn, kta, dt, wn
                        )
                        ftx, fty, ftz, sl = coulomb(ftx, fty, ftz, mu * fn)
                        if nn < cap:
                            new_key[p, nn] = key
                            new_ft[p, nn, 0] = ftx
                            new_ft[p, nn, 1] = fty
                            new_ft[p, nn, 2] = ftz
                        else:
                            overflow[0] = 1
                        nn += 1
                        Fx = fn * nwx + ftx  # elastic, on the master
                        Fy = fn * nwy + fty
                        Fz = fn * nwz + ftz
                        kvn = ka * vn  # the node's share of the pair's dashpot (scaled after the loop)
                        kv += kvn
                        Vx = kvn * nwx
                        Vy = kvn * nwy
                        Vz = kvn * nwz
                        sgn = -1.0 if direction == 0 else 1.0
                        fj[0] += sgn * Fx
                        fj[1] += sgn * Fy
                        fj[2] += sgn * Fz
                        vf0 += sgn * Vx
                        vf1 += sgn * Vy
                        vf2 += sgn * Vz
                        nr[0] += sgn * ka * nwx
                        nr[1] += sgn * ka * nwy
                        nr[2] += sgn * ka * nwz
                        tmx = rmy * Fz - rmz * Fy
                        tmy = rmz * Fx - rmx * Fz
                        tmz = rmx * Fy - rmy * Fx
                        tsx = -(dy * Fz - dz * Fy)
                        tsy = -(dz * Fx - dx * Fz)
                        tsz = -(dx * Fy - dy * Fx)
                        vmx = rmy * Vz - rmz * Vy
                        vmy = rmz * Vx - rmx * Vz
                        vmz = rmx * Vy - rmy * Vx
                        vsx = -(dy * Vz - dz * Vy)
                        vsy = -(dz * Vx - dx * Vz)
                        vsz = -(dx * Vy - dy * Vx)
                        if direction == 0:
                            tqi[0] += tmx
                            tqi[1] += tmy
                            tqi[2] += tmz
                            tqj[0] += tsx
                            tqj[1] += tsy
                            tqj[2] += tsz
                            vi0 += vmx
                            vi1 += vmy
                            vi2 += vmz
                            vj0 += vsx
                            vj1 += vsy
                            vj2 += vsz
                        else:
                            tqj[0] += tmx
                            tqj[1] += tmy
                            tqj[2] += tmz
                            tqi[0] += tsx
                            tqi[1] += tsy
                            tqi[2] += tsz
                            vj0 += vmx
                            vj1 += vmy
                            vj2 += vmz
                            vi0 += vsx
                            vi1 += vsy
                            vi2 += vsz
                        cp[0] += fn * px
                        cp[1] += fn * py
                        cp[2] += fn * pz
                        cw += fn
                        ksum += ka
                        nc += 1
                        if sl:
                            nsl += 1
                        else:
                            ktsum += kta
                        en += node_energy(ka, depth) + shear_energy(ftx, fty, ftz, kta)
                fv = pair_dashpot(zeta, meff, ksum, cw, kv)
                fj[0] += fv * vf0
                fj[1] += fv * vf1
                fj[2] += fv * vf2
                tqi[0] += fv * vi0
                tqi[1] += fv * vi1
                tqi[2] += fv * vi2
                tqj[0] += fv * vj0
                tqj[1] += fv * vj1
                tqj[2] += fv * vj2
        new_n[p] = min(nn, cap)
        nrm = np.sqrt(nr[0] * nr[0] + nr[1] * nr[1] + nr[2] * nr[2])
        for a in range(3):
            if cw > 0.0:
                cp[a] = cp[a] / cw
            nr[a] = nr[a] / nrm if nrm > 0.0 else 0.0
        if cw == 0.0:
            cp[0] = 0.5 * (xi[0] + xj0)
            cp[1] = 0.5 * (xi[1] + xj1)
            cp[2] = 0.5 * (xi[2] + xj2)
        out_nchk[p] = nchk
        out_kn[p] = ksum
        out_kt[p] = ktsum
        out_nc[p] = nc
        out_nsl[p] = nsl
        out_en[p] = en
        out_dmax[p] = dmax


# Serial twins of the kernels: for the small systems of an FE² Gauss point (a few hundred grains)
