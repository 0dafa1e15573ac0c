"""Explicit time integration (thesis Section B.7) and the critical time step.

Leapfrog (central differences): velocities live at half steps, positions at whole steps.

* 2D: x and the rotation angle theta; omega_z += tau / I_zz dt, theta += (omega_z + s) dt with s
  the spin of the cell's affine motion (below).
* 3D: orientation as a unit quaternion q (body -> world, scalar first). The angular momentum L
  (world frame) is advanced by the torque; the angular velocity is
  ``omega = R I_body^-1 R^T L``, which is correct for a full (non-spherical, non-diagonal)
  body-frame inertia. The orientation is advanced with the rotation exp(omega_{1/2} dt), where the
  half-step orientation that defines omega_{1/2} is found by a few fixed-point iterations (an
  implicit midpoint rule for the free rigid body; second order, time-reversible).

Periodic cells: velocities are fluctuations about the affine field ``L x``. Over a step the
affine motion is the exact flow of the constant velocity gradient, F = exp(L dt): positions move
as ``x <- F x + v dt``, the cell as ``h <- F h`` (the affine remap); the fluctuating velocities
turn with the spin W = (L - L^T) / 2 of the step, ``v <- exp(W dt) v``, and the angular
velocities are relative to W's angular velocity s (W x = s x x): the orientations turn by
omega + s, and the contact kernels add s to both grains. So a rigid rotation of the cell rotates
the whole motion (objectivity; exact in 2D and for spheres). ``affine_maps`` computes F and
exp(W dt).

Damping knobs (thesis Table 3.1 names them): Cundall local damping ``alpha`` (force components
reduced by alpha |F| against the velocity) and mass-proportional global damping ``c`` [1/s]
(``F -= c m v``).
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

from .._jit import serial_twin


@nb.njit(cache=True, inline="always")
def _damp(f, v, m, alpha, cglob):
    f = f - cglob * m * v
    if alpha > 0.0 and v != 0.0:
        f -= alpha * abs(f) * np.sign(v)
    return f


@nb.njit(cache=True, parallel=True)
def leapfrog_2d(g, cell, kb):
    """One leapfrog step in 2D (records Grains, CellRec, Knobs). g.izz: (n,) I_zz; g.dof_free:
    (n, 3) bool (x, y, theta)."""
    pos = g.pos
    vel = g.vel
    ang = g.orient
    omg = g.omega
    force = g.force
    torque = g.torque
    mass = g.mass
    inertia = g.izz
    dof_free = g.dof_free
    gravity = kb.gravity
    F = cell.F
    R = cell.R
    spin = 0.5 * (cell.L[1, 0] - cell.L[0, 1])  # the step's affine spin: omega is relative to it
    dt = kb.dt
    alpha = kb.alpha
    cglob = kb.cglob
    n = pos.shape[0]
    for k in nb.prange(n):
        m = mass[k]
        x0 = pos[k, 0]
        x1 = pos[k, 1]
        for a in range(2):
            if dof_free[k, a]:
                f = _damp(force[k, a] + gravity[a] * m, vel[k, a], m, alpha, cglob)
                vel[k, a] += f / m * dt
        if dof_free[k, 0] and dof_free[k, 1]:
            v0 = vel[k, 0]
            v1 = vel[k, 1]
            vel[k, 0] = R[0, 0] * v0 + R[0, 1] * v1
            vel[k, 1] = R[1, 0] * v0 + R[1, 1] * v1
        if dof_free[k, 2]:
            t = _damp(torque[k, 0], omg[k, 0], inertia[k], alpha, cglob)
            omg[k, 0] += t / inertia[k] * dt
        ang[k, 0] += (omg[k, 0] + spin) * dt
        pos[k, 0] = F[0, 0] * x0 + F[0, 1] * x1 + vel[k, 0] * dt
        pos[k, 1] = F[1, 0] * x0 + F[1, 1] * x1 + vel[k, 1] * dt


@nb.njit(cache=True)
def expm(A, out):
    """out <- exp(A) of a small square matrix: Taylor series to round-off on A / 2^s with
    |A / 2^s| <= 1/2, then s squarings. Exact to round-off for the step maps here (|A| << 1);
    exp of a skew matrix is a rotation to round-off."""
    n = A.shape[0]
    norm = 0.0
    for a in range(n):
        r = 0.0
        for b in range(n):
            r += abs(A[a, b])
        norm = max(norm, r)
    s = 0
    while norm > 0.5:
        norm *= 0.5
        s += 1
    B = A * (0.5**s)
    term = np.eye(n)
    out[:, :] = term
    for k in range(1, 30):
        term = term @ B / k
        out += term
        if np.abs(term).max() <= 1e-17 * np.abs(out).max():
            break
    for _ in range(s):
        out[:, :] = out @ out


@nb.njit(cache=True)
def affine_maps(L, dt, F, R):
    """The step's affine map F = exp(L dt) and the rotation R = exp(W dt), W = (L - L^T) / 2."""
    expm(L * dt, F)
    expm(0.5 * (L - L.T) * dt, R)


@nb.njit(cache=True, inline="always")
def _quat_to_matrix(q0, q1, q2, q3, R):
    R[0, 0] = 1.0 - 2.0 * (q2 * q2 + q3 * q3)
    R[0, 1] = 2.0 * (q1 * q2 - q0 * q3)
    R[0, 2] = 2.0 * (q1 * q3 + q0 * q2)
    R[1, 0] = 2.0 * (q1 * q2 + q0 * q3)
    R[1, 1] = 1.0 - 2.0 * (q1 * q1 + q3 * q3)
    R[1, 2] = 2.0 * (q2 * q3 - q0 * q1)
    R[2, 0] = 2.0 * (q1 * q3 - q0 * q2)
    R[2, 1] = 2.0 * (q2 * q3 + q0 * q1)
    R[2, 2] = 1.0 - 2.0 * (q1 * q1 + q2 * q2)


@nb.njit(cache=True, inline="always")
def _rotvec_quat(wx, wy, wz, t):
    """Quaternion of the rotation by angle |w| t about w."""
    a = np.sqrt(wx * wx + wy * wy + wz * wz) * t
    if a < 1e-300:
        return 1.0, 0.0, 0.0, 0.0
    s = np.sin(0.5 * a) / (a / t)
    return np.cos(0.5 * a), wx * s, wy * s, wz * s


@nb.njit(cache=True, inline="always")
def _qmul(a0, a1, a2, a3, b0, b1, b2, b3):
    return (
        a0 * b0 - a1 * b1 - a2 * b2 - a3 * b3,
        a0 * b1 + a1 * b0 + a2 * b3 - a3 * b2,
        a0 * b2 - a1 * b3 + a2 * b0 + a3 * b1,
        a0 * b3 + a1 * b2 - a2 * b1 + a3 * b0,
    )


@nb.njit(cache=True, inline="always")
def _omega_world(R, Ib_inv, Lx, Ly, Lz):
    # omega = R Ib^-1 R^T L
    b0 = R[0, 0] * Lx + R[1, 0] * Ly + R[2, 0] * Lz
    b1 = R[0, 1] * Lx + R[1, 1] * Ly + R[2, 1] * Lz
    b2 = R[0, 2] * Lx + R[1, 2] * Ly + R[2, 2] * Lz
    c0 = Ib_inv[0, 0] * b0 + Ib_inv[0, 1] * b1 + Ib_inv[0, 2] * b2
    c1 = Ib_inv[1, 0] * b0 + Ib_inv[1, 1] * b1 + Ib_inv[1, 2] * b2
    c2 = Ib_inv[2, 0] * b0 + Ib_inv[2, 1] * b1 + Ib_inv[2, 2] * b2
    return (
        R[0, 0] * c0 + R[0, 1] * c1 + R[0, 2] * c2,
        R[1, 0] * c0 + R[1, 1] * c1 + R[1, 2] * c2,
        R[2, 0] * c0 + R[2, 1] * c1 + R[2, 2] * c2,
    )


@nb.njit(cache=True, parallel=True)
def leapfrog_3d(g, cell, kb):
    """One leapfrog step in 3D (records Grains, CellRec, Knobs). g.inertia_inv: (n, 3, 3)
    body-frame inverse inertia.

    g.dof_free: (n, 6) bool (x, y, z, rx, ry, rz); a grain with any rotation locked has its
    whole rotation locked (angular velocity prescribed). g.rot serves as work space (overwritten:
    the force evaluation recomputes it).
    """
    pos = g.pos
    vel = g.vel
    quat = g.orient
    angmom = g.angmom
    omg = g.omega
    force = g.force
    torque = g.torque
    mass = g.mass
    inertia_inv = g.inertia_inv
    dof_free = g.dof_free
    scratch = g.rot
    gravity = kb.gravity
    F = cell.F
    R3 = cell.R
    L = cell.L
    sx = 0.5 * (L[2, 1] - L[1, 2])  # the step's affine spin: omega is relative to it
    sy = 0.5 * (L[0, 2] - L[2, 0])
    sz = 0.5 * (L[1, 0] - L[0, 1])
    dt = kb.dt
    alpha = kb.alpha
    cglob = kb.cglob
    n_iter = kb.n_iter
    n = pos.shape[0]
    for k in nb.prange(n):
        m = mass[k]
        x0 = pos[k, 0]
        x1 = pos[k, 1]
        x2 = pos[k, 2]
        for a in range(3):
            if dof_free[k, a]:
                f = _damp(force[k, a] + gravity[a] * m, vel[k, a], m, alpha, cglob)
                vel[k, a] += f / m * dt
        if dof_free[k, 0] and dof_free[k, 1] and dof_free[k, 2]:
            v0 = vel[k, 0]
            v1 = vel[k, 1]
            v2 = vel[k, 2]
            for a in range(3):
                vel[k, a] = R3[a, 0] * v0 + R3[a, 1] * v1 + R3[a, 2] * v2
        for a in range(3):
            pos[k, a] = F[a, 0] * x0 + F[a, 1] * x1 + F[a, 2] * x2 + vel[k, a] * dt
        R = scratch[k]
        q0 = quat[k, 0]
        q1 = quat[k, 1]
        q2 = quat[k, 2]
        q3 = quat[k, 3]
        if dof_free[k, 3] and dof_free[k, 4] and dof_free[k, 5]:
            for a in range(3):
                # local damping acts on the torque against omega (at the last half step)
                t = torque[k, a]
                if alpha > 0.0 and omg[k, a] != 0.0:
                    t -= alpha * abs(t) * np.sign(omg[k, a])
                angmom[k, a] += t * dt
            if cglob > 0.0:
                # global damping on rotation: L -= c L dt (mass-proportional analogue)
                for a in range(3):
                    angmom[k, a] *= 1.0 - cglob * dt
            Lx = angmom[k, 0]
            Ly = angmom[k, 1]
            Lz = angmom[k, 2]
            h0, h1, h2, h3 = q0, q1, q2, q3
            wx = 0.0
            wy = 0.0
            wz = 0.0
            Ii = inertia_inv[k]
            iso = (
                Ii[0, 1] == 0.0
                and Ii[0, 2] == 0.0
                and Ii[1, 2] == 0.0
                and Ii[1, 0] == 0.0
                and Ii[2, 0] == 0.0
                and Ii[2, 1] == 0.0
                and Ii[0, 0] == Ii[1, 1]
                and Ii[1, 1] == Ii[2, 2]
            )
            if iso:  # spherical inertia: omega = L / I whatever the orientation
                wx = Ii[0, 0] * Lx
                wy = Ii[0, 0] * Ly
                wz = Ii[0, 0] * Lz
            for _ in range(0 if iso else n_iter):
                _quat_to_matrix(h0, h1, h2, h3, R)
                wx, wy, wz = _omega_world(R, inertia_inv[k], Lx, Ly, Lz)
                d0, d1, d2, d3 = _rotvec_quat(wx + sx, wy + sy, wz + sz, 0.5 * dt)
                h0, h1, h2, h3 = _qmul(d0, d1, d2, d3, q0, q1, q2, q3)
            omg[k, 0] = wx
            omg[k, 1] = wy
            omg[k, 2] = wz
        else:
            wx = omg[k, 0]
            wy = omg[k, 1]
            wz = omg[k, 2]
        d0, d1, d2, d3 = _rotvec_quat(wx + sx, wy + sy, wz + sz, dt)
        r0, r1, r2, r3 = _qmul(d0, d1, d2, d3, q0, q1, q2, q3)
        nq = np.sqrt(r0 * r0 + r1 * r1 + r2 * r2 + r3 * r3)
        quat[k, 0] = r0 / nq
        quat[k, 1] = r1 / nq
        quat[k, 2] = r2 / nq
        quat[k, 3] = r3 / nq


@nb.njit(cache=True, parallel=True)
def rotations_2d(ang, rot):
    for g in nb.prange(ang.shape[0]):
        c = np.cos(ang[g, 0])
        s = np.sin(ang[g, 0])
        rot[g, 0, 0] = c
        rot[g, 0, 1] = -s
        rot[g, 1, 0] = s
        rot[g, 1, 1] = c


@nb.njit(cache=True, parallel=True)
def rotations_3d(quat, rot):
    for g in nb.prange(quat.shape[0]):
        _quat_to_matrix(quat[g, 0], quat[g, 1], quat[g, 2], quat[g, 3], rot[g])


def quat_to_matrix(q) -> np.ndarray:
    """Rotation matrices (n, 3, 3) of unit quaternions (n, 4), scalar first."""
    q = np.ascontiguousarray(np.atleast_2d(q), dtype=np.float64)
    out = np.empty((q.shape[0], 3, 3))
    rotations_3d(q, out)
    return out


def matrix_to_quat(R) -> np.ndarray:
    """Unit quaternion (scalar first) of a rotation matrix (3, 3)."""
    R = np.asarray(R, dtype=np.float64)
    tr = np.trace(R)
    if tr > 0:
        s = 2.0 * np.sqrt(tr + 1.0)
        q = [0.25 * s, (R[2, 1] - R[1, 2]) / s, (R[0, 2] - R[2, 0]) / s, (R[1, 0] - R[0, 1]) / s]
    else:
        k = int(np.argmax(np.diag(R)))
        i, j = (k + 1) % 3, (k + 2) % 3
        s = 2.0 * np.sqrt(1.0 + R[k, k] - R[i, i] - R[j, j])
        q = np.zeros(4)
        q[0] = (R[j, i] - R[i, j]) / s
        q[1 + k] = 0.25 * s
        q[1 + i] = (R[i, k] + R[k, i]) / s
        q[1 + j] = (R[j, k] + R[k, j]) / s
    q = np.asarray(q)
    return q / np.linalg.norm(q)


def critical_timestep(mass, inertia_min, radius, k_eff) -> float:
    """Single-contact stability limit of central differences, translation and rotation together.

    A grain of mass m on a spring k oscillates at w = sqrt(k / m); the leapfrog is stable for
    dt < 2 / w. A force at the bounding radius r also rotates the grain, adding m r^2 / I to the
    effective compliance, so dt_crit = min_g 2 sqrt(m / (k (1 + m r^2 / I))). In a packing the
    limit is lower (several contacts per grain, both sides free, damping): see
    :func:`stable_timestep`.
    """
    mass = np.asarray(mass, dtype=np.float64)
    rot = mass * np.asarray(radius) ** 2 / np.asarray(inertia_min)
    return float(np.min(2.0 * np.sqrt(mass / (np.asarray(k_eff) * (1.0 + rot)))))


#: contacts per grain assumed by :func:`stable_timestep`: the kissing number of equal discs
#: (hexagonal lattice) and spheres (face-centred cubic lattice), the densest arrangements
Z_MAX = {2: 6, 3: 12}


def _explicit_damped_limit(w, zeta):
    """dt limit of the leapfrog for x'' = -w^2 x - 2 zeta w v with the velocity a half step old."""
    return 2.0 * (np.sqrt(1.0 + zeta * zeta) - zeta) / w


def stable_timestep(
    dt_critical, dim, local_damping=0.0, damping_ratio=0.0, global_damping=0.0, z=None
) -> float:
    """Packing stability limit of the leapfrog, from the single-contact ``dt_critical``
    (:func:`critical_timestep`): ``z`` contacts per grain (default Z_MAX[dim]), both sides free,
    every contact sticking, with the integrator's damping.

    Two families of modes bound the largest frequency of a packing. With w_s = 2 / dt_critical
    the single-contact frequency, for equal discs (spheres) with k_n = k_t = k and inertia
    I = j m r^2 (j = 1/2 discs, 2/5 spheres), each exact for the densest lattice (checked
    against the eigenvalues of its mass-scaled stiffness):

    - rotation: neighbours turning in the same sense shear every contact by (r_i + r_j) theta
      (the gear mode): w_t^2 = 2 z kappa k r^2 / I = w_s^2 2 z kappa / (1 + j), kappa = 1 (2D),
      2/3 (3D: the mean of |axis x normal|^2). Hexagonal discs: w_t^2 = 24 k / m; fcc spheres:
      40 k / m.
    - translation along the normals: w_n^2 = (2 z / dim) k / m = w_s^2 2 z j / (dim (1 + j))
      (hexagonal: 6 k / m; fcc: 8 k / m); the normal dashpot's damping ratio zeta (from the
      restitution, defined on one pair, w_pair^2 = 2 k / m) is sqrt(z / dim) times larger there.

    Damping lowers the limit. Velocity-proportional forces act with the half-step velocity:
    dt < 2 (sqrt(1 + zeta^2) - zeta) / w. Cundall's local damping amplifies a decelerating force
    by (1 + alpha): w -> w sqrt(1 + alpha), zeta -> zeta sqrt(1 + alpha). Global damping
    (F -= c m v) adds c / (2 w) to zeta. The result is the smaller of the two families.

    For the densest lattices this is the measured onset of instability (tests/rve/test_extremes.py);
    random packings (fewer contacts, sliding) and non-round grains (contacts inside the bounding
    radius; the disc ratio is applied to their own dt_critical) have a margin (1.3x for random
    discs; > 2x for the level-set ellipses measured). Relative to dt_critical, undamped:
    0.354 (2D), 0.296 (3D); local damping 0.3, restitution 0.5: 0.310 (2D), 0.259 (3D).
    """
    if not np.isfinite(dt_critical):
        return float(dt_critical)
    z = Z_MAX[dim] if z is None else z
    kappa, j = (1.0, 0.5) if dim == 2 else (2.0 / 3.0, 0.4)
    w_s = 2.0 / dt_critical
    w_t = w_s * np.sqrt(2.0 * z * kappa / (1.0 + j))
    w_n = w_s * np.sqrt(2.0 * z * j / (dim * (1.0 + j)))
    s = np.sqrt(1.0 + local_damping)
    zeta_t = s * global_damping / (2.0 * w_t)
    zeta_n = s * (damping_ratio * np.sqrt(z / dim) + global_damping / (2.0 * w_n))
    return float(min(_explicit_damped_limit(s * w_t, zeta_t), _explicit_damped_limit(s * w_n, zeta_n)))


def max_dt_safety(dt_stable, dt_critical) -> float:
    """The largest dt_safety (fraction of dt_critical) inside the packing stability limit,
    rounded down to 0.001 (a round value to quote in messages)."""
    if not np.isfinite(dt_critical):
        return 1.0
    return math.floor(1000.0 * dt_stable / dt_critical) / 1000.0


leapfrog_2d_serial = serial_twin(leapfrog_2d, "leapfrog_2d_serial")
leapfrog_3d_serial = serial_twin(leapfrog_3d, "leapfrog_3d_serial")
rotations_2d_serial = serial_twin(rotations_2d, "rotations_2d_serial")
rotations_3d_serial = serial_twin(rotations_3d, "rotations_3d_serial")
