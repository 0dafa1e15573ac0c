"""Per-contact micromechanics of the thesis' Chapter 2: contact frames, force sums, CCB kinematics.

Pure functions of contact arrays (branch, force, normal, ...); the registered diagnostics of
:mod:`rve.diagnostics.measures` apply them to a cell. Conventions: p, tau_max, force components
and friction angles in the thesis' compression-positive terms; strain rates tension positive.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = [
    "contact_frame",
    "contact_p_tau",
    "force_sums",
    "wall_pseudo_contacts",
    "principal_2d",
    "dilation_angle_of",
    "ccb_kinematics",
    "classify_mechanisms",
]


def contact_frame(branch, force, normal) -> dict:
    """Thesis local frames of 2D contacts (Fig. 2.2(a)).

    branch (m, 2) d = x_j - x_i; force (m, 2) on j; normal (m, 2) unit, i -> j.
    r = normal = (sin phi, -cos phi), t = (cos phi, sin phi) (r turned +90 deg);
    d = |d| (cos delta, sin delta). Returns |d|, delta, phi, f_r = f.r (> 0 in compression) and
    f_t = f.t (signed).
    """
    d = np.linalg.norm(branch, axis=1)
    delta = np.arctan2(branch[:, 1], branch[:, 0])
    phi = np.arctan2(normal[:, 0], -normal[:, 1])
    t = np.stack([-normal[:, 1], normal[:, 0]], axis=1)
    fr = np.einsum("ci,ci->c", force, normal)
    ft = np.einsum("ci,ci->c", force, t)
    return {"d": d, "delta": delta, "phi": phi, "fr": fr, "ft": ft}


def contact_p_tau(branch, force, normal, volume) -> tuple[float, float]:
    """p and tau_max from contact sums in the contacts' local frames (the expressions after
    Eq. 2.3), compression positive:

        p   = 1/(2V) sum |d| [f_r sin(phi - delta) + f_t cos(phi - delta)]
        tau = 1/(2V) sqrt( {sum |d| [f_r sin(phi+delta) + f_t cos(phi+delta)]}^2
                         + {sum |d| [f_r cos(phi+delta) - f_t sin(phi+delta)]}^2 )

    They equal the mean and the Mohr radius of the symmetric part of Eq. 2.1.
    """
    if branch.shape[0] == 0:
        return 0.0, 0.0
    c = contact_frame(branch, force, normal)
    d, de, ph, fr, ft = c["d"], c["delta"], c["phi"], c["fr"], c["ft"]
    p = float(np.sum(d * (fr * np.sin(ph - de) + ft * np.cos(ph - de)))) / (2.0 * volume)
    a = float(np.sum(d * (fr * np.sin(ph + de) + ft * np.cos(ph + de))))
    b = float(np.sum(d * (fr * np.cos(ph + de) - ft * np.sin(ph + de))))
    return p, math.hypot(a, b) / (2.0 * volume)


def force_sums(force, normal) -> dict:
    """Eq. 2.5 sums: sum f_r, sum |f_t|, sum |f_1|, sum |f_2| (and sum |f_3| in 3D)."""
    dim = normal.shape[1]
    fr = np.einsum("ci,ci->c", force, normal)
    ftv = force - fr[:, None] * normal
    out = {"sum_fr": float(fr.sum()), "sum_ft": float(np.linalg.norm(ftv, axis=1).sum())}
    for a in range(dim):
        out[f"sum_f{a + 1}"] = float(np.abs(force[:, a]).sum())
    return out


def wall_pseudo_contacts(sim):
    """Box mode: grain-wall contacts as (branch, force, normal) with the grain-to-wall lever as
    branch and the force on the wall (the same convention as grain pairs; see Cell.stress_tensor).
    """
    dim = sim.state.dim
    if not sim.walls:
        z = np.zeros((0, dim))
        return z, z, z
    o = sim._wout  # read-only: the engine keeps the per-grain, per-wall forces here
    pos = sim.state.pos
    B, F, N = [], [], []
    for k, w in enumerate(sim.walls):
        m = o["nc"][:, k] > 0
        if not np.any(m):
            continue
        gap = (pos[m] - w.point) @ w.normal
        d = -gap[:, None] * w.normal[None, :]
        B.append(d)
        F.append(-o["f"][m, k, :])
        N.append(np.broadcast_to(-w.normal, d.shape))
    if not B:
        z = np.zeros((0, dim))
        return z, z, z
    return np.concatenate(B), np.concatenate(F), np.concatenate(N)


def principal_2d(e) -> tuple[float, float]:
    """Principal values (major, minor) of a symmetric 2x2 tensor."""
    a, b, c = e[0, 0], e[1, 1], 0.5 * (e[0, 1] + e[1, 0])
    m = 0.5 * (a + b)
    r = math.hypot(0.5 * (a - b), c)
    return m + r, m - r


def dilation_angle_of(e) -> float:
    """Eq. 2.9: sin(psi) = (e_1 + e_2) / (e_1 - e_2) of a 2D strain (rate) tensor, tension
    positive, in degrees (NaN when the Mohr circle has zero radius). 3D: e_1, e_3."""
    e = np.asarray(e, float)
    if e.shape == (2, 2):
        e1, e2 = principal_2d(e)
    else:
        w = np.linalg.eigvalsh(0.5 * (e + e.T))
        e1, e2 = w[-1], w[0]
    den = e1 - e2
    if not den > 0:
        return float("nan")
    return float(np.degrees(np.arcsin(np.clip((e1 + e2) / den, -1.0, 1.0))))


def ccb_kinematics(points0, u0, du, dt) -> dict:
    """Eq. 2.10-2.12 on a CCB over one interval.

    points0 (m, 2) loop vertices (counterclockwise) at the start; u0 (m, 2) their displacements
    since the reference configuration; du (m, 2) their displacements over the interval of
    length dt. Each link alpha joins vertex k and k+1; u^alpha is the mean of its two vertices'
    displacements, u = u_r r + u_t t with r = d/|d|, t = (sin delta, -cos delta) (outward).
    Rates are centred differences; |d|, delta, u_r, u_t are taken mid-interval.

    Returns sin_psi (Eq. 2.10), A = sum |d| u_t_dot, B = sum |d| delta_dot u_r (Eq. 2.11-2.12;
    A - B = V eps_v_dot), X and Y (the two sums under the square root of Eq. 2.10).
    """
    p0 = np.asarray(points0, float)
    p1 = p0 + du
    u1 = u0 + du

    def frame(p, u):
        d = np.roll(p, -1, axis=0) - p
        ua = 0.5 * (u + np.roll(u, -1, axis=0))
        dl = np.linalg.norm(d, axis=1)
        de = np.arctan2(d[:, 1], d[:, 0])
        r = d / dl[:, None]
        t = np.stack([r[:, 1], -r[:, 0]], axis=1)
        return dl, de, np.einsum("ci,ci->c", ua, r), np.einsum("ci,ci->c", ua, t)

    l0, d0, ur0, ut0 = frame(p0, u0)
    l1, d1, ur1, ut1 = frame(p1, u1)
    dm = 0.5 * (np.roll(p0, -1, axis=0) - p0 + np.roll(p1, -1, axis=0) - p1)
    lm = np.linalg.norm(dm, axis=1)
    dlm = np.arctan2(dm[:, 1], dm[:, 0])
    ddel = np.angle(np.exp(1j * (d1 - d0))) / dt
    urd = (ur1 - ur0) / dt
    utd = (ut1 - ut0) / dt
    ur = 0.5 * (ur0 + ur1)
    ut = 0.5 * (ut0 + ut1)
    s2, c2 = np.sin(2 * dlm), np.cos(2 * dlm)
    A = float(np.sum(lm * utd))
    B = float(np.sum(lm * ddel * ur))
    X = float(np.sum(lm * (urd * s2 - utd * c2 + ddel * (ur * c2 + ut * s2))))
    Y = float(np.sum(lm * (urd * c2 + utd * s2 - ddel * (ur * s2 - ut * c2))))
    den = math.hypot(X, Y)
    sin_psi = (A - B) / den if den > 0 else float("nan")
    return {"sin_psi": sin_psi, "A": A, "B": B, "X": X, "Y": Y}


def classify_mechanisms(
    branch, point, dx_i, dx_j, dth_i, dth_j, sliding, l_ref, static_tol=0.05, rolling_ratio=1.0
) -> np.ndarray:
    """Contact mechanisms over an interval (thesis Fig. 2.13, Table 2.2, App. A), 2D.

    branch (m, 2) d at the end of the interval; point (m, 2) contact points (i's frame);
    dx_i, dx_j (m, 2) centroid displacements; dth_i, dth_j (m,) rotation increments; sliding (m,)
    bool (at the Coulomb limit). With Dd the branch rotation and w = Dtheta - Dd each grain's spin
    relative to its branch, the relative motion splits into rigid rotation of the pair (length
    |d| |Dd| / 2), rolling b = (rho_i w_i - rho_j w_j) / 2 (the contact point running over both
    surfaces; rho = lever of the contact point) and slip (rho_i w_i + rho_j w_j).

    Returns codes (m,): 0 sliding (Coulomb limit), 1 rolling (|b| >= rolling_ratio x rigid),
    2 rotation (rigid rotation dominates), 3 static (both below static_tol x l_ref).
    """
    d1 = np.asarray(branch, float)
    d0 = d1 - (dx_j - dx_i)
    dd = np.angle(np.exp(1j * (np.arctan2(d1[:, 1], d1[:, 0]) - np.arctan2(d0[:, 1], d0[:, 0]))))
    rho_i = np.linalg.norm(point, axis=1)
    rho_j = np.linalg.norm(point - d1, axis=1)
    b = 0.5 * np.abs(rho_i * (dth_i - dd) - rho_j * (dth_j - dd))
    rot = 0.5 * np.linalg.norm(d1, axis=1) * np.abs(dd)
    code = np.where(b >= rolling_ratio * rot, 1, 2)
    code = np.where(np.maximum(b, rot) <= static_tol * l_ref, 3, code)
    return np.where(sliding, 0, code).astype(np.int64)
