"""Boundaries: rigid planar walls and the periodic cell.

Walls are infinite planes ``(x - point) . normal = 0`` whose normal points into the granular
domain. Each wall is position-controlled (a prescribed velocity) or force-controlled (a servo:
the wall's normal velocity is ``gain * (F_target - F_wall)``, with ``F_wall`` the normal force
the grains exert on it, positive when pushing the wall out). Walls are frictional (their own
``mu``), use the same force law as grain pairs, and keep per-node shear history.

The periodic cell is a parallelepiped ``h`` (columns are the cell vectors) deformed by a
velocity gradient ``L``: ``h' = L h`` (see :mod:`rve.integrate` for the affine remap).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numba as nb
import numpy as np

from ._jit import serial_twin

from .contact import LAW_NODE, LAW_VOLUMETRIC, _rotate_into_plane3, _wall_normal_force, _disc_energy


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
            raise ValueError(f"wall {self.name!r}.point: shape {self.point.shape} differs from normal's {self.normal.shape}")
        self.velocity = np.zeros_like(self.point) if self.velocity is None else np.asarray(self.velocity, dtype=np.float64).copy()
        if self.target_force is not None and not self.gain > 0:
            raise ValueError(f"wall {self.name!r}.gain: {self.gain!r}; allowed: > 0 for a force-controlled wall")
        if self.mu < 0:
            raise ValueError(f"wall {self.name!r}.mu: {self.mu!r}; allowed: >= 0")


@nb.njit(cache=True, parallel=True)
def _walls(pos, vel, omg, rot, tmpl, scale, mass, kn_g, kt_g, mu_g, is_disc, disc_r, t_radius,
           node_flat, node_w, node_off, node_cnt,
           wpt, wnrm, wvel, wkn, wkt, wmu, law, zeta, dt,
           old_n, old_key, old_ft, new_n, new_key, new_ft,
           out_f, out_t, out_kn, out_nc, out_nsl, out_en, overflow):
    """Grain-wall contacts, one grain per thread. out_f (n, nw, dim) is the force on the grain."""
    n, dim = pos.shape
    nw = wpt.shape[0]
    cap = new_key.shape[2]
    rdim = 1 if dim == 2 else 3
    for g in nb.prange(n):
        t = tmpl[g]
        sc = scale[g]
        p = np.zeros(3)
        vr = np.zeros(3)
        for w in range(nw):
            for a in range(dim):
                out_f[g, w, a] = 0.0
            for a in range(rdim):
                out_t[g, w, a] = 0.0
            out_kn[g, w] = 0.0
            out_nc[g, w] = 0
            out_nsl[g, w] = 0
            out_en[g, w] = 0.0
            new_n[g, w] = 0
            gap = 0.0
            for a in range(dim):
                gap += (pos[g, a] - wpt[w, a]) * wnrm[w, a]
            if gap > t_radius[t] * sc:
                continue
            kn = 2.0 * kn_g[g] * wkn[w] / (kn_g[g] + wkn[w])
            kt = 2.0 * kt_g[g] * wkt[w] / (kt_g[g] + wkt[w])
            mu = min(mu_g[g], wmu[w])
            n_old = old_n[g, w]
            q = 0
            nn = 0
            disc = is_disc[t]
            ncnt = 1 if disc else node_cnt[t]
            for a in range(ncnt):
                if disc:
                    r = disc_r[t] * sc
                    depth = r - gap
                    if depth <= 0.0:
                        continue
                    for b in range(dim):
                        p[b] = pos[g, b] - (r - 0.5 * depth) * wnrm[w, b]
                    fn, ka = _wall_normal_force(law, kn, r, depth, dim)
                    kta = kt if law != LAW_VOLUMETRIC else kt * ka / kn
                else:
                    off = node_off[t] + a
                    for b in range(dim):
                        acc = pos[g, b]
                        for c in range(dim):
                            acc += rot[g, b, c] * node_flat[off, c] * sc
                        p[b] = acc
                    d = 0.0
                    for b in range(dim):
                        d += (p[b] - wpt[w, b]) * wnrm[w, b]
                    if d >= 0.0:
                        continue
                    depth = -d
                    if law == LAW_NODE:
                        ka = kn
                        kta = kt
                    else:
                        wa = node_w[off] * (sc if dim == 2 else sc * sc)
                        ka = kn * wa
                        kta = kt * wa
                    fn = ka * depth
                # velocity of the grain's material point relative to the wall
                r0 = p[0] - pos[g, 0]
                r1 = p[1] - pos[g, 1]
                r2 = p[2] - pos[g, 2] if dim == 3 else 0.0
                if dim == 2:
                    vr[0] = vel[g, 0] - omg[g, 0] * r1 - wvel[w, 0]
                    vr[1] = vel[g, 1] + omg[g, 0] * r0 - wvel[w, 1]
                    vr[2] = 0.0
                else:
                    vr[0] = vel[g, 0] + omg[g, 1] * r2 - omg[g, 2] * r1 - wvel[w, 0]
                    vr[1] = vel[g, 1] + omg[g, 2] * r0 - omg[g, 0] * r2 - wvel[w, 1]
                    vr[2] = vel[g, 2] + omg[g, 0] * r1 - omg[g, 1] * r0 - wvel[w, 2]
                nx = wnrm[w, 0]
                ny = wnrm[w, 1]
                nz = wnrm[w, 2] if dim == 3 else 0.0
                vn = vr[0] * nx + vr[1] * ny + vr[2] * nz
                key = a
                ftx = 0.0
                fty = 0.0
                ftz = 0.0
                while q < n_old and old_key[g, w, q] < key:
                    q += 1
                if q < n_old and old_key[g, w, q] == key:
                    ftx, fty, ftz = _rotate_into_plane3(old_ft[g, w, q, 0], old_ft[g, w, q, 1],
                                                        old_ft[g, w, q, 2] if dim == 3 else 0.0, nx, ny, nz)
                ftx -= kta * (vr[0] - vn * nx) * dt
                fty -= kta * (vr[1] - vn * ny) * dt
                ftz -= kta * (vr[2] - vn * nz) * dt
                ftm = np.sqrt(ftx * ftx + fty * fty + ftz * ftz)
                fmax = mu * fn
                sl = False
                if ftm > fmax:
                    if ftm > 0.0:
                        ftx *= fmax / ftm
                        fty *= fmax / ftm
                        ftz *= fmax / ftm
                    sl = True
                fnd = fn - 2.0 * zeta * np.sqrt(mass[g] * ka) * vn
                if fnd < 0.0:
                    fnd = 0.0
                if nn < cap:
                    new_key[g, w, nn] = key
                    new_ft[g, w, nn, 0] = ftx
                    new_ft[g, w, nn, 1] = fty
                    if dim == 3:
                        new_ft[g, w, nn, 2] = ftz
                else:
                    overflow[0] = 1
                nn += 1
                F0 = fnd * nx + ftx
                F1 = fnd * ny + fty
                F2 = fnd * nz + ftz
                out_f[g, w, 0] += F0
                out_f[g, w, 1] += F1
                if dim == 3:
                    out_f[g, w, 2] += F2
                    out_t[g, w, 0] += r1 * F2 - r2 * F1
                    out_t[g, w, 1] += r2 * F0 - r0 * F2
                    out_t[g, w, 2] += r0 * F1 - r1 * F0
                else:
                    out_t[g, w, 0] += r0 * F1 - r1 * F0
                out_kn[g, w] += ka
                out_nc[g, w] += 1
                if sl:
                    out_nsl[g, w] += 1
                if disc:
                    out_en[g, w] += _disc_energy(law, fn, depth, dim) + 0.5 * (ftx * ftx + fty * fty + ftz * ftz) / kta
                else:
                    out_en[g, w] += 0.5 * ka * depth * depth + 0.5 * (ftx * ftx + fty * fty + ftz * ftz) / kta
            new_n[g, w] = min(nn, cap)


@dataclass
class PeriodicCell:
    """Parallelepiped cell ``h`` (columns = cell vectors) with a velocity gradient ``L``.

    ``periodic`` per axis: False along an axis bounded by walls (then ``h`` there only serves the
    neighbour search and its column should span the walls).
    """

    h: np.ndarray
    L: np.ndarray | None = None
    periodic: tuple = field(default=None)

    def __post_init__(self):
        self.h = np.array(self.h, dtype=np.float64)
        dim = self.h.shape[0]
        if self.h.shape not in ((2, 2), (3, 3)):
            raise ValueError(f"cell.h: shape {self.h.shape}; allowed: (2, 2) or (3, 3)")
        if not np.linalg.det(self.h) > 0:
            raise ValueError("cell.h: determinant <= 0; allowed: a right-handed, non-degenerate cell")
        self.L = np.zeros((dim, dim)) if self.L is None else np.array(self.L, dtype=np.float64)
        if self.periodic is None:
            self.periodic = (True,) * dim
        self.periodic = tuple(bool(p) for p in self.periodic)
        if len(self.periodic) != dim:
            raise ValueError(f"cell.periodic: {self.periodic}; allowed: {dim} booleans")

    @property
    def dim(self) -> int:
        return self.h.shape[0]

    @property
    def volume(self) -> float:
        return float(np.linalg.det(self.h))


_walls_serial = serial_twin(_walls, "_walls_serial")
