"""The parts of the contact law that every law shares (thesis B.12-B.15), one function each.

Every kernel (disc and level-set branches of the 2D and 3D pair kernels, the wall kernel) calls
these; vectors have three components (the 2D kernels pass 0 for z, which leaves every 2D value
bit for bit what a two-component formula gives).

find_old          the contact's shear force of the previous step, by its history key (B.14)
in_plane          that force rotated into the current tangent plane, its magnitude kept (B.14's Z)
twist             a shear force turned about the normal by the contact's spin (3D)
shear_force       history in the plane (and twisted) plus the increment -k_t v_t dt (B.13-B.14)
coulomb           the cap |f_t| <= mu f_n (B.15); returns whether the contact slides
damping           the normal dashpot's coefficient 2 zeta sqrt(m_eff k) of a contact of stiffness k
dashpot           the normal force with the dashpot, never pulling: max(f_n - c v_n, 0)
pair_dashpot      the dashpot of a multi-node (level-set) contact, shared among its nodes
shear_energy      the energy of the tangential spring, |f_t|^2 / (2 k_t)
node_energy       the energy of a level-set node's normal spring, k delta^2 / 2
"""

from __future__ import annotations

import numba as nb
import numpy as np


@nb.njit(cache=True, inline="always")
def find_old(keys, n_old, q, key):
    """Advance the merge pointer q over sorted old keys; return (q, found)."""
    while q < n_old and keys[q] < key:
        q += 1
    return q, (q < n_old and keys[q] == key)


@nb.njit(cache=True, inline="always")
def in_plane(ox, oy, oz, nx, ny, nz):
    """Shear history rotated into the plane normal to n, keeping its magnitude (B.14's Z)."""
    mag = np.sqrt(ox * ox + oy * oy + oz * oz)
    dn = ox * nx + oy * ny + oz * nz
    tx = ox - dn * nx
    ty = oy - dn * ny
    tz = oz - dn * nz
    m2 = np.sqrt(tx * tx + ty * ty + tz * tz)
    if m2 > 0.0:
        f = mag / m2
        return tx * f, ty * f, tz * f
    return 0.0, 0.0, 0.0


@nb.njit(cache=True, inline="always")
def twist(ftx, fty, ftz, nx, ny, nz, angle):
    """f_t turned by ``angle`` about n (f_t in the plane normal to n): the contact's own spin."""
    c = np.cos(angle)
    s = np.sin(angle)
    return (
        c * ftx + s * (ny * ftz - nz * fty),
        c * fty + s * (nz * ftx - nx * ftz),
        c * ftz + s * (nx * fty - ny * ftx),
    )


@nb.njit(cache=True, inline="always")
def shear_force(found, ox, oy, oz, nx, ny, nz, vrx, vry, vrz, vn, kta, dt, wn):
    """Tangential spring force on the contact's first body: the old force (if found) in the new
    tangent plane (B.14) and turned by wn dt about n, wn the normal component of the pair's mean
    angular velocity (3D; 0 in 2D), minus k_t times the tangential relative displacement v_t dt
    (B.13-B.14)."""
    ftx = 0.0
    fty = 0.0
    ftz = 0.0
    if found:
        ftx, fty, ftz = in_plane(ox, oy, oz, nx, ny, nz)
        if wn != 0.0:
            ftx, fty, ftz = twist(ftx, fty, ftz, nx, ny, nz, wn * dt)
    ftx -= kta * (vrx - vn * nx) * dt
    fty -= kta * (vry - vn * ny) * dt
    ftz -= kta * (vrz - vn * nz) * dt
    return ftx, fty, ftz


@nb.njit(cache=True, inline="always")
def coulomb(ftx, fty, ftz, fmax):
    """(f_t capped at fmax = mu f_n, sliding?) (B.15)."""
    ftm = np.sqrt(ftx * ftx + fty * fty + ftz * ftz)
    sl = False
    if ftm > fmax:
        if ftm > 0.0:
            ftx *= fmax / ftm
            fty *= fmax / ftm
            ftz *= fmax / ftm
        sl = True
    return ftx, fty, ftz, sl


@nb.njit(cache=True, inline="always")
def damping(zeta, meff, k):
    """Coefficient of the normal dashpot of damping ratio zeta on a contact of stiffness k."""
    return 2.0 * zeta * np.sqrt(meff * k)


@nb.njit(cache=True, inline="always")
def dashpot(fn, c, vn):
    """Normal force with the dashpot (vn < 0 approaching), clipped so that it never pulls."""
    fnd = fn - c * vn
    if fnd < 0.0:
        fnd = 0.0
    return fnd


@nb.njit(cache=True, inline="always")
def shear_energy(ftx, fty, ftz, kta):
    return 0.5 * (ftx * ftx + fty * fty + ftz * ftz) / kta


@nb.njit(cache=True, inline="always")
def node_energy(ka, depth):
    return 0.5 * ka * depth * depth


@nb.njit(cache=True, inline="always")
def pair_dashpot(zeta, meff, ksum, fsum, kvsum):
    """The factor f by which the viscous force of a multi-node contact is f sum_a k_a v_n,a n_a.

    The pair's dashpot c = 2 zeta sqrt(m_eff K), K = sum_a k_a its normal stiffness, is shared
    among the nodes in proportion to their stiffness, c_a = c k_a / K, so that the damping ratio
    (the restitution) of a level-set contact is the pair's at every resolution, as for a disc
    pair. The pair's normal force fsum - c sum_a (k_a / K) v_n,a (fsum = sum_a k_a delta_a) never
    pulls: where it would, the viscous part is scaled down to cancel the elastic one.
    kvsum = sum_a k_a v_n,a (v_n < 0 approaching)."""
    if ksum <= 0.0 or zeta <= 0.0:
        return 0.0
    g = 2.0 * zeta * np.sqrt(meff / ksum)
    if g * kvsum > fsum:
        g = fsum / kvsum
    return -g
