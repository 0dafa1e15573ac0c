"""Rigid planar walls: the wall data and the grain-wall contact kernel.

Walls are infinite planes ``(x - point) . normal = 0`` whose normal points into the granular
domain. Each wall is position-controlled (a prescribed velocity) or force-controlled (a servo:
the wall's normal velocity is ``gain * (F_target - F_wall)``, with ``F_wall`` the normal force
the grains exert on it, positive when pushing the wall out). Walls are frictional (their own
``mu``), use the same force law as grain pairs (:mod:`rve.engine.laws`; the dashpot of a
level-set grain's nodes on a wall is the grain-wall pair's, shared among them), and keep per-node
shear history.
"""

from __future__ import annotations

from dataclasses import dataclass

import numba as nb
import numpy as np

from .._jit import serial_twin
from . import laws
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


@dataclass
class Wall:
    """One rigid plane. ``velocity`` is used when ``target_force`` is None."""

    point: np.ndarray
    normal: np.ndarray
    velocity: np.ndarray | None = None
    target_force: float | None = None
    gain: float = 0.0
    kn: float | None = None
    kt: float | None = None
    mu: float = 0.0
    name: str = ""

    def __post_init__(self):
        self.point = np.asarray(self.point, dtype=np.float64).copy()
        nrm = np.asarray(self.normal, dtype=np.float64)
        ln = np.linalg.norm(nrm)
        if not ln > 0:
            raise ValueError(f"wall {self.name!r}.normal: {self.normal!r}; allowed: a non-zero vector")
        self.normal = nrm / ln
        if self.point.shape != self.normal.shape:
            raise ValueError(
                f"wall {self.name!r}.point: shape {self.point.shape} differs from normal's "
                f"{self.normal.shape}"
            )
        self.velocity = (
            np.zeros_like(self.point)
            if self.velocity is None
            else np.asarray(self.velocity, dtype=np.float64).copy()
        )
        if self.target_force is not None and not self.gain > 0:
            raise ValueError(
                f"wall {self.name!r}.gain: {self.gain!r}; allowed: > 0 for a force-controlled wall"
            )
        if self.mu < 0:
            raise ValueError(f"wall {self.name!r}.mu: {self.mu!r}; allowed: >= 0")


@nb.njit(cache=True, parallel=True)
def walls(g, b, w, kb, old, new, out, overflow):
    """Grain-wall contacts, one grain per thread. Records: g Grains, b Bank, w WallSet, kb Knobs,
    old/new History (n, nw, cap), out WallOut (out_f (n, nw, dim) is the force on the grain)."""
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
    node_flat = b.node_flat
    node_w = b.node_weight
    node_off = b.node_offset
    node_cnt = b.node_count
    wpt = w.point
    wnrm = w.normal
    wvel = w.velocity
    wkn = w.kn
    wkt = w.kt
    wmu = w.mu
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
    out_t = out.t
    out_kn = out.kn
    out_nc = out.nc
    out_nsl = out.nsl
    out_en = out.en
    n, dim = pos.shape
    nw = wpt.shape[0]
    cap = new_key.shape[2]
    rdim = 1 if dim == 2 else 3
    for gi in nb.prange(n):
        t = tmpl[gi]
        sc = scale[gi]
        p = np.zeros(3)
        vr = np.zeros(3)
        for k in range(nw):
            for a in range(dim):
                out_f[gi, k, a] = 0.0
            for a in range(rdim):
                out_t[gi, k, a] = 0.0
            out_kn[gi, k] = 0.0
            out_nc[gi, k] = 0
            out_nsl[gi, k] = 0
            out_en[gi, k] = 0.0
            new_n[gi, k] = 0
            gap = 0.0
            for a in range(dim):
                gap += (pos[gi, a] - wpt[k, a]) * wnrm[k, a]
            if gap > t_radius[t] * sc:
                continue
            kn = 2.0 * kn_g[gi] * wkn[k] / (kn_g[gi] + wkn[k])
            kt = 2.0 * kt_g[gi] * wkt[k] / (kt_g[gi] + wkt[k])
            mu = min(mu_g[gi], wmu[k])
            n_old = old_n[gi, k]
            q = 0
            nn = 0
            disc = is_disc[t]
            ncnt = 1 if disc else node_cnt[t]
            kv = 0.0  # level-set nodes: sum_a k_a v_n,a, sum_a k_a delta_a, sum_a k_a v_n,a r_a
            fsum = 0.0
            kr0 = 0.0
            kr1 = 0.0
            kr2 = 0.0
            for a in range(ncnt):
                if disc:
                    r = disc_r[t] * sc
                    depth = r - gap
                    if depth <= 0.0:
                        continue
                    for c in range(dim):
                        p[c] = pos[gi, c] - (r - 0.5 * depth) * wnrm[k, c]
                    fn, ka = laws.wall_normal(law, kn, r, depth, dim)
                    kta = laws.tangential_stiffness(law, kt, ka, kn)
                else:
                    off = node_off[t] + a
                    for c in range(dim):
                        acc = pos[gi, c]
                        for e in range(dim):
                            acc += rot[gi, c, e] * node_flat[off, e] * sc
                        p[c] = acc
                    d = 0.0
                    for c in range(dim):
                        d += (p[c] - wpt[k, c]) * wnrm[k, c]
                    if d >= 0.0:
                        continue
                    depth = -d
                    ka, kta = laws.node_stiffness(law, kn, kt, node_w[off] * (sc if dim == 2 else sc * sc))
                    fn = ka * depth
                # velocity of the grain's material point relative to the wall
                r0 = p[0] - pos[gi, 0]
                r1 = p[1] - pos[gi, 1]
                r2 = p[2] - pos[gi, 2] if dim == 3 else 0.0
                if dim == 2:
                    vr[0] = vel[gi, 0] - omg[gi, 0] * r1 - wvel[k, 0]
                    vr[1] = vel[gi, 1] + omg[gi, 0] * r0 - wvel[k, 1]
                    vr[2] = 0.0
                else:
                    vr[0] = vel[gi, 0] + omg[gi, 1] * r2 - omg[gi, 2] * r1 - wvel[k, 0]
                    vr[1] = vel[gi, 1] + omg[gi, 2] * r0 - omg[gi, 0] * r2 - wvel[k, 1]
                    vr[2] = vel[gi, 2] + omg[gi, 0] * r1 - omg[gi, 1] * r0 - wvel[k, 2]
                nx = wnrm[k, 0]
                ny = wnrm[k, 1]
                nz = wnrm[k, 2] if dim == 3 else 0.0
                vn = vr[0] * nx + vr[1] * ny + vr[2] * nz
                key = a
                q, found = find_old(old_key[gi, k], n_old, q, key)
                ox = old_ft[gi, k, q, 0] if found else 0.0
                oy = old_ft[gi, k, q, 1] if found else 0.0
                oz = old_ft[gi, k, q, 2] if found and dim == 3 else 0.0
                ftx, fty, ftz = shear_force(
                    found, ox, oy, oz, nx, ny, nz, vr[0], vr[1], vr[2], vn, kta, dt, 0.0
                )
                ftx, fty, ftz, sl = coulomb(ftx, fty, ftz, mu * fn)
                if disc:
                    fnd = dashpot(fn, damping(zeta, mass[gi], ka), vn)
                else:  # the node's share of the grain-wall dashpot, added after the loop
                    fnd = fn
                    kvn = ka * vn
                    kv += kvn
                    fsum += fn
                    kr0 += kvn * r0
                    kr1 += kvn * r1
                    kr2 += kvn * r2
                if nn < cap:
                    new_key[gi, k, nn] = key
                    new_ft[gi, k, nn, 0] = ftx
                    new_ft[gi, k, nn, 1] = fty
                    if dim == 3:
                        new_ft[gi, k, nn, 2] = ftz
                else:
                    overflow[0] = 1
                nn += 1
                F0 = fnd * nx + ftx
                F1 = fnd * ny + fty
                F2 = fnd * nz + ftz
                out_f[gi, k, 0] += F0
                out_f[gi, k, 1] += F1
                if dim == 3:
                    out_f[gi, k, 2] += F2
                    out_t[gi, k, 0] += r1 * F2 - r2 * F1
                    out_t[gi, k, 1] += r2 * F0 - r0 * F2
                    out_t[gi, k, 2] += r0 * F1 - r1 * F0
                else:
                    out_t[gi, k, 0] += r0 * F1 - r1 * F0
                out_kn[gi, k] += ka
                out_nc[gi, k] += 1
                if sl:
                    out_nsl[gi, k] += 1
                if disc:
                    out_en[gi, k] += laws.energy(law, fn, depth, dim) + shear_energy(ftx, fty, ftz, kta)
                else:
                    out_en[gi, k] += node_energy(ka, depth) + shear_energy(ftx, fty, ftz, kta)
            if not disc and nn > 0:
                fv = pair_dashpot(zeta, mass[gi], out_kn[gi, k], fsum, kv)
                nx = wnrm[k, 0]
                ny = wnrm[k, 1]
                nz = wnrm[k, 2] if dim == 3 else 0.0
                out_f[gi, k, 0] += fv * kv * nx
                out_f[gi, k, 1] += fv * kv * ny
                if dim == 3:
                    out_f[gi, k, 2] += fv * kv * nz
                    out_t[gi, k, 0] += fv * (kr1 * nz - kr2 * ny)
                    out_t[gi, k, 1] += fv * (kr2 * nx - kr0 * nz)
                    out_t[gi, k, 2] += fv * (kr0 * ny - kr1 * nx)
                else:
                    out_t[gi, k, 0] += fv * (kr0 * ny - kr1 * nx)
            new_n[gi, k] = min(nn, cap)


walls_serial = serial_twin(walls, "walls_serial")
