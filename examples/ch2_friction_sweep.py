"""Peak strength, maximum dilation and residual strength versus inter-particle friction
(thesis Fig. 2.11 and Table 2.1, Eq. 2.9-2.10).

One dense sample of the Chapter 2 recipe (polydisperse discs, mean diameter 0.6, +/-66.74 %,
k_n = k_t = 7.5e4, isotropic pressure 100; a periodic cell, or the thesis' wall-bounded box with
``FEMDEM_CH2_MODE=box``) is sheared in drained biaxial
compression (lateral stress held at 100) once for each inter-particle friction coefficient
mu = 0.1, 0.2, ..., 0.9: the same grains, the same consolidated state, only mu changes (after a
short isotropic hold at the new mu). From each test's series (``rve.diagnostics.summarize_test``):

* Phi_peak, the maximum mobilized friction angle (Eq. 2.2);
* psi_max, the maximum dilation angle from a closed-connected boundary of the contact graph
  (Eq. 2.10; 3-sample moving average), and the macro one from the applied strain (Eq. 2.9);
* Phi_cv, the residual friction: the mean friction angle from the critical-state onset
  (``detect_critical_state``) on, or over the last quarter of the test when no onset is found.

Table 2.1 then checks the plane-strain stress-dilatancy relations (sawtooth, Taylor, Bolton)
against the measured Phi_peak; the thesis finds Bolton's the most accurate and the residual
strength independent of mu above ~0.4.

**The documented number**: Phi_peak(mu = 0.9) - Phi_peak(mu = 0.1), the gain of peak strength over
the sweep. Full size (1438 discs, 25 % axial strain, two tests at a time on 2 cores: 291 s, a
test alone takes 47-63 s): 16.5 deg (Phi_peak 15.3 deg at mu = 0.1 to 31.8 deg at mu = 0.9);
see docs/diagnostics.md for the measured table.
The smoke run (``FEMDEM_SMOKE=1``: 100 discs, mu = 0.1 and 0.5) asserts SMOKE_RANGE (a positive
gain).

Run it: ``python examples/ch2_friction_sweep.py [out_dir]`` (writes ch2_friction_sweep.png).
"""

from __future__ import annotations

import os
import sys
import time

import numpy as np

try:
    import rve  # noqa: F401
except ImportError:  # a checkout without `pip install -e .`
    sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
from rve import diagnostics as D
from rve.packing import chapter2_recipe

NAMES = D.CHAPTER2_NAMES + ("dilation_angle",)
SMOKE_RANGE = (2.0, 30.0)  # Phi_peak(mu max) - Phi_peak(mu min) [deg], smoke size (9.5 when written)
_BASE: dict = {}  # the consolidated sample, shared with forked workers
MODE = os.environ.get("FEMDEM_CH2_MODE", "periodic")  # or "box": the thesis' wall-bounded container


def setup(smoke: bool | None = None) -> dict:
    from rve.util.smoke import smoke_requested

    if smoke_requested(smoke):
        return {
            "n": 100,
            "mus": (0.1, 0.5),
            "axial_strain": 0.04,
            "increments": 8,
            "strain_rate": 0.05,
            "pressure": 100.0,
            "mode": MODE,
            "seed": 1,
            "hold_steps": 500,
            "workers": 1,
        }
    return {
        "n": 1438,
        "mus": tuple(round(0.1 * k, 1) for k in range(1, 10)),
        "axial_strain": 0.25,
        "increments": 100,
        "strain_rate": 0.02,
        "pressure": 100.0,
        "mode": MODE,
        "seed": 0,
        "hold_steps": 2000,
        "workers": 2,
    }


def _shear(mu: float) -> dict:
    """One drained biaxial test of the shared sample at friction mu (run in a worker)."""
    cfg, cell = _BASE["cfg"], _BASE["cell"]
    cell.restore(_BASE["snap"])
    cell.sim.state.mu[:] = mu
    p = cfg["pressure"]
    # a hold at the new friction (axial strain fixed, lateral stress servoed as in the test):
    # tangential forces above mu f_n relax first
    cell.deform(np.zeros(3), stress_target=np.array([-p, np.nan, np.nan]), steps=cfg["hold_steps"])
    t = time.perf_counter()
    s = D.run_biaxial(
        cell, p, cfg["axial_strain"], cfg["increments"], strain_rate=cfg["strain_rate"], names=NAMES
    )
    s.pop("tracker")
    s.pop("fields")
    summ = D.summarize_test(s, psi_key="dilation_angle_micro")
    summ["psi_max_macro"] = D.summarize_test(s, psi_key="dilation_angle_macro")["psi_max"]
    summ["mu"] = mu
    summ["seconds"] = time.perf_counter() - t
    return {"summary": summ, "series": s}


def run(cfg: dict) -> dict:
    t0 = time.perf_counter()
    cell, consolidation = chapter2_recipe(
        n=cfg["n"], mode=cfg["mode"], seed=cfg["seed"], pressure=cfg["pressure"], mu=0.5
    )
    _BASE.update({"cfg": cfg, "cell": cell, "snap": cell.snapshot()})
    t1 = time.perf_counter()
    tests = D.parallel_map(_shear, cfg["mus"], cfg["workers"])
    t2 = time.perf_counter()
    rows = [t["summary"] for t in tests]
    recs, table = D.stress_dilatancy_table(rows)
    mus = np.array([r["mu"] for r in rows])
    cv = np.array([r["phi_cv"] for r in rows])
    hi = mus >= 0.4 - 1e-9
    return {
        "number": rows[-1]["phi_peak"] - rows[0]["phi_peak"],
        "rows": recs,
        "table": table,
        "phi_cv_spread_mu_ge_0.4": float(np.ptp(cv[hi])) if hi.sum() > 1 else float("nan"),
        "series": [t["series"] for t in tests],
        "config": cfg,
        "consolidation": consolidation,
        "seconds": {"consolidation": t1 - t0, "tests": t2 - t1},
    }


def plot(out: dict, path: str):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rows = out["rows"]
    mu = [r["mu"] for r in rows]
    fig, axs = plt.subplots(1, 2, figsize=(11, 4.5))
    axs[0].plot(mu, [r["phi_peak"] for r in rows], "r-o", label="peak friction Phi_peak")
    axs[0].plot(mu, [r["psi_max"] for r in rows], "b-o", label="max dilation psi_max (Eq. 2.10)")
    axs[0].plot(mu, [r["psi_max_macro"] for r in rows], "b--", label="max dilation (applied strain, Eq. 2.9)")
    axs[0].plot(mu, [r["phi_cv"] for r in rows], "g-o", label="residual friction Phi_cv")
    axs[0].set_xlabel("inter-particle friction mu")
    axs[0].set_ylabel("angle [deg]")
    axs[0].set_title("Fig. 2.11")
    axs[0].legend(fontsize="small")
    for s, r in zip(out["series"], rows):
        axs[1].plot(s["equivalent_strain"], s["friction_angle"], lw=0.8, label=f"mu={r['mu']}")
    axs[1].set_xlabel("equivalent strain eps_s")
    axs[1].set_ylabel("Phi [deg]")
    axs[1].legend(fontsize="x-small", ncol=3)
    fig.tight_layout()
    fig.savefig(path, dpi=120)


if __name__ == "__main__":
    cfg = setup()
    out = run(cfg)
    print(out["table"])
    for r in out["rows"]:
        print(
            f"mu={r['mu']:.1f}: Phi_peak {r['phi_peak']:.2f}, Phi_cv {r['phi_cv']:.2f} "
            f"(cs found: {r['cs_found']}), "
            f"psi_max {r['psi_max']:.2f} (applied strain {r['psi_max_macro']:.2f}), {r['seconds']:.0f} s"
        )
    print(
        f"Phi_peak(mu max) - Phi_peak(mu min) = {out['number']:.2f} deg; spread of Phi_cv for mu >= 0.4: "
        f"{out['phi_cv_spread_mu_ge_0.4']:.2f} deg"
    )
    print("seconds:", {k: round(v, 1) for k, v in out["seconds"].items()})
    d = sys.argv[1] if len(sys.argv) > 1 else "."
    D.save_run(out, d, "ch2_friction_sweep")
    plot(out, os.path.join(d, "ch2_friction_sweep.png"))
