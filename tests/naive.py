"""Slow reference implementations that the compiled kernels are compared with.

Written from the equations (docs/theory.md), one contact or one grain at a time with numpy
vectors, without the kernels' loops, records, buffers or inline helpers: a disagreement points
at the kernel. Geometry formulas are the textbook ones (not the kernels' forms).
"""

from __future__ import annotations

import numpy as np
from scipy.linalg import expm

from rve.engine.laws import LAW_HERTZ, LAW_LINEAR, LAW_NODE, LAW_VOLUMETRIC


def cross(a, b):
    """a x b for 3-vectors; a scalar angular velocity (2D) is the z component."""
    return np.cross(np.asarray(a, float), np.asarray(b, float))


def as3(v):
    v = np.asarray(v, float).ravel()
    return np.concatenate([v, np.zeros(3 - v.size)]) if v.size < 3 else v


def spin3(w, dim):
    """A grain's angular velocity as a 3-vector (2D: (0, 0, w))."""
    w = np.asarray(w, float).ravel()
    return np.array([0.0, 0.0, w[0]]) if dim == 2 else w


def lens_area(r1, r2, d):
    """Intersection of two discs (the textbook form with Heron's triangle)."""
    if d >= r1 + r2:
        return 0.0
    a1 = r1 * r1 * np.arccos((d * d + r1 * r1 - r2 * r2) / (2 * d * r1))
    a2 = r2 * r2 * np.arccos((d * d + r2 * r2 - r1 * r1) / (2 * d * r2))
    tri = 0.5 * np.sqrt((-d + r1 + r2) * (d + r1 - r2) * (d - r1 + r2) * (d + r1 + r2))
    return a1 + a2 - tri


def lens_volume(r1, r2, d):
    """Intersection of two spheres: pi (r1 + r2 - d)^2 (d^2 + 2 d (r1 + r2) - 3 (r1 - r2)^2) / (12 d)."""
    if d >= r1 + r2:
        return 0.0
    return np.pi * (r1 + r2 - d) ** 2 * (d * d + 2 * d * (r1 + r2) - 3 * (r1 - r2) ** 2) / (12 * d)


def lens_radius(r1, r2, d):
    """Radius of the circle (3D) / half the chord (2D) where two spheres' surfaces meet."""
    a = (d * d + r1 * r1 - r2 * r2) / (2 * d)
    return np.sqrt(max(r1 * r1 - a * a, 0.0))


def hertz(estar, rstar, delta):
    """Hertz (Johnson 1985, Sec. 4.2): force 4/3 E* R*^(1/2) delta^(3/2), stiffness 2 E* a."""
    a = np.sqrt(rstar * delta)
    return 4.0 / 3.0 * estar * np.sqrt(rstar) * delta**1.5, 2.0 * estar * a


def disc_normal(law, kn, r1, r2, d, dim):
    """(normal force, its derivative in the overlap) of two discs/spheres; kn the pair's (for
    Hertz the harmonic mean of E/(1 - nu^2), 2 E*)."""
    delta = r1 + r2 - d
    if law == LAW_HERTZ:
        return hertz(0.5 * kn, r1 * r2 / (r1 + r2), delta)
    if law == LAW_VOLUMETRIC:
        c = lens_radius(r1, r2, d)
        if dim == 2:
            return kn * lens_area(r1, r2, d), kn * 2 * c
        return kn * lens_volume(r1, r2, d), kn * np.pi * c * c
    assert law in (LAW_LINEAR, LAW_NODE)
    return kn * delta, kn


def disc_energy(law, fn, delta, dim):
    if law == LAW_HERTZ:
        return 0.4 * fn * delta
    if law == LAW_VOLUMETRIC:
        return fn * delta * (0.4 if dim == 2 else 1.0 / 3.0)
    return 0.5 * fn * delta


def harmonic(a, b):
    return 2 * a * b / (a + b)


def tangential(ft_old, n, vt, kt, dt, mu, fn, twist=0.0):
    """Old shear force turned into the plane normal to n (magnitude kept) and by the angle twist
    about n, minus kt vt dt, capped at mu fn. Returns (ft, sliding)."""
    ft = np.zeros(3)
    if ft_old is not None:
        o = as3(ft_old)
        p = o - (o @ n) * n
        if np.linalg.norm(p) > 0:
            ft = p * np.linalg.norm(o) / np.linalg.norm(p)
        ft = expm(twist * np.cross(np.eye(3), n)) @ ft  # the rotation by twist about n (K v = n x v)
    ft = ft - kt * vt * dt
    m = np.linalg.norm(ft)
    if m > mu * fn:
        return ft * (mu * fn / m), True
    return ft, False


def two_disc_contact(
    dim, law, xi, xj, vi, vj, wi, wj, ri, rj, mi, mj, kni, knj, kti, ktj, mui, muj, zeta, dt, L, ft_old=None
):
    """One disc/sphere pair (xj already the periodic image; L the velocity gradient of the step
    that led here): dict with the force on j, the torques on i and j (3-vectors), the new shear
    force, the energy, the normal stiffness, sliding."""
    xi, xj, vi, vj = as3(xi), as3(xj), as3(vi), as3(vj)
    wi, wj = spin3(wi, dim), spin3(wj, dim)
    L3 = np.zeros((3, 3))
    L3[:dim, :dim] = L
    b = xj - xi
    d = np.linalg.norm(b)
    n = b / d
    delta = ri + rj - d
    kn, kt, mu = harmonic(kni, knj), harmonic(kti, ktj), min(mui, muj)
    fn, k = disc_normal(law, kn, ri, rj, d, dim)
    if law == LAW_HERTZ:  # Mindlin: 8 G* a, G* = kt / 2, a = sqrt(R* delta)
        kta = 8 * 0.5 * kt * np.sqrt(ri * rj / (ri + rj) * delta)
    else:
        kta = kt * k / kn if law == LAW_VOLUMETRIC else kt
    p = xi + (ri - 0.5 * delta) * n
    r_i, r_j = p - xi, p - xj
    s = affine_spin(L)  # the grains' angular velocities are relative to it
    vr = (vj + cross(wj + s, r_j)) - (vi + cross(wi + s, r_i)) + L3 @ b
    vn = vr @ n
    twist = 0.5 * ((wi + s) + (wj + s)) @ n * dt  # the pair's mean spin about n (0 in 2D)
    ft, sliding = tangential(ft_old, n, vr - vn * n, kta, dt, mu, fn, twist)
    meff = mi * mj / (mi + mj)
    fnd = max(fn - 2 * zeta * np.sqrt(meff * k) * vn, 0.0)
    F = fnd * n + ft
    energy = disc_energy(law, fn, delta, dim) + ft @ ft / (2 * kta)
    return {
        "force": F,
        "torque_i": -cross(r_i, F),
        "torque_j": cross(r_j, F),
        "ft": ft,
        "energy": energy,
        "kn": k,
        "sliding": sliding,
        "point": p,
        "normal": n,
    }


def disc_wall_contact(
    dim, law, x, v, w, r, m, kng, knw, ktg, ktw, mug, muw, point, normal, wall_v, zeta, dt, ft_old=None
):
    """A disc/sphere on a plane (normal into the grains): the force and torque on the grain."""
    x, v, n = as3(x), as3(v), as3(normal)
    w = spin3(w, dim)
    gap = (x - as3(point)) @ n
    delta = r - gap
    kn, kt, mu = harmonic(kng, knw), harmonic(ktg, ktw), min(mug, muw)
    if law == LAW_HERTZ:
        fn, k = hertz(0.5 * kn, r, delta)
        kta = 8 * 0.5 * kt * np.sqrt(r * delta)
    elif law == LAW_VOLUMETRIC:
        c = np.sqrt(max(2 * r * delta - delta * delta, 0.0))
        if dim == 2:  # circular segment
            fn, k = kn * (r * r * np.arccos((r - delta) / r) - (r - delta) * c), kn * 2 * c
        else:  # spherical cap
            fn, k = kn * np.pi * delta * delta * (3 * r - delta) / 3, kn * np.pi * c * c
        kta = kt * k / kn
    else:
        fn, k, kta = kn * delta, kn, kt
    p = x - (r - 0.5 * delta) * n
    rr = p - x
    vr = v + cross(w, rr) - as3(wall_v)
    vn = vr @ n
    ft, sliding = tangential(ft_old, n, vr - vn * n, kta, dt, mu, fn)
    fnd = max(fn - 2 * zeta * np.sqrt(m * k) * vn, 0.0)
    F = fnd * n + ft
    return {
        "force": F,
        "torque": cross(rr, F),
        "ft": ft,
        "energy": disc_energy(law, fn, delta, dim) + ft @ ft / (2 * kta),
    }


def _damp(f, v, m, alpha, cglob):
    f = f - cglob * m * v
    if alpha > 0 and v != 0:
        f -= alpha * abs(f) * np.sign(v)
    return f


def _qmul(a, b):
    a0, av, b0, bv = a[0], a[1:], b[0], b[1:]
    return np.concatenate([[a0 * b0 - av @ bv], a0 * bv + b0 * av + np.cross(av, bv)])


def _qrot(w, t):
    """Quaternion of the rotation by |w| t about w."""
    a = np.linalg.norm(w) * t
    if a == 0:
        return np.array([1.0, 0.0, 0.0, 0.0])
    return np.concatenate([[np.cos(a / 2)], np.sin(a / 2) * np.asarray(w) / np.linalg.norm(w)])


def _qmat(q):
    w, x, y, z = q
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
        ]
    )


def affine_spin(L):
    """The angular velocity s of the skew part W of L (W x = s x x), as a 3-vector."""
    W = 0.5 * (np.asarray(L, float) - np.asarray(L, float).T)
    return np.array([W[2, 1], W[0, 2], W[1, 0]]) if W.shape[0] == 3 else np.array([0.0, 0.0, W[1, 0]])


def affine_drift(x, v, free, L, dt):
    """The drift under a constant velocity gradient L: x <- exp(L dt) x + v' dt, with the
    fluctuating velocity turned by the step's spin, v' = exp(W dt) v (W the skew part of L)."""
    L = np.asarray(L, float)
    if all(free):
        v = expm(0.5 * (L - L.T) * dt) @ v
    return expm(L * dt) @ np.asarray(x, float) + v * dt, v


def leapfrog_2d(x, v, theta, w, F, T, m, I, free, gravity, L, dt, alpha=0.0, cglob=0.0):
    """One step of one 2D grain: kick (damped), then drift with the affine field."""
    v, w = np.array(v, float), float(w)
    for a in range(2):
        if free[a]:
            v[a] += _damp(F[a] + gravity[a] * m, v[a], m, alpha, cglob) / m * dt
    if free[2]:
        w += _damp(T, w, I, alpha, cglob) / I * dt
    x, v = affine_drift(x, v, free[:2], L, dt)
    return x, v, theta + (w + affine_spin(L)[2]) * dt, w


def leapfrog_3d(x, v, q, angmom, w, F, T, m, Ib_inv, free, gravity, L, dt, alpha=0.0, cglob=0.0, n_iter=3):
    """One step of one 3D grain: translation as in 2D; the angular momentum kicked by the
    (damped) torque, omega at the half step by fixed-point iteration of the implicit midpoint
    rule, the orientation turned by exp((omega + s) dt) (s the affine spin)."""
    v, angmom, w = np.array(v, float), np.array(angmom, float), np.array(w, float)
    for a in range(3):
        if free[a]:
            v[a] += _damp(F[a] + gravity[a] * m, v[a], m, alpha, cglob) / m * dt
    x, v = affine_drift(x, v, free[:3], L, dt)
    if all(free[3:]):
        t = np.array(T, float)
        for a in range(3):
            if alpha > 0 and w[a] != 0:
                t[a] -= alpha * abs(t[a]) * np.sign(w[a])
        angmom = angmom + t * dt
        if cglob > 0:
            angmom = angmom * (1 - cglob * dt)
        if np.array_equal(Ib_inv, Ib_inv[0, 0] * np.eye(3)):  # a sphere: omega = L / I
            w = Ib_inv[0, 0] * angmom
        else:
            qh = np.array(q, float)
            for _ in range(n_iter):
                R = _qmat(qh)
                w = R @ Ib_inv @ R.T @ angmom
                qh = _qmul(_qrot(w + affine_spin(L), dt / 2), q)
    qn = _qmul(_qrot(w + affine_spin(L), dt), q)
    return x, v, qn / np.linalg.norm(qn), angmom, w


def ellipse_signed_distance(p, a, b):
    """Signed distance (negative inside) of point p to the ellipse x^2/a^2 + y^2/b^2 = 1 and the
    outward unit normal at its closest point: the closest point by a bracketed 1-D minimization
    over the ellipse's parameter (no grid)."""
    from scipy.optimize import minimize_scalar

    x, y = p
    t0 = np.arctan2(y / b, x / a)
    f = lambda t: (a * np.cos(t) - x) ** 2 + (b * np.sin(t) - y) ** 2  # noqa: E731
    t = minimize_scalar(f, bracket=(t0 - 0.3, t0 + 0.3), tol=1e-14).x
    n = np.array([np.cos(t) / a, np.sin(t) / b])
    d = np.sqrt(f(t))
    return (-d if (x / a) ** 2 + (y / b) ** 2 < 1 else d), n / np.linalg.norm(n)


def ellipse_pair_depth_integral(a, b, xi, ti, xj, tj, n_quad=200):
    """What the volumetric law converges to for two ellipses (semi-axes a, b; centres xi, xj;
    angles ti, tj), per unit k_n: the force on j,

        1/2 [ int over the part of j's boundary inside i of d_i n_i ds
              - int over the part of i's boundary inside j of d_j n_j ds ],

    d the depth below the other's surface and n that surface's outward normal at the closest
    point: the boundary integral of the penetration depth, both ways, halved (Gauss-Legendre on
    the exact boundary, the depth from the exact distance)."""
    from scipy.optimize import brentq

    def rot(t):
        return np.array([[np.cos(t), -np.sin(t)], [np.sin(t), np.cos(t)]])

    def one_way(xm, tm, xs, ts):
        Rm, Rs = rot(tm), rot(ts)

        def depth(t):  # signed distance to the slave of the master's boundary point t
            p = xm + Rm @ np.array([a * np.cos(t), b * np.sin(t)])
            d, n = ellipse_signed_distance(Rs.T @ (p - xs), a, b)
            return d, Rs @ n

        grid = np.linspace(0.0, 2 * np.pi, 721)
        sign = np.array([depth(t)[0] < 0 for t in grid])
        cross = np.flatnonzero(sign[1:] != sign[:-1])
        assert cross.size == 2, "one convex overlap: the boundary enters and leaves once"
        t0, t1 = (brentq(lambda t: depth(t)[0], grid[k], grid[k + 1]) for k in cross)
        lo, hi = (t0, t1) if sign[cross[0] + 1] else (t1, t0 + 2 * np.pi)  # the arc inside
        x, w = np.polynomial.legendre.leggauss(n_quad)
        t = 0.5 * (hi - lo) * x + 0.5 * (hi + lo)
        acc = np.zeros(2)
        for tk, wk in zip(t, 0.5 * (hi - lo) * w):
            d, n = depth(tk)
            ds = np.hypot(a * np.sin(tk), b * np.cos(tk))
            acc += wk * ds * (-d) * n
        return acc

    xi, xj = np.asarray(xi, float), np.asarray(xj, float)
    return 0.5 * (one_way(xj, tj, xi, ti) - one_way(xi, ti, xj, tj))


# ------------------------------------------------------------------------------------------------
# Naive twins of the remaining numba kernels (issue 18): broad phase, level-set interpolation,
# stress sum, rebuild criterion, step maps, rotations, node sampling, enclosing ball. Each is the
# definition written out with no cell lists, offsets, unrolled corners or early exits; the tests
# are tests/rve/engine/test_naive_twins.py and call the kernels through their public functions.
# ------------------------------------------------------------------------------------------------


def verlet_pairs(pos, radius, h, periodic, skin):
    """Every (i < j, S) with |x_j + h S - x_i| < r_i + r_j + skin, S in {-1, 0, 1} along each
    periodic axis (0 along a walled one): all pairs, all images, no bins."""
    import itertools

    pos, h = np.asarray(pos, float), np.asarray(h, float)
    n, dim = pos.shape
    shifts = [
        s for s in itertools.product((-1, 0, 1), repeat=dim) if all(p or c == 0 for p, c in zip(periodic, s))
    ]
    out = set()
    for i in range(n):
        for j in range(i + 1, n):
            for s in shifts:
                if np.linalg.norm(pos[j] + h @ np.array(s, float) - pos[i]) < radius[i] + radius[j] + skin:
                    out.add((i, j, tuple(s) + (0,) * (3 - dim)))
    return out


def multilinear(phi, origin, g, p):
    """phi and grad phi at p by (bi/tri)linear interpolation written as the weighted sum over the
    2^dim corners of the grid cell holding p, weights prod_a (1 - t_a or t_a), the gradient the
    derivative of those weights; outside the grid (1e30, 0)."""
    import itertools

    phi = np.asarray(phi, float)
    dim = phi.ndim
    x = (np.asarray(p, float) - np.asarray(origin, float)) / g
    if np.any(x < 0) or np.any(x > np.array(phi.shape) - 1):
        return 1.0e30, np.zeros(dim)
    base = np.minimum(np.floor(x).astype(int), np.array(phi.shape) - 2)
    t = x - base
    val, grad = 0.0, np.zeros(dim)
    for corner in itertools.product((0, 1), repeat=dim):
        c = np.array(corner)
        w = np.where(c == 1, t, 1 - t)
        f = phi[tuple(base + c)]
        val += f * np.prod(w)
        for a in range(dim):
            dw = np.prod(np.delete(w, a)) * (1.0 if c[a] else -1.0) / g
            grad[a] += f * dw
    return val, grad


def branch_force_sum(pos, pi, pj, ps, h, force, nc):
    """sum over the pairs in contact (nc > 0) of the outer product branch (x) force."""
    dim = pos.shape[1]
    acc = np.zeros((dim, dim))
    for c in range(len(pi)):
        if nc[c] > 0:
            d = pos[pj[c]] + h @ ps[c, :dim] - pos[pi[c]]
            acc += np.outer(d, force[c])
    return acc


def must_rebuild(pos, build_pos, h, build_h, skin, cutoff):
    """The Verlet list's validity test: 2 x the largest displacement relative to the affine map
    F = h h_build^-1, plus |F - I|_Frobenius x cutoff, exceeds the skin."""
    F = np.asarray(h, float) @ np.linalg.inv(build_h)
    rel = np.asarray(pos, float) - np.asarray(build_pos, float) @ F.T
    return 2 * np.linalg.norm(rel, axis=1).max() + np.linalg.norm(F - np.eye(len(F))) * cutoff > skin


def rotation_2d(angle):
    return np.array([[np.cos(angle), -np.sin(angle)], [np.sin(angle), np.cos(angle)]])


def rotation_of_quaternion(q):
    """Rodrigues: the rotation by 2 acos(q0) about (q1, q2, q3) / |(q1, q2, q3)|, scalar first."""
    q = np.asarray(q, float) / np.linalg.norm(q)
    s = np.linalg.norm(q[1:])
    if s == 0:
        return np.eye(3)
    axis, angle = q[1:] / s, 2 * np.arctan2(s, q[0])
    K = np.cross(np.eye(3), axis)
    return np.eye(3) + np.sin(angle) * K + (1 - np.cos(angle)) * K @ K


def farthest_points(cand, n_vert, first, radius):
    """Greedy farthest-point sampling: start at ``first``, then repeatedly pick, among rows
    0..n_vert-1, the one with the largest distance to the nearest pick (the first such row on a
    tie), until every row lies within ``radius`` of a pick (or no eligible row is left)."""
    cand = np.asarray(cand, float)
    picks = [first]
    while True:
        dist = np.min(np.linalg.norm(cand[:, None, :] - cand[picks][None, :, :], axis=2), axis=1)
        if dist.max() <= radius or dist[:n_vert].max() <= 0.0:
            return picks
        picks.append(int(np.argmax(dist[:n_vert])))


def min_ball_brute(pts):
    """Smallest enclosing ball by exhaustion: the smallest among the balls through every 2 .. dim+1
    points (the circumscribed ball of their affine hull) that contains all points."""
    import itertools

    pts = np.asarray(pts, float)
    dim = pts.shape[1]
    best = (None, np.inf)
    for k in range(2, dim + 2):
        for idx in itertools.combinations(range(len(pts)), k):
            p = pts[list(idx)]
            a = p[1:] - p[0]  # centre c = p0 + a^T y with |c - p_i| equal: (a a^T) y = |a|^2 / 2
            try:
                y = np.linalg.solve(a @ a.T, 0.5 * np.sum(a * a, axis=1))
            except np.linalg.LinAlgError:
                continue
            c = p[0] + a.T @ y
            r = np.linalg.norm(p[0] - c)
            if r < best[1] and np.all(np.linalg.norm(pts - c, axis=1) <= r * (1 + 1e-12) + 1e-12):
                best = (c, r)
    return best
