"""The built-in diagnostics (thesis Chapter 2 and the usual packing measures), one function each.

Each is registered with :func:`rve.diagnostics.registry.register`; the table of names, outputs
and thesis equations is in docs/diagnostics.md. They read the cell through one
:class:`rve.diagnostics.evaluation.Evaluation`.
"""

from __future__ import annotations

import numpy as np

from ..homogenize import fabric_tensor, invariants
from .criteria import _cs_window_ok, detect_peak
from .micro import classify_mechanisms, contact_p_tau, dilation_angle_of, force_sums
from .registry import register


def _sum_names(dim):
    base = ["sum_fr", "sum_ft"] + [f"sum_f{a + 1}" for a in range(dim)]
    return tuple(base + ["rate_" + b for b in base])


@register("friction_angle", ("friction_angle",))
def _friction_angle(ev):
    return {"friction_angle": ev.inv["friction_angle"]}


@register("stress_contacts", ("p_contacts", "tau_max_contacts", "friction_angle_contacts"))
def _stress_contacts(ev):
    b, f, n = ev.all_contacts
    V = ev.cell.volume()
    if ev.dim == 2:
        p, tau = contact_p_tau(b, f, n, V)
    else:
        from ..homogenize import contact_stress

        inv = invariants(contact_stress(b, f, V))
        lam = inv["principal"]
        p, tau = inv["p"], 0.5 * float(lam[0] - lam[-1])
    phi = float(np.degrees(np.arcsin(np.clip(tau / p, 0.0, 1.0)))) if p > 0 else 0.0
    return {"p_contacts": p, "tau_max_contacts": tau, "friction_angle_contacts": phi}


@register("peak_sums", _sum_names)
def _peak_sums(ev):
    c = ev.contacts
    s = force_sums(c.force, c.normal)
    out = dict(s)
    for k, v in s.items():
        out["rate_" + k] = ev.rate(k, v)
    return out


@register("peak", ("peak_reached", "friction_angle_peak", "strain_at_peak"), needs=("history",))
def _peak(ev):
    h = ev.history
    k = detect_peak(np.asarray(h["phi"]), ev.knobs.peak_drop_deg)
    kmax = int(np.argmax(h["phi"]))
    return {
        "peak_reached": 1.0 if k >= 0 else 0.0,
        "friction_angle_peak": float(h["phi"][kmax]),
        "strain_at_peak": float(h["eps_s"][kmax]),
    }


@register(
    "critical_state",
    ("critical_state_reached", "strain_at_critical_state", "friction_angle_cs", "void_ratio_cs"),
    needs=("history",),
)
def _critical_state(ev):
    t = ev.tracker
    h = ev.history
    kn = ev.knobs
    if t._cs_onset < 0:
        after = detect_peak(np.asarray(h["phi"]), kn.peak_drop_deg)
        s = _cs_window_ok(
            np.asarray(h["eps_s"]),
            np.asarray(h["phi"]),
            np.asarray(h["eps_v"]),
            len(h["eps_s"]) - 1,
            kn,
            max(after, 0),
        )
        if s >= 0:
            t._cs_onset = s
    if t._cs_onset < 0:
        nan = float("nan")
        return {
            "critical_state_reached": 0.0,
            "strain_at_critical_state": nan,
            "friction_angle_cs": nan,
            "void_ratio_cs": nan,
        }
    s = t._cs_onset
    return {
        "critical_state_reached": 1.0,
        "strain_at_critical_state": float(h["eps_s"][s]),
        "friction_angle_cs": float(np.mean(h["phi"][s:])),
        "void_ratio_cs": float(np.mean(h["e"][s:])),
    }


@register(
    "ccb_strain_rate",
    (
        "ccb_rate_xx",
        "ccb_rate_yy",
        "ccb_rate_xy",
        "applied_rate_xx",
        "applied_rate_yy",
        "applied_rate_xy",
        "ccb_rate_error",
        "ccb_links",
        "ccb_area",
    ),
    needs=("kinematics", "ccb"),
    dims=(2,),
)
def _ccb_strain_rate(ev):
    nan = float("nan")
    iv = ev.ccb_interval
    de = ev.applied_increment
    dt = ev.dt
    ar = de / dt if de is not None and dt > 0 else np.full((2, 2), nan)
    out = {
        "applied_rate_xx": float(ar[0, 0]),
        "applied_rate_yy": float(ar[1, 1]),
        "applied_rate_xy": float(ar[0, 1]),
    }
    if iv is None:
        out.update(
            {
                "ccb_rate_xx": nan,
                "ccb_rate_yy": nan,
                "ccb_rate_xy": nan,
                "ccb_rate_error": nan,
                "ccb_links": nan,
                "ccb_area": nan,
            }
        )
        return out
    r = iv["eps"] / dt
    na = float(np.linalg.norm(ar))
    err = float(np.linalg.norm(r - ar) / na) if na > 0 else nan
    out.update(
        {
            "ccb_rate_xx": float(r[0, 0]),
            "ccb_rate_yy": float(r[1, 1]),
            "ccb_rate_xy": float(r[0, 1]),
            "ccb_rate_error": err,
            "ccb_links": float(iv["links"]),
            "ccb_area": float(iv["area"]),
        }
    )
    return out


@register(
    "dilation_angle", ("dilation_angle_micro", "dilation_angle_macro"), needs=("kinematics", "ccb"), dims=(2,)
)
def _dilation_angle(ev):
    iv = ev.ccb_interval
    de = ev.applied_increment
    micro = (
        float(np.degrees(np.arcsin(np.clip(iv["kin"]["sin_psi"], -1, 1))))
        if iv is not None and np.isfinite(iv["kin"]["sin_psi"])
        else float("nan")
    )
    macro = dilation_angle_of(de) if de is not None else float("nan")
    return {"dilation_angle_micro": micro, "dilation_angle_macro": macro}


@register(
    "critical_state_criterion",
    ("cs_sum_d_ut_rate", "cs_sum_d_ddelta_ur", "cs_criterion_residual"),
    needs=("kinematics", "ccb"),
    dims=(2,),
)
def _critical_state_criterion(ev):
    iv = ev.ccb_interval
    if iv is None:
        nan = float("nan")
        return {"cs_sum_d_ut_rate": nan, "cs_sum_d_ddelta_ur": nan, "cs_criterion_residual": nan}
    A, B = iv["kin"]["A"], iv["kin"]["B"]
    den = abs(A) + abs(B)
    return {
        "cs_sum_d_ut_rate": A,
        "cs_sum_d_ddelta_ur": B,
        "cs_criterion_residual": (A - B) / den if den > 0 else float("nan"),
    }


@register("sliding", ("sliding_percentage",))
def _sliding(ev):
    c = ev.contacts
    nodes = int(c.n_nodes.sum())
    return {"sliding_percentage": 100.0 * float(c.n_sliding.sum()) / nodes if nodes else 0.0}


#: the thresholds of ``sliding_thresholds``: a contact counts when |f_t| >= (1 - eps) mu f_n
SLIDING_EPS = (0.0, 0.01, 0.05, 0.10)
SLIDING_THRESHOLD_KEYS = tuple(f"sliding_eps{int(round(100 * e)):02d}" for e in SLIDING_EPS) + (
    "sliding_force_weighted",
)


@register("sliding_thresholds", SLIDING_THRESHOLD_KEYS)
def _sliding_thresholds(ev):
    """Percentage of grain-grain contacts whose friction is mobilized to within eps of the
    Coulomb limit, |f_t| >= (1 - eps) mu f_n (pair mu = the smaller of the two grains'; f of the
    pair's resultant), for each eps of SLIDING_EPS, and the normal-force-weighted percentage of
    the contacts at the limit (sum f_n over the engine's sliding contacts / sum f_n)."""
    c = ev.contacts
    if c.n == 0:
        return {k: float("nan") for k in SLIDING_THRESHOLD_KEYS}
    fn = np.einsum("ij,ij->i", c.force, c.normal)
    ft = np.linalg.norm(c.force - fn[:, None] * c.normal, axis=1)
    mu = ev.sim.state.mu
    lim = np.minimum(mu[c.i], mu[c.j]) * np.abs(fn)
    ok = lim > 0
    ratio = np.where(ok, ft / np.where(ok, lim, 1.0), 0.0)
    # (1 - 1e-9): a force capped at the limit by the engine reads as at the limit after rounding
    out = {
        k: 100.0 * float(np.mean(ratio >= (1.0 - e) * (1.0 - 1e-9)))
        for k, e in zip(SLIDING_THRESHOLD_KEYS, SLIDING_EPS)
    }
    w = np.abs(fn)
    flag = c.n_sliding > 0
    out["sliding_force_weighted"] = 100.0 * float(w[flag].sum() / w.sum()) if w.sum() > 0 else float("nan")
    return out


@register(
    "mechanisms",
    ("percentage_sliding", "percentage_rolling", "percentage_rotation", "percentage_static"),
    needs=("kinematics",),
    dims=(2,),
)
def _mechanisms(ev):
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
    code = classify_mechanisms(
        c.branch,
        c.point - pos[c.i],
        dx[c.i],
        dx[c.j],
        dth[c.i],
        dth[c.j],
        sl,
        lref,
        ev.knobs.static_tol,
        ev.knobs.rolling_ratio,
    )
    frac = np.bincount(code, minlength=4) / code.shape[0] * 100.0
    return {key: float(v) for key, v in zip(keys, frac)}


@register("coordination", ("coordination", "mechanical_coordination"))
def _coordination(ev):
    c = ev.contacts
    sim = ev.sim
    n = sim.state.n
    cnt = np.bincount(c.i, minlength=n) + np.bincount(c.j, minlength=n)
    wall_cnt = np.zeros(n, np.int64)
    if sim.walls:
        wall_cnt = (sim._wout["nc"] > 0).sum(axis=1)
    z = 2.0 * c.n / max(n, 1)
    ok = (cnt + wall_cnt) > ev.knobs.rattler_contacts
    m = ok[c.i] & ok[c.j]
    nok = int(ok.sum())
    zm = (2.0 * int(m.sum()) + int(wall_cnt[ok].sum())) / nok if nok else 0.0
    return {"coordination": z, "mechanical_coordination": zm}


@register("fabric", ("fabric_anisotropy", "fabric_direction"))
def _fabric(ev):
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


@register("void_ratio", ("void_ratio", "porosity"))
def _void_ratio(ev):
    e = float(ev.cell.void_ratio())
    return {"void_ratio": e, "porosity": e / (1.0 + e)}


@register("strain", ("equivalent_strain", "volumetric_strain"))
def _strain(ev):
    return {"equivalent_strain": ev.eps_s, "volumetric_strain": ev.eps_v}
