"""The thesis' micromechanical criteria (Chapter 2) as RVE diagnostics, computed on request.

A :class:`DiagnosticsTracker` is made with the names of the diagnostics wanted and is called
after each (converged) increment of a :class:`rve.cell.Cell`::

    tracker = DiagnosticsTracker(["friction_angle", "peak_sums", "dilation_angle"], dim=2)
    for k in range(n):
        cell.deform(de, stress_target=target)
        values = tracker.evaluate(cell)          # dict of floats

Only what the requested names need is computed: no contact list for ``void_ratio`` alone, no
closed-connected boundary (CCB, :mod:`rve.ccb`) unless a CCB-based name is requested, no grain
displacement tracking unless a kinematic name is requested. Rates use the tracker's previous
evaluation; the first evaluation is the reference and returns NaN for rates and kinematics.
``state_dict`` / ``load_state_dict`` carry everything the next evaluation needs (checkpoints).

Names (outputs; thesis equation) -- see ``docs/diagnostics.md`` for the full text:

======================== ====================================================== ===============
name                     outputs                                                thesis
======================== ====================================================== ===============
friction_angle           friction_angle [deg] from principal stresses           Eq. 2.2
stress_contacts          p_contacts, tau_max_contacts, friction_angle_contacts  after Eq. 2.3
peak_sums                sum_fr, sum_ft, sum_f1, sum_f2 (3D: sum_f3), rate_*     Eq. 2.5
peak                     peak_reached, friction_angle_peak, strain_at_peak      Eq. 2.3-2.5
critical_state           critical_state_reached, strain_at_critical_state,      Sec. 2.3
                         friction_angle_cs, void_ratio_cs
ccb_strain_rate          ccb_rate_xx/yy/xy, applied_rate_xx/yy/xy,              Eq. 2.8
                         ccb_rate_error, ccb_links, ccb_area
dilation_angle           dilation_angle_micro (CCB), dilation_angle_macro       Eq. 2.9-2.10
critical_state_criterion cs_sum_d_ut_rate, cs_sum_d_ddelta_ur,                  Eq. 2.11-2.12
                         cs_criterion_residual
sliding                  sliding_percentage                                     Fig. 2.14
mechanisms               percentage_sliding/rolling/rotation/static             Fig. 2.13, App. A
coordination             coordination, mechanical_coordination
fabric                   fabric_anisotropy, fabric_direction [deg]
void_ratio               void_ratio, porosity
strain                   equivalent_strain, volumetric_strain
======================== ====================================================== ===============

Conventions: stress tension-positive (as :mod:`rve.homogenize`); p, tau_max, the force sums and
friction angles in compression-positive terms as in the thesis; strain rates tension-positive,
so a positive dilation angle is dilation. The equivalent strain is the accumulated radius of the
strain-increment Mohr circle, eps_s = sum (de_1 - de_2) / 2, so that de_v = 2 de_s sin(psi)
(Eq. 2.9).

Beside the tracker: time-series tools (``detect_peak``, ``detect_critical_state``,
``summarize_test``, ``stress_dilatancy``), a drained biaxial driver (``run_biaxial``), the
critical state line (``critical_state_line``, ``fit_csl``), the fluctuating velocity field
(``fluctuating_velocity``), and plot helpers (matplotlib imported only when plotting).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from typing import Callable, Iterable

import numpy as np

from . import ccb as _ccb
from .homogenize import fabric_tensor, invariants, strain_to_tensor

STATE_VERSION = 1


# ============================================================================ knobs
@dataclass(frozen=True)
class DiagnosticKnobs:
    """Criteria and construction knobs (named, with defaults).

    peak_drop_deg        a friction-angle maximum is a *peak* once a later value lies at least
                         this far below it (1.0 deg).
    cs_window            strain window (equivalent strain) over which critical state is tested
                         (0.05).
    cs_friction_tol_deg  critical state: |d Phi / d eps_s| * cs_window at most this (least-squares
                         drift over the window) (2.0 deg: a 1438-disc sample fluctuates by about
                         +/- 1.5 deg about its residual friction).
    cs_dilatancy_tol     critical state: |d eps_v / d eps_s| = 2 |sin psi| over the window at most
                         this (0.05).
    cs_min_points        samples a window must hold (4).
    ccb_window           CCB region: fraction of each cell vector kept (periodic cells; default
                         rve.ccb.DEFAULT_PERIODIC_WINDOW) or of the sample's bounding box (boxes;
                         default None = whole sample).
    static_tol           mechanisms: a sticking contact is *static* when its rolling and
                         rotation lengths over the interval are both below static_tol x
                         max|de| x mean|d| (0.05).
    rolling_ratio        mechanisms: a sticking contact *rolls* when its rolling length is at
                         least rolling_ratio x its rigid-rotation length, else it *rotates* (1.0).
    rattler_contacts     coordination: grains with at most this many contacts are rattlers (1).
    """

    peak_drop_deg: float = 1.0
    cs_window: float = 0.05
    cs_friction_tol_deg: float = 2.0
    cs_dilatancy_tol: float = 0.05
    cs_min_points: int = 4
    ccb_window: float | None = None
    static_tol: float = 0.05
    rolling_ratio: float = 1.0
    rattler_contacts: int = 1

    def __post_init__(self):
        for name in ("peak_drop_deg", "cs_window", "cs_friction_tol_deg", "cs_dilatancy_tol", "static_tol",
                     "rolling_ratio"):
            v = getattr(self, name)
            if not (np.isfinite(v) and v > 0):
                raise ValueError(f"diagnostics.{name}: {v!r}; allowed: a finite value > 0")
        if self.cs_min_points < 2:
            raise ValueError(f"diagnostics.cs_min_points: {self.cs_min_points}; allowed: >= 2")
        if self.ccb_window is not None and not (0 < self.ccb_window <= 1):
            raise ValueError(f"diagnostics.ccb_window: {self.ccb_window!r}; allowed: None or 0 < value <= 1")
        if self.rattler_contacts < 0:
            raise ValueError(f"diagnostics.rattler_contacts: {self.rattler_contacts}; allowed: >= 0")


# ============================================================================ contact frames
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


def classify_mechanisms(branch, point, dx_i, dx_j, dth_i, dth_j, sliding, l_ref, static_tol=0.05,
                        rolling_ratio=1.0) -> np.ndarray:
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


# ============================================================================ registry
@dataclass(frozen=True)
class _Spec:
    name: str
    outputs: Callable[[int], tuple]
    needs: frozenset
    dims: tuple
    fn: Callable


_REGISTRY: dict[str, _Spec] = {}


def _register(name, outputs, needs=(), dims=(2, 3)):
    def deco(fn):
        out = outputs if callable(outputs) else (lambda dim, o=tuple(outputs): o)
        _REGISTRY[name] = _Spec(name, out, frozenset(needs), tuple(dims), fn)
        return fn
    return deco


def _sum_names(dim):
    base = ["sum_fr", "sum_ft"] + [f"sum_f{a + 1}" for a in range(dim)]
    return tuple(base + ["rate_" + b for b in base])


@_register("friction_angle", ("friction_angle",))
def _d_friction(ev):
    return {"friction_angle": ev.inv["friction_angle"]}


@_register("stress_contacts", ("p_contacts", "tau_max_contacts", "friction_angle_contacts"))
def _d_stress_contacts(ev):
    b, f, n = ev.all_contacts
    V = ev.cell.volume()
    if ev.dim == 2:
        p, tau = contact_p_tau(b, f, n, V)
    else:
        from .homogenize import contact_stress

        inv = invariants(contact_stress(b, f, V))
        lam = inv["principal"]
        p, tau = inv["p"], 0.5 * float(lam[0] - lam[-1])
    phi = float(np.degrees(np.arcsin(np.clip(tau / p, 0.0, 1.0)))) if p > 0 else 0.0
    return {"p_contacts": p, "tau_max_contacts": tau, "friction_angle_contacts": phi}


@_register("peak_sums", _sum_names)
def _d_peak_sums(ev):
    c = ev.contacts
    s = force_sums(c.force, c.normal)
    out = dict(s)
    for k, v in s.items():
        out["rate_" + k] = ev.rate(k, v)
    return out


@_register("peak", ("peak_reached", "friction_angle_peak", "strain_at_peak"), needs=("history",))
def _d_peak(ev):
    t = ev.tracker
    h = t._hist
    k = detect_peak(np.asarray(h["phi"]), t.knobs.peak_drop_deg)
    kmax = int(np.argmax(h["phi"]))
    return {"peak_reached": 1.0 if k >= 0 else 0.0, "friction_angle_peak": float(h["phi"][kmax]),
            "strain_at_peak": float(h["eps_s"][kmax])}


@_register("critical_state", ("critical_state_reached", "strain_at_critical_state", "friction_angle_cs",
                              "void_ratio_cs"), needs=("history",))
def _d_critical_state(ev):
    t = ev.tracker
    h = t._hist
    kn = t.knobs
    if t._cs_onset < 0:
        after = detect_peak(np.asarray(h["phi"]), kn.peak_drop_deg)
        s = _cs_window_ok(np.asarray(h["eps_s"]), np.asarray(h["phi"]), np.asarray(h["eps_v"]),
                          len(h["eps_s"]) - 1, kn, max(after, 0))
        if s >= 0:
            t._cs_onset = s
    if t._cs_onset < 0:
        nan = float("nan")
        return {"critical_state_reached": 0.0, "strain_at_critical_state": nan, "friction_angle_cs": nan,
                "void_ratio_cs": nan}
    s = t._cs_onset
    return {"critical_state_reached": 1.0, "strain_at_critical_state": float(h["eps_s"][s]),
            "friction_angle_cs": float(np.mean(h["phi"][s:])), "void_ratio_cs": float(np.mean(h["e"][s:]))}


@_register("ccb_strain_rate", ("ccb_rate_xx", "ccb_rate_yy", "ccb_rate_xy", "applied_rate_xx",
                               "applied_rate_yy", "applied_rate_xy", "ccb_rate_error", "ccb_links", "ccb_area"),
           needs=("kinematics", "ccb"), dims=(2,))
def _d_ccb_rate(ev):
    nan = float("nan")
    iv = ev.ccb_interval
    de = ev.applied_increment
    dt = ev.dt
    ar = de / dt if de is not None and dt > 0 else np.full((2, 2), nan)
    out = {"applied_rate_xx": float(ar[0, 0]), "applied_rate_yy": float(ar[1, 1]), "applied_rate_xy": float(ar[0, 1])}
    if iv is None:
        out.update({"ccb_rate_xx": nan, "ccb_rate_yy": nan, "ccb_rate_xy": nan, "ccb_rate_error": nan,
                    "ccb_links": nan, "ccb_area": nan})
        return out
    r = iv["eps"] / dt
    na = float(np.linalg.norm(ar))
    err = float(np.linalg.norm(r - ar) / na) if na > 0 else nan
    out.update({"ccb_rate_xx": float(r[0, 0]), "ccb_rate_yy": float(r[1, 1]), "ccb_rate_xy": float(r[0, 1]),
                "ccb_rate_error": err, "ccb_links": float(iv["links"]), "ccb_area": float(iv["area"])})
    return out


@_register("dilation_angle", ("dilation_angle_micro", "dilation_angle_macro"), needs=("kinematics", "ccb"),
           dims=(2,))
def _d_dilation(ev):
    iv = ev.ccb_interval
    de = ev.applied_increment
    micro = float(np.degrees(np.arcsin(np.clip(iv["kin"]["sin_psi"], -1, 1)))) if iv is not None \
        and np.isfinite(iv["kin"]["sin_psi"]) else float("nan")
    macro = dilation_angle_of(de) if de is not None else float("nan")
    return {"dilation_angle_micro": micro, "dilation_angle_macro": macro}


@_register("critical_state_criterion", ("cs_sum_d_ut_rate", "cs_sum_d_ddelta_ur", "cs_criterion_residual"),
           needs=("kinematics", "ccb"), dims=(2,))
def _d_cs_criterion(ev):
    iv = ev.ccb_interval
    if iv is None:
        nan = float("nan")
        return {"cs_sum_d_ut_rate": nan, "cs_sum_d_ddelta_ur": nan, "cs_criterion_residual": nan}
    A, B = iv["kin"]["A"], iv["kin"]["B"]
    den = abs(A) + abs(B)
    return {"cs_sum_d_ut_rate": A, "cs_sum_d_ddelta_ur": B,
            "cs_criterion_residual": (A - B) / den if den > 0 else float("nan")}


@_register("sliding", ("sliding_percentage",))
def _d_sliding(ev):
    c = ev.contacts
    nodes = int(c.n_nodes.sum())
    return {"sliding_percentage": 100.0 * float(c.n_sliding.sum()) / nodes if nodes else 0.0}


@_register("mechanisms", ("percentage_sliding", "percentage_rolling", "percentage_rotation", "percentage_static"),
           needs=("kinematics",), dims=(2,))
def _d_mechanisms(ev):
    keys = ("percentage_sliding", "percentage_rolling", "percentage_rotation", "percentage_static")
    k = ev.kin
    c = ev.contacts
    if k is None or c.n == 0:
        return {key: float("nan") for key in keys}
    dx, dth = k["dx"], k["dth"]
    de = ev.applied_increment
    dmean = float(np.mean(np.linalg.norm(c.branch, axis=1)))
    lref = (float(np.max(np.abs(de))) if de is not None else 0.0) * dmean
    pos = ev.sim.state.pos
    sl = (c.n_sliding > 0) & (2 * c.n_sliding >= c.n_nodes)
    code = classify_mechanisms(c.branch, c.point - pos[c.i], dx[c.i], dx[c.j], dth[c.i], dth[c.j], sl, lref,
                               ev.tracker.knobs.static_tol, ev.tracker.knobs.rolling_ratio)
    frac = np.bincount(code, minlength=4) / code.shape[0] * 100.0
    return {key: float(v) for key, v in zip(keys, frac)}


@_register("coordination", ("coordination", "mechanical_coordination"))
def _d_coordination(ev):
    c = ev.contacts
    sim = ev.sim
    n = sim.state.n
    cnt = np.bincount(c.i, minlength=n) + np.bincount(c.j, minlength=n)
    wall_cnt = np.zeros(n, np.int64)
    if sim.walls:
        wall_cnt = (sim._wout["nc"] > 0).sum(axis=1)
    z = 2.0 * c.n / max(n, 1)
    ok = (cnt + wall_cnt) > ev.tracker.knobs.rattler_contacts
    m = ok[c.i] & ok[c.j]
    nok = int(ok.sum())
    zm = (2.0 * int(m.sum()) + int(wall_cnt[ok].sum())) / nok if nok else 0.0
    return {"coordination": z, "mechanical_coordination": zm}


@_register("fabric", ("fabric_anisotropy", "fabric_direction"))
def _d_fabric(ev):
    c = ev.contacts
    if c.n == 0:
        return {"fabric_anisotropy": 0.0, "fabric_direction": float("nan")}
    F = fabric_tensor(c.normal)
    w, v = np.linalg.eigh(F)
    if ev.dim == 2:
        a = 2.0 * float(w[-1] - w[0])
    else:
        dev = F - np.eye(3) / 3.0
        a = 7.5 * float(np.sqrt(1.5 * np.sum(dev * dev)))
    major = v[:, -1]
    ang = float(np.degrees(np.arctan2(major[1], major[0])))
    ang = (ang + 90.0) % 180.0 - 90.0
    return {"fabric_anisotropy": a, "fabric_direction": ang}


@_register("void_ratio", ("void_ratio", "porosity"))
def _d_void(ev):
    e = float(ev.cell.void_ratio())
    return {"void_ratio": e, "porosity": e / (1.0 + e)}


@_register("strain", ("equivalent_strain", "volumetric_strain"))
def _d_strain(ev):
    return {"equivalent_strain": ev.eps_s, "volumetric_strain": ev.eps_v}


NAMES: tuple[str, ...] = tuple(_REGISTRY)


def outputs_of(names: Iterable[str], dim: int) -> tuple[str, ...]:
    """The output keys that ``DiagnosticsTracker(names, dim).evaluate`` returns, in order."""
    out = []
    for n in names:
        out.extend(_REGISTRY[n].outputs(dim))
    return tuple(out)


# ============================================================================ evaluation context
class _Eval:
    """Everything one evaluation may need, each piece computed on first access only."""

    def __init__(self, tracker, cell, strain_increment, dt_macro):
        self.tracker = tracker
        self.cell = cell
        self.sim = cell.sim
        self.dim = tracker.dim
        self._strain_increment = strain_increment
        self._dt_macro = dt_macro
        self._c = {}

    def _get(self, key, make):
        if key not in self._c:
            self._c[key] = make()
        return self._c[key]

    @property
    def contacts(self):
        return self._get("contacts", lambda: self.sim.contacts(fresh=True))

    @property
    def stress(self):
        return self._get("stress", lambda: self.cell.stress_tensor(fresh=True))

    @property
    def inv(self):
        return self._get("inv", lambda: invariants(self.stress))

    @property
    def all_contacts(self):
        def make():
            c = self.contacts
            b, f, n = c.branch, c.force, c.normal
            if getattr(self.cell, "mode", "periodic") == "box":
                wb, wf, wn = wall_pseudo_contacts(self.sim)
                b, f, n = np.concatenate([b, wb]), np.concatenate([f, wf]), np.concatenate([n, wn])
            return b, f, n
        return self._get("all_contacts", make)

    @property
    def dt(self) -> float:
        t = self.tracker
        if self._dt_macro is not None:
            return float(self._dt_macro)
        if t._t_prev is None:
            return float("nan")
        return float(self.sim.time - t._t_prev)

    @property
    def applied_increment(self):
        """Applied strain increment (dim, dim) since the previous evaluation (None at the first)."""
        def make():
            if self._strain_increment is not None:
                return strain_to_tensor(np.asarray(self._strain_increment, float), self.dim)
            t = self.tracker
            if t._strain_prev is None or getattr(self.cell, "strain", None) is None:
                return None
            return strain_to_tensor(np.asarray(self.cell.strain, float) - t._strain_prev, self.dim)
        return self._get("de", make)

    @property
    def eps_s(self) -> float:
        de = self.applied_increment
        if de is None:
            return self.tracker._eps_s
        if self.dim == 2:
            e1, e2 = principal_2d(de)
        else:
            w = np.linalg.eigvalsh(de)
            e1, e2 = w[-1], w[0]
        return self.tracker._eps_s + 0.5 * float(e1 - e2)

    @property
    def eps_v(self) -> float:
        de = self.applied_increment
        return self.tracker._eps_v + (float(np.trace(de)) if de is not None else 0.0)

    def rate(self, key, value) -> float:
        prev = self.tracker._prev.get(key)
        dt = self.dt
        if prev is None or not dt > 0:
            return float("nan")
        return (value - prev) / dt

    # ------------------------------------------------------------------ kinematics
    @property
    def kin(self):
        """Grain displacements dx (n, dim) and rotations dth (n,) since the previous evaluation,
        and the new continuous positions; None at the first evaluation."""
        return self._get("kin", self.tracker._kinematics_step_of(self.sim))

    @property
    def ccb_interval(self):
        def make():
            t = self.tracker
            k = self.kin
            if t._loop is None or k is None:
                return None
            g = t._loop["grains"]
            p0 = t._loop["points"]
            du = k["dx"][g]
            u0 = (t._xu - t._xu_ref)[g]
            # displacements relative to the loop's mean translation (frame-free u_r, u_t)
            u0 = u0 - u0.mean(axis=0)
            du_rel = du - du.mean(axis=0)
            dt = self.dt
            eps, grad, area = _ccb.strain_increment(p0, p0 + du)
            kin = ccb_kinematics(p0, u0, du_rel, dt if dt > 0 else 1.0)
            return {"eps": eps, "grad": grad, "area": area, "links": g.shape[0], "kin": kin}
        return self._get("ccb_interval", make)


# ============================================================================ the tracker
class DiagnosticsTracker:
    """Requested diagnostics of one cell across its increments (see the module text).

    names: iterable of names from ``NAMES``; dim: 2 or 3; knobs: :class:`DiagnosticKnobs`.
    """

    def __init__(self, names: Iterable[str], dim: int, knobs: DiagnosticKnobs | None = None):
        if isinstance(names, str):
            names = [names]
        names = list(dict.fromkeys(names))
        if dim not in (2, 3):
            raise ValueError(f"diagnostics.dim: {dim!r}; allowed: 2 or 3")
        for n in names:
            if n not in _REGISTRY:
                raise ValueError(f"diagnostics: unknown name {n!r}; allowed: {', '.join(NAMES)}")
            if dim not in _REGISTRY[n].dims:
                two = [k for k in NAMES if dim in _REGISTRY[k].dims]
                raise ValueError(f"diagnostics: {n!r} is defined in 2D only (Eq. 2.8-2.13); allowed in "
                                 f"{dim}D: {', '.join(two)}")
        self.names = tuple(names)
        self.dim = int(dim)
        self.knobs = knobs or DiagnosticKnobs()
        self.needs = frozenset().union(*[_REGISTRY[n].needs for n in self.names]) if self.names else frozenset()
        self.outputs = outputs_of(self.names, self.dim)
        self.reset()

    def reset(self):
        """Forget the previous evaluations: the next one is a new reference."""
        self.n_evaluations = 0
        self._t_prev = None
        self._strain_prev = None
        self._eps_s = 0.0
        self._eps_v = 0.0
        self._prev = {}
        self._hist = {"eps_s": [], "eps_v": [], "phi": [], "e": []}
        self._cs_onset = -1
        self._xu = None
        self._xu_ref = None
        self._pos_prev = None
        self._h_prev = None
        self._th_prev = None
        self._loop = None

    # ------------------------------------------------------------------ kinematics
    def _kinematics_step_of(self, sim):
        def make():
            st = sim.state
            if self._pos_prev is None or self._pos_prev.shape != st.pos.shape:
                return None
            pos, h = st.pos, sim.cell.h
            if any(sim.cell.periodic):
                s1 = pos @ np.linalg.inv(h).T
                s0 = self._pos_prev @ np.linalg.inv(self._h_prev).T
                ds = s1 - s0
                for a, per in enumerate(sim.cell.periodic):
                    if per:
                        ds[:, a] -= np.round(ds[:, a])
                dx = (s0 + ds) @ h.T - self._pos_prev
            else:
                dx = pos - self._pos_prev
            dth = (st.orient[:, 0] - self._th_prev) if st.dim == 2 else np.zeros(st.n)
            return {"dx": dx, "dth": dth}
        return make

    def _commit_kinematics(self, ev):
        st = ev.sim.state
        k = ev.kin
        if k is None:
            self._xu = st.pos.copy()
            self._xu_ref = st.pos.copy()
        else:
            self._xu = self._xu + k["dx"]
        self._pos_prev = st.pos.copy()
        self._h_prev = ev.sim.cell.h.copy()
        self._th_prev = st.orient[:, 0].copy() if st.dim == 2 else np.zeros(st.n)

    # ------------------------------------------------------------------ evaluate
    def evaluate(self, cell, strain_increment=None, dt_macro=None) -> dict[str, float]:
        """Values of the requested diagnostics for the cell's current state.

        strain_increment (Voigt, engineering shear): the applied increment since the previous
        evaluation; None = the change of ``cell.strain``. dt_macro: the time the rates refer to;
        None = the DEM time elapsed since the previous evaluation. Call it once per converged
        increment (after ``commit`` in FE²), not for trial states.
        """
        if cell.sim.state.dim != self.dim:
            raise ValueError(f"diagnostics.evaluate: cell dimension {cell.sim.state.dim}, tracker's {self.dim}")
        ev = _Eval(self, cell, strain_increment, dt_macro)
        if "history" in self.needs:
            self._hist["eps_s"].append(ev.eps_s)
            self._hist["eps_v"].append(ev.eps_v)
            self._hist["phi"].append(ev.inv["friction_angle"])
            self._hist["e"].append(float(cell.void_ratio()))
        out = {}
        for n in self.names:
            vals = _REGISTRY[n].fn(ev)
            for k in _REGISTRY[n].outputs(self.dim):
                out[k] = float(vals[k])
        # ------------------------------------------------ commit the state for the next call
        eps_s, eps_v = ev.eps_s, ev.eps_v
        self._eps_s, self._eps_v = eps_s, eps_v
        self._t_prev = float(cell.sim.time)
        strain = getattr(cell, "strain", None)
        self._strain_prev = None if strain is None else np.asarray(strain, float).copy()
        if "kinematics" in self.needs:
            self._commit_kinematics(ev)
        if "ccb" in self.needs:
            loop = _ccb.from_cell(cell, window=self.knobs.ccb_window)
            self._loop = None if loop is None else {"grains": loop.grains.copy(), "points": loop.points.copy()}
        for k, v in out.items():
            if k.startswith("sum_"):
                self._prev[k] = v
        self.n_evaluations += 1
        return out

    # ------------------------------------------------------------------ checkpoints
    def state_dict(self) -> dict:
        """Plain data (numbers, lists, numpy arrays) for a checkpoint."""
        arr = {}
        for k in ("_xu", "_xu_ref", "_pos_prev", "_h_prev", "_th_prev", "_strain_prev"):
            v = getattr(self, k)
            if v is not None:
                arr[k[1:]] = np.asarray(v).copy()
        if self._loop is not None:
            arr["loop_grains"] = self._loop["grains"].copy()
            arr["loop_points"] = self._loop["points"].copy()
        return {"version": STATE_VERSION, "names": list(self.names), "dim": self.dim,
                "knobs": asdict(self.knobs), "n_evaluations": self.n_evaluations,
                "t_prev": self._t_prev, "eps_s": self._eps_s, "eps_v": self._eps_v, "prev": dict(self._prev),
                "history": {k: np.asarray(v, float) for k, v in self._hist.items()}, "cs_onset": self._cs_onset,
                "arrays": arr}

    def load_state_dict(self, d: dict):
        if d.get("version") != STATE_VERSION:
            raise ValueError(f"diagnostics state: version {d.get('version')!r}; allowed: {STATE_VERSION}")
        if tuple(d["names"]) != self.names or int(d["dim"]) != self.dim:
            raise ValueError(f"diagnostics state: names {tuple(d['names'])} / dim {d['dim']} differ from the "
                             f"tracker's {self.names} / {self.dim}")
        self.reset()
        self.knobs = DiagnosticKnobs(**d["knobs"])
        self.n_evaluations = int(d["n_evaluations"])
        self._t_prev = None if d["t_prev"] is None else float(d["t_prev"])
        self._eps_s, self._eps_v = float(d["eps_s"]), float(d["eps_v"])
        self._prev = {k: float(v) for k, v in d["prev"].items()}
        self._hist = {k: [float(x) for x in np.asarray(v)] for k, v in d["history"].items()}
        self._cs_onset = int(d["cs_onset"])
        a = d["arrays"]
        for k in ("xu", "xu_ref", "pos_prev", "h_prev", "th_prev", "strain_prev"):
            if k in a:
                setattr(self, "_" + k, np.array(a[k], float))
        if "loop_grains" in a:
            self._loop = {"grains": np.array(a["loop_grains"], np.int64), "points": np.array(a["loop_points"], float)}


# ============================================================================ time series
def detect_peak(values, drop) -> int:
    """Index of the series' maximum if a later value lies at least ``drop`` below it, else -1."""
    v = np.asarray(values, float)
    if v.size < 2:
        return -1
    k = int(np.nanargmax(v))
    return k if np.nanmin(v[k:]) <= v[k] - drop else -1


def _slope(x, y) -> float:
    x = np.asarray(x, float) - np.mean(x)
    den = float(np.sum(x * x))
    return float(np.sum(x * (np.asarray(y, float) - np.mean(y))) / den) if den > 0 else float("nan")


def _cs_window_ok(eps_s, phi, eps_v, end, knobs: DiagnosticKnobs, after=0) -> int:
    """Start index of the window ending at ``end`` if it satisfies the critical-state criterion."""
    w = knobs.cs_window
    if end < 0 or eps_s[end] - eps_s[0] < w:
        return -1
    s = int(np.searchsorted(eps_s, eps_s[end] - w, side="right")) - 1
    s = max(s, 0)
    if s < after or end - s + 1 < knobs.cs_min_points:
        return -1
    x = eps_s[s:end + 1]
    if abs(_slope(x, phi[s:end + 1])) * w > knobs.cs_friction_tol_deg:
        return -1
    if abs(_slope(x, eps_v[s:end + 1])) > knobs.cs_dilatancy_tol:
        return -1
    return s


def detect_critical_state(eps_s, phi, eps_v, knobs: DiagnosticKnobs | None = None, after_peak=True) -> int:
    """Onset (index) of critical state in a test's time series, or -1.

    Criterion: the first window of equivalent strain ``cs_window`` (ending at a sample, starting
    at or after the friction peak when ``after_peak`` and a peak exists) over which both the
    least-squares drift of the friction angle (|dPhi/deps_s| x window) is at most
    ``cs_friction_tol_deg`` and the dilatancy |d eps_v / d eps_s| is at most
    ``cs_dilatancy_tol``. The onset is the window's start. eps_s must be non-decreasing.
    """
    kn = knobs or DiagnosticKnobs()
    e = np.asarray(eps_s, float)
    p = np.asarray(phi, float)
    v = np.asarray(eps_v, float)
    after = max(detect_peak(p, kn.peak_drop_deg), 0) if after_peak else 0
    for end in range(e.shape[0]):
        s = _cs_window_ok(e, p, v, end, kn, after)
        if s >= 0:
            return s
    return -1


def rates(t, values) -> np.ndarray:
    """Backward-difference rates of a series (NaN first), as the tracker computes them."""
    t = np.asarray(t, float)
    v = np.asarray(values, float)
    out = np.full(v.shape, np.nan)
    out[1:] = np.diff(v) / np.diff(t)
    return out


def dilation_series(eps_s, eps_v, window=0.01) -> np.ndarray:
    """Macro dilation angle [deg] from the least-squares slope d eps_v / d eps_s = 2 sin(psi)
    over a centred strain window (Eq. 2.9 smoothed)."""
    e = np.asarray(eps_s, float)
    v = np.asarray(eps_v, float)
    out = np.full(e.shape, np.nan)
    for k in range(e.shape[0]):
        m = np.abs(e - e[k]) <= 0.5 * window
        if m.sum() >= 3:
            out[k] = np.degrees(np.arcsin(np.clip(0.5 * _slope(e[m], v[m]), -1, 1)))
    return out


def moving_average(x, k=3) -> np.ndarray:
    """Centred moving average over k samples (NaNs ignored; ends use what is there)."""
    x = np.asarray(x, float)
    out = np.full(x.shape, np.nan)
    h = k // 2
    for i in range(x.shape[0]):
        seg = x[max(0, i - h):i + h + 1]
        seg = seg[np.isfinite(seg)]
        if seg.size:
            out[i] = seg.mean()
    return out


def summarize_test(series: dict, knobs: DiagnosticKnobs | None = None, psi_key="dilation_angle_micro",
                   smooth=3, residual_fraction=0.25) -> dict:
    """Peak friction, residual (critical-state) friction, maximum dilation of one test.

    series: arrays by output name (as ``run_biaxial`` returns), with equivalent_strain,
    volumetric_strain and friction_angle. Phi_cv is the mean friction angle from the
    critical-state onset on (``detect_critical_state``), or over the last ``residual_fraction`` of
    the test when no onset is found (``cs_found`` False). psi_max is the maximum of the
    ``smooth``-point moving average of ``psi_key`` (falling back to the windowed macro dilation).
    """
    kn = knobs or DiagnosticKnobs()
    es = np.asarray(series["equivalent_strain"], float)
    ev = np.asarray(series["volumetric_strain"], float)
    ph = np.asarray(series["friction_angle"], float)
    kp = int(np.nanargmax(ph))
    cs = detect_critical_state(es, ph, ev, kn)
    if cs >= 0:
        sl = slice(cs, None)
    else:
        sl = slice(int(math.floor((1 - residual_fraction) * es.shape[0])), None)
    psi = np.asarray(series[psi_key], float) if psi_key in series else dilation_series(es, ev)
    psi_s = moving_average(psi, smooth)
    out = {"phi_peak": float(ph[kp]), "strain_at_peak": float(es[kp]), "phi_cv": float(np.nanmean(ph[sl])),
           "psi_max": float(np.nanmax(psi_s)) if np.any(np.isfinite(psi_s)) else float("nan"),
           "cs_found": cs >= 0, "strain_at_cs": float(es[cs]) if cs >= 0 else float("nan"),
           "e_cs": float(np.nanmean(series["void_ratio"][sl])) if "void_ratio" in series else float("nan"),
           "p_cs": float(np.nanmean(series["p"][sl])) if "p" in series else float("nan")}
    if "sliding_percentage" in series:
        out["sliding_cs"] = float(np.nanmean(np.asarray(series["sliding_percentage"], float)[sl]))
        out["sliding_max"] = float(np.nanmax(series["sliding_percentage"]))
    return out


STRESS_DILATANCY_MODELS = {
    "sawtooth": ("Phi_peak = psi_max + Phi_cv", lambda psi, cv: psi + cv),
    "taylor": ("tan Phi_peak = tan psi_max + tan Phi_cv",
               lambda psi, cv: math.degrees(math.atan(math.tan(math.radians(psi)) + math.tan(math.radians(cv))))),
    "bolton": ("Phi_peak = 0.8 psi_max + Phi_cv", lambda psi, cv: 0.8 * psi + cv),
}


def stress_dilatancy(phi_peak, phi_cv, psi_max) -> dict:
    """Table 2.1: the peak friction predicted by the sawtooth, Taylor and Bolton relations (plane
    strain) from psi_max and Phi_cv, and their errors |predicted - Phi_peak| / Phi_peak [%]
    (``error_percent``) and on the tangents (``error_percent_tan``; the thesis' Table 2.1 quotes
    the Taylor relation's error this way: 5.77 % for its mu = 0.3 row)."""
    out = {}
    tp = math.tan(math.radians(phi_peak))
    for k, (_, f) in STRESS_DILATANCY_MODELS.items():
        pred = f(psi_max, phi_cv)
        out[k] = {"predicted": pred, "error_percent": 100.0 * abs(pred - phi_peak) / phi_peak,
                  "error_percent_tan": 100.0 * abs(math.tan(math.radians(pred)) - tp) / tp}
    return out


def stress_dilatancy_table(rows) -> tuple[list, str]:
    """rows: dicts with mu, phi_peak, phi_cv, psi_max. Returns (records, text table)."""
    recs = []
    lines = [f"{'mu':>5} {'Phi_peak':>9} {'Phi_cv':>7} {'psi_max':>8} " +
             " ".join(f"{k + ' err%':>13}" for k in STRESS_DILATANCY_MODELS)]
    for r in rows:
        sd = stress_dilatancy(r["phi_peak"], r["phi_cv"], r["psi_max"])
        rec = dict(r)
        for k, v in sd.items():
            rec[k + "_error"] = v["error_percent"]
            rec[k + "_predicted"] = v["predicted"]
        recs.append(rec)
        lines.append(f"{r['mu']:5.2f} {r['phi_peak']:9.2f} {r['phi_cv']:7.2f} {r['psi_max']:8.2f} " +
                     " ".join(f"{sd[k]['error_percent']:13.2f}" for k in STRESS_DILATANCY_MODELS))
    means = {k: float(np.mean([rec[k + "_error"] for rec in recs])) for k in STRESS_DILATANCY_MODELS} if recs else {}
    if recs:
        lines.append("mean errors: " + ", ".join(f"{k} {v:.2f} %" for k, v in means.items()) +
                     f"; best: {min(means, key=means.get)}")
    return recs, "\n".join(lines)


# ============================================================================ drivers
CHAPTER2_NAMES = ("friction_angle", "stress_contacts", "peak_sums", "peak", "critical_state", "strain",
                  "void_ratio", "sliding", "coordination", "fabric")
CHAPTER2_CCB_NAMES = ("ccb_strain_rate", "dilation_angle", "critical_state_criterion", "mechanisms")


def run_biaxial(cell, lateral_stress, axial_strain, increments, steps_per_increment=None, strain_rate=None,
                names=CHAPTER2_NAMES, knobs: DiagnosticKnobs | None = None, axis=1, progress=None,
                record_fields=()) -> dict:
    """Drained biaxial test: compress along ``axis`` by ``axial_strain`` (> 0, compression) in
    ``increments`` equal strain increments while the other normal stress is held at
    -``lateral_stress`` (servo), evaluating the diagnostics after each increment.

    steps_per_increment, or strain_rate (axial, 1/time): DEM steps per increment.
    record_fields: increment indices at which to keep (pos, displacement over that increment,
    dt) for velocity-field plots. Returns arrays by output name, with axial_strain, time,
    stress_xx, stress_yy, p, q, plus "fields" and "tracker".
    """
    dim = cell.dim
    if dim != 2:
        raise ValueError("run_biaxial: 2D cells only")
    if not axial_strain > 0 or increments < 1:
        raise ValueError(f"run_biaxial: axial_strain {axial_strain!r} > 0 and increments {increments!r} >= 1 needed")
    de_ax = axial_strain / increments
    if steps_per_increment is None:
        if strain_rate is None:
            raise ValueError("run_biaxial: give steps_per_increment or strain_rate")
        steps_per_increment = max(1, int(math.ceil(de_ax / (strain_rate * cell.sim.dt))))
    names = tuple(names)
    if "friction_angle" not in names:
        names = ("friction_angle",) + names
    for req in ("strain", "void_ratio"):
        if req not in names:
            names = names + (req,)
    tr = DiagnosticsTracker(names, dim, knobs)
    nv = cell.nv
    de = np.zeros(nv)
    de[axis] = -de_ax
    target = np.full(nv, np.nan)
    other = 1 - axis
    target[other] = -float(lateral_stress)
    cols = {k: [] for k in tr.outputs}
    extra = {"axial_strain": [], "time": [], "stress_xx": [], "stress_yy": [], "p": [], "q": []}
    fields_out = {}
    eps_ax = 0.0

    def record(vals):
        for k in tr.outputs:
            cols[k].append(vals[k])
        s = cell.stress_tensor()
        inv = invariants(s)
        extra["axial_strain"].append(eps_ax)
        extra["time"].append(cell.sim.time)
        extra["stress_xx"].append(float(s[0, 0]))
        extra["stress_yy"].append(float(s[1, 1]))
        extra["p"].append(inv["p"])
        extra["q"].append(inv["q"])

    record(tr.evaluate(cell))
    for k in range(increments):
        keep = k in record_fields
        if keep:
            p0 = cell.sim.state.pos.copy()
            h0 = cell.sim.cell.h.copy()
            t0 = cell.sim.time
        cell.deform(de, stress_target=target, steps=steps_per_increment)
        eps_ax += de_ax
        if keep:
            fields_out[k] = _field_record(cell, p0, h0, t0)
        record(tr.evaluate(cell))
        if progress is not None:
            progress(k, {kk: v[-1] for kk, v in cols.items()})
    out = {k: np.asarray(v, float) for k, v in cols.items()}
    out.update({k: np.asarray(v, float) for k, v in extra.items()})
    out["fields"] = fields_out
    out["tracker"] = tr
    return out


def _field_record(cell, p0, h0, t0):
    sim = cell.sim
    pos = sim.state.pos
    if any(sim.cell.periodic):
        s1 = pos @ np.linalg.inv(sim.cell.h).T
        s0 = p0 @ np.linalg.inv(h0).T
        ds = s1 - s0
        ds -= np.round(ds)
        dx = (s0 + ds) @ sim.cell.h.T - p0
    else:
        dx = pos - p0
    return {"pos": pos.copy(), "dx": dx, "dt": sim.time - t0, "radius": sim.radius.copy()}


# ============================================================================ velocity field
def fluctuating_velocity(pos, vel, mode="strips", bins=8, weights=None):
    """Reynolds decomposition with space averaging (Fig. 2.15): vel = mean + fluctuation.

    mode "strips": the mean of each velocity component is averaged over ``bins`` strips along its
    own direction (u_x over strips of x, u_y over strips of y), i.e. the mean field
    u_x(x), u_y(y) of a biaxial test, interpolated linearly between strip centres;
    "grid": the mean of both components over a bins x bins grid (piecewise constant);
    "affine": the least-squares affine field a + G x.
    weights: per-grain weights (e.g. areas) for the averages. Returns (fluctuation, mean).
    """
    pos = np.asarray(pos, float)
    vel = np.asarray(vel, float)
    n, dim = pos.shape
    w = np.ones(n) if weights is None else np.asarray(weights, float)
    mean = np.zeros_like(vel)
    if mode == "affine":
        X = np.hstack([np.ones((n, 1)), pos]) * np.sqrt(w)[:, None]
        coef, *_ = np.linalg.lstsq(X, vel * np.sqrt(w)[:, None], rcond=None)
        mean = np.hstack([np.ones((n, 1)), pos]) @ coef
    elif mode == "strips":
        for a in range(dim):
            x = pos[:, a]
            edges = np.linspace(x.min(), x.max() + 1e-12, bins + 1)
            k = np.clip(np.searchsorted(edges, x, side="right") - 1, 0, bins - 1)
            sw = np.bincount(k, weights=w, minlength=bins)
            sv = np.bincount(k, weights=w * vel[:, a], minlength=bins)
            cx = np.bincount(k, weights=w * x, minlength=bins)
            ok = sw > 0
            centres, means = cx[ok] / sw[ok], sv[ok] / sw[ok]
            mean[:, a] = _interp_linear(x, centres, means)
    elif mode == "grid":
        lo, hi = pos.min(axis=0), pos.max(axis=0) + 1e-12
        k = np.clip(((pos - lo) / (hi - lo) * bins).astype(int), 0, bins - 1)
        key = k[:, 0] * bins + k[:, 1]
        sw = np.bincount(key, weights=w, minlength=bins * bins)
        for a in range(dim):
            sv = np.bincount(key, weights=w * vel[:, a], minlength=bins * bins)
            mean[:, a] = (sv / np.maximum(sw, 1e-300))[key]
    else:
        raise ValueError(f"fluctuating_velocity.mode: {mode!r}; allowed: 'strips', 'grid', 'affine'")
    return vel - mean, mean


def _interp_linear(x, xp, fp):
    """Piecewise-linear interpolation, extrapolated linearly beyond the end points."""
    y = np.interp(x, xp, fp)
    if xp.shape[0] >= 2:
        lo, hi = x < xp[0], x > xp[-1]
        y[lo] = fp[0] + (x[lo] - xp[0]) * (fp[1] - fp[0]) / (xp[1] - xp[0])
        y[hi] = fp[-1] + (x[hi] - xp[-1]) * (fp[-1] - fp[-2]) / (xp[-1] - xp[-2])
    return y


def plot_fluctuating_velocity(ax, pos, fluct, radius=None, title=None, cmap="viridis"):
    """Quiver plot of a fluctuating velocity field coloured by magnitude (Fig. 2.15)."""
    from matplotlib.collections import PatchCollection
    from matplotlib.patches import Circle

    mag = np.linalg.norm(fluct, axis=1)
    if radius is not None:
        ax.add_collection(PatchCollection([Circle(p, r) for p, r in zip(pos, radius)], facecolor="0.9",
                                          edgecolor="0.6", linewidth=0.2))
    q = ax.quiver(pos[:, 0], pos[:, 1], fluct[:, 0], fluct[:, 1], mag, cmap=cmap, angles="xy")
    ax.set_aspect("equal")
    ax.autoscale_view()
    if title:
        ax.set_title(title)
    return q


def plot_ccb(ax, cell, loop=None, **kw):
    """The cell's grains and its CCB (Fig. 2.7)."""
    from matplotlib.collections import PatchCollection
    from matplotlib.patches import Circle

    sim = cell.sim
    loop = loop or _ccb.from_cell(cell)
    ax.add_collection(PatchCollection([Circle(p, r) for p, r in zip(sim.state.pos, sim.radius)],
                                      facecolor="0.85", edgecolor="0.5", linewidth=0.2))
    if loop is not None:
        p = np.vstack([loop.points, loop.points[:1]])
        ax.plot(p[:, 0], p[:, 1], "r-", lw=1.0, **kw)
    ax.set_aspect("equal")
    ax.autoscale_view()


# ============================================================================ critical state line
CSL_PRESSURES_KPA = (8.7, 21.7, 43.5, 87.0, 174.0, 348.0, 696.0)


def csl_pressures(reference=100.0, at_kpa=87.0) -> tuple:
    """The thesis' CSL pressures scaled so that ``at_kpa`` maps to ``reference`` scene units."""
    return tuple(p * reference / at_kpa for p in CSL_PRESSURES_KPA)


def fit_csl(p, e, p_ref) -> dict:
    """Least-squares critical state line e = Gamma - lambda log10(p / p_ref)."""
    x = np.log10(np.asarray(p, float) / p_ref)
    y = np.asarray(e, float)
    A = np.vstack([np.ones_like(x), -x]).T
    (gamma, lam), *_ = np.linalg.lstsq(A, y, rcond=None)
    res = y - A @ np.array([gamma, lam])
    ss = float(np.sum((y - y.mean()) ** 2))
    return {"lambda": float(lam), "Gamma": float(gamma), "p_ref": float(p_ref),
            "r2": 1.0 - float(np.sum(res**2)) / ss if ss > 0 else 1.0}


def save_run(out: dict, directory: str, name: str):
    """Write a study's summary numbers to ``<name>.json`` and its series to ``<name>.npz``.

    ``out["series"]`` is one dict of arrays or a list of them (one per test); its arrays are saved
    as ``<key>_<i>``. Everything else in ``out`` goes to the JSON, numpy scalars as numbers, other
    objects as their ``str``; the keys ``series``, ``fields`` and ``tracker`` are left out at any
    depth. ``directory`` is created if missing. The Chapter 2 examples use it for the docs' tables.
    """
    import json
    import os

    os.makedirs(directory, exist_ok=True)

    def clean(v):
        if isinstance(v, dict):
            return {str(k): clean(x) for k, x in v.items() if k not in ("series", "fields", "tracker")}
        if isinstance(v, (list, tuple)):
            return [clean(x) for x in v]
        if isinstance(v, (np.floating, np.integer, np.bool_)):
            return v.item()
        return v if isinstance(v, (int, float, str, bool, type(None))) else str(v)

    with open(os.path.join(directory, name + ".json"), "w") as f:
        json.dump(clean({k: v for k, v in out.items() if k != "series"}), f, indent=1)
    series = out["series"] if isinstance(out["series"], list) else [out["series"]]
    arrays = {f"{k}_{i}": v for i, s in enumerate(series) for k, v in s.items() if isinstance(v, np.ndarray)}
    np.savez_compressed(os.path.join(directory, name + ".npz"), **arrays)


def parallel_map(fn, items, workers=1) -> list:
    """[fn(x) for x in items], in ``workers`` forked processes when workers > 1 (each runs the
    engine's serial kernels; fn and the items' results must pickle; fn must be importable, e.g.
    module-level in the script run)."""
    items = list(items)
    if workers <= 1 or len(items) <= 1:
        return [fn(x) for x in items]
    import multiprocessing as mp

    with mp.get_context("fork").Pool(min(workers, len(items))) as pool:
        return pool.map(fn, items, chunksize=1)


def _csl_one(args):
    make_cell, p, kw = args
    cell = make_cell(p)
    s = run_biaxial(cell, p, **kw)
    summ = summarize_test(s, kw.get("knobs"))
    return p, summ, {k: v for k, v in s.items() if isinstance(v, np.ndarray)}


def critical_state_line(make_cell, pressures, axial_strain=0.3, increments=60, steps_per_increment=None,
                        strain_rate=None, p_ref=None, knobs=None, workers=1, names=CHAPTER2_NAMES) -> dict:
    """Pressure sweep to critical state and the CSL (thesis Sec. 3.4 procedure).

    make_cell(p) -> a consolidated 2D Cell at isotropic pressure p; each is sheared in drained
    biaxial compression at constant lateral stress p (``run_biaxial``), and its critical state
    (p_cs, e_cs, Phi_cs) is read from the test's series (``summarize_test``). The CSL
    e = Gamma - lambda log10(p / p_ref) is fitted through (p_cs, e_cs); p_ref defaults to the
    geometric mean of the pressures. workers > 1 runs tests in forked processes (make_cell must
    then be a module-level function).
    """
    kw = {"axial_strain": axial_strain, "increments": increments, "steps_per_increment": steps_per_increment,
          "strain_rate": strain_rate, "knobs": knobs, "names": names}
    jobs = [(make_cell, float(p), kw) for p in pressures]
    res = parallel_map(_csl_one, jobs, workers)
    pcs = np.array([r[1]["p_cs"] for r in res])
    ecs = np.array([r[1]["e_cs"] for r in res])
    phis = np.array([r[1]["phi_cv"] for r in res])
    p_ref = float(np.exp(np.mean(np.log(pcs)))) if p_ref is None else float(p_ref)
    fit = fit_csl(pcs, ecs, p_ref)
    return {"pressures": np.array([r[0] for r in res]), "p_cs": pcs, "e_cs": ecs, "phi_cs_each": phis,
            "Phi_cs": float(np.mean(phis)), "cs_found": np.array([r[1]["cs_found"] for r in res]),
            **fit, "series": [r[2] for r in res]}


def plot_csl(ax, result):
    """e versus log10 p at critical state with the fitted line."""
    p, e = result["p_cs"], result["e_cs"]
    ax.semilogx(p, e, "o", label="critical states")
    pp = np.geomspace(p.min(), p.max(), 50)
    ax.semilogx(pp, result["Gamma"] - result["lambda"] * np.log10(pp / result["p_ref"]), "-",
                label=f"CSL: lambda={result['lambda']:.4f}, Gamma={result['Gamma']:.4f} at p_ref={result['p_ref']:.3g}")
    ax.set_xlabel("p")
    ax.set_ylabel("e")
    ax.legend()


def plot_series(ax, x, series: dict, keys, xlabel="", ylabel="", mark=None):
    """Several series against x; ``mark`` = x value of a vertical marker (e.g. CS onset)."""
    for k in keys:
        ax.plot(x, series[k], label=k)
    if mark is not None and np.isfinite(mark):
        ax.axvline(mark, color="g", lw=1)
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.legend(fontsize="small")


def plot_drained(axial_strain, q_over_p, volumetric_strain, friction_angle, title="", peak=None, path=None,
                 show=False, dpi=100):
    """The three panels of a drained compression test against the axial strain (in %): q / p, the
    volumetric strain (compression +, in %) and the mobilized friction angle with ``peak`` dashed
    (default: the largest angle plotted). Saves to ``path`` when given, shows it when ``show``;
    returns the figure. The RVE examples (2D biaxial, 3D triaxial, 3D clones) draw their summary
    with it."""
    import matplotlib.pyplot as plt

    ea = 100 * np.asarray(axial_strain, float)
    phi = np.asarray(friction_angle, float)
    fig, ax = plt.subplots(1, 3, figsize=(13, 3.8))
    ax[0].plot(ea, q_over_p, ".-")
    ax[0].set_ylabel("q / p")
    ax[1].plot(ea, 100 * np.asarray(volumetric_strain, float), ".-")
    ax[1].set_ylabel("volumetric strain (%), compression +")
    ax[2].plot(ea, phi, ".-")
    ax[2].axhline(np.nanmax(phi) if peak is None else peak, color="0.6", ls="--", lw=0.8)
    ax[2].set_ylabel("mobilized friction angle (deg)")
    for a in ax:
        a.set_xlabel("axial strain (%)")
        a.grid(alpha=0.3)
    fig.suptitle(title)
    fig.tight_layout()
    if path:
        fig.savefig(path, dpi=dpi)
    if show:
        plt.show()
    return fig


__all__ = ["NAMES", "DiagnosticsTracker", "DiagnosticKnobs", "outputs_of", "contact_frame", "contact_p_tau",
           "force_sums", "ccb_kinematics", "classify_mechanisms", "dilation_angle_of", "detect_peak",
           "detect_critical_state", "rates", "dilation_series", "moving_average", "summarize_test",
           "stress_dilatancy", "stress_dilatancy_table", "STRESS_DILATANCY_MODELS", "run_biaxial",
           "fluctuating_velocity", "plot_fluctuating_velocity", "plot_ccb", "CSL_PRESSURES_KPA", "csl_pressures",
           "fit_csl", "critical_state_line", "parallel_map", "save_run", "plot_csl", "plot_series", "plot_drained",
           "CHAPTER2_NAMES",
           "CHAPTER2_CCB_NAMES"]
