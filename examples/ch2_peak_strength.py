"""Peak strength and its micromechanical conditions (thesis Figs. 2.4-2.6, Eq. 2.2-2.5).

The thesis' first Chapter 2 example: 1438 polydisperse discs (mean diameter 0.6, +/-66.74 %),
inter-particle friction mu = 0.5, k_n = k_t = 7.5e4, in a box with frictionless walls,
consolidated isotropically to 100 units of pressure, then compressed along y while the lateral
stress is held at 100 (a drained biaxial test). It finds Phi_peak = 29.25 deg at ~3.56 % axial
strain and shows that at the peak

* the mobilized friction angle Phi (Eq. 2.2) is at its maximum, hence (Eq. 2.3) p and tau_max
  are too, and so (Eq. 2.4-2.5) are the contact sums sum f_r, sum |f_t|, sum |f_1|, sum |f_2|;
* past the peak sum |f_2| (vertical) falls faster than sum |f_1| ("buckling" of force chains).

Here the same recipe (``rve.packing.chapter2_recipe``: linear springs, explicit leapfrog DEM
with local damping 0.3; the thesis used implicit contact dynamics) is run in a periodic cell (the
RVE of FE²; ``FEMDEM_CH2_MODE=box`` runs the thesis' wall-bounded container instead) with the
diagnostics ``friction_angle``, ``stress_contacts`` (p and tau_max from the contact frames, the
expressions after Eq. 2.3), ``peak_sums`` (Eq. 2.5 with rates) and ``peak``.

**The documented number**: the peak friction angle Phi_peak. docs/diagnostics.md gives it as a
mean over seeds with the lag of each Eq. 2.5 sum's maximum behind Phi's, from ``--seeds``
(400 discs at fine increments; ``--write`` rewrites the doc's block). The 1438-disc single-seed
numbers this text quoted were measured before the RVE-response fix of issue 12 and were not
rerun. The smoke size (``FEMDEM_SMOKE=1``: 100 discs, 4 % axial strain) only runs end to end: it
is too small and too short for a peak-strength claim (the suite's Chapter 2 outcomes are tested
on tests/examples/test_ch2_critical_state.py's sample).

Run it: ``python examples/ch2_peak_strength.py [out_dir]`` (writes ch2_peak_strength.png), or
``python examples/ch2_peak_strength.py --seeds 0 1 2 --n 400 --increments 240 --axial-strain 0.06
[--mode box --aspect thesis] [--write]`` for the seed table.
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
from rve.util.docblock import replace_doc_block

NAMES = ("friction_angle", "stress_contacts", "peak_sums", "peak", "sliding", "strain", "void_ratio")
MODE = os.environ.get("FEMDEM_CH2_MODE", "periodic")  # or "box": the thesis' wall-bounded container
THESIS_ASPECT = D.THESIS_ASPECT  # the thesis' Fig. 2.10 core (width x height), for --aspect thesis


def setup(smoke: bool | None = None) -> dict:
    from rve.util.smoke import smoke_requested

    if smoke_requested(smoke):
        return {
            "n": 100,
            "axial_strain": 0.04,
            "increments": 8,
            "strain_rate": 0.05,
            "mu": 0.5,
            "pressure": 100.0,
            "mode": MODE,
            "seed": 1,
        }
    return {
        "n": 1438,
        "axial_strain": 0.12,
        "increments": 48,
        "strain_rate": 0.02,
        "mu": 0.5,
        "pressure": 100.0,
        "mode": MODE,
        "seed": 0,
    }


def run(cfg: dict) -> dict:
    t0 = time.perf_counter()
    # the sample: consolidated isotropically (frictionless while compressing: a dense packing)
    cell, consolidation = D.chapter2_sample(cfg, mu=cfg["mu"])
    t1 = time.perf_counter()
    # the drained biaxial test, diagnostics after each increment
    s = D.run_biaxial(
        cell,
        cfg["pressure"],
        cfg["axial_strain"],
        cfg["increments"],
        strain_rate=cfg["strain_rate"],
        names=NAMES,
    )
    t2 = time.perf_counter()
    ax = 100.0 * s["axial_strain"]
    kp = int(np.argmax(s["friction_angle"]))
    sums = {k: float(ax[int(np.argmax(s[k]))]) for k in ("sum_fr", "sum_ft", "sum_f1", "sum_f2")}
    # post-peak decay of the horizontal and vertical force sums (relative to their maxima)
    decay = {k: float(s[k][-1] / np.max(s[k])) for k in ("sum_f1", "sum_f2")}
    return {
        "number": float(s["friction_angle"][kp]),
        "axial_strain_at_peak_percent": float(ax[kp]),
        "sum_peaks_axial_percent": sums,
        "final_over_max": decay,
        "series": s,
        "config": cfg,
        "consolidation": consolidation,
        "seconds": {"consolidation": t1 - t0, "test": t2 - t1},
    }


def plot(out: dict, path: str):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    s = out["series"]
    ax = 100.0 * s["axial_strain"]
    xp = out["axial_strain_at_peak_percent"]
    fig, axs = plt.subplots(2, 3, figsize=(13, 7))
    axs[0, 0].plot(ax, s["friction_angle"], label="Eq. 2.2 (principal stresses)")
    axs[0, 0].plot(ax, s["friction_angle_contacts"], "--", label="contact frames (after Eq. 2.3)")
    axs[0, 0].set_ylabel("mobilized friction angle [deg]")
    axs[0, 0].set_title(f"Fig. 2.4: Phi_peak = {out['number']:.2f} deg at {xp:.2f} %")
    axs[0, 0].legend(fontsize="small")
    panels = (
        (axs[0, 1], "sum_fr", "sum f_r (Fig. 2.5 left)"),
        (axs[0, 2], "sum_ft", "sum |f_t| (Fig. 2.5 right)"),
        (axs[1, 0], "sum_f1", "sum |f_1| (Fig. 2.6 left)"),
        (axs[1, 1], "sum_f2", "sum |f_2| (Fig. 2.6 right)"),
    )
    for a, k, lab in panels:
        a.plot(ax, s[k])
        a.plot([xp], [s[k][int(np.argmax(s["friction_angle"]))]], "o", mfc="r", mec="k")
        a.set_ylabel(lab)
    axs[1, 2].plot(ax, s["p_contacts"], label="p")
    axs[1, 2].plot(ax, s["tau_max_contacts"], label="tau_max")
    axs[1, 2].set_ylabel("contact-frame invariants (Eq. 2.3)")
    axs[1, 2].legend(fontsize="small")
    for a in axs.flat:
        a.set_xlabel("axial strain [%]")
        a.axvline(xp, color="r", lw=0.5)
    fig.tight_layout()
    fig.savefig(path, dpi=120)


SUMS = ("sum_fr", "sum_ft", "sum_f1", "sum_f2")


def peak_lags(out: dict, smooth_percent: float = 0.25) -> dict:
    """Axial strain [%] of each Eq. 2.5 sum's maximum minus that of Phi's: raw argmax, and the
    argmax of each series smoothed by a centred moving average over ``smooth_percent`` axial strain
    (the same for Phi and the sums)."""
    s = out["series"]
    ax = 100.0 * s["axial_strain"]
    d = float(np.median(np.diff(ax)))
    w = max(1, int(round(smooth_percent / d)) | 1)
    sm = (lambda x: D.moving_average(np.asarray(x, float), w)) if w > 1 else (lambda x: np.asarray(x, float))
    phi, phis = s["friction_angle"], sm(s["friction_angle"])
    res = {"increment_percent": d, "smooth_points": w}
    for k in SUMS:
        res[k] = float(ax[int(np.nanargmax(s[k]))] - ax[int(np.nanargmax(phi))])
        res[k + "_smoothed"] = float(ax[int(np.nanargmax(sm(s[k])))] - ax[int(np.nanargmax(phis))])
    return res


def run_seeds(cfg: dict, seeds) -> dict:
    outs = []
    for sd in seeds:
        o = run({**cfg, "seed": int(sd)})
        o["lags"] = peak_lags(o)
        outs.append(o)
    return {"seeds": [int(x) for x in seeds], "runs": outs, "config": cfg}


def seeds_table(res: dict) -> str:
    cfg, runs = res["config"], res["runs"]
    f = D.format_mean_std
    lines = [
        f"| | mean +/- std over {len(runs)} seeds |",
        "|---|---|",
        f"| initial void ratio | {f([r['consolidation']['void_ratio'] for r in runs], 3)} |",
        f"| Phi_peak [deg] | {f([r['number'] for r in runs], 2)} |",
        f"| axial strain at the peak [%] | {f([r['axial_strain_at_peak_percent'] for r in runs], 2)} |",
    ]
    for k, lab in zip(SUMS, ("sum f_r", "sum \\|f_t\\|", "sum \\|f_1\\|", "sum \\|f_2\\|")):
        lines.append(
            f"| lag of the maximum of {lab} behind Phi's [% axial strain]: raw / smoothed | "
            f"{f([r['lags'][k] for r in runs], 2)} / {f([r['lags'][k + '_smoothed'] for r in runs], 2)} |"
        )
    for k, lab in (("sum_f1", "sum \\|f_1\\|"), ("sum_f2", "sum \\|f_2\\|")):
        lines.append(f"| final / maximum of {lab} | {f([r['final_over_max'][k] for r in runs], 3)} |")
    lg = runs[0]["lags"]
    secs = sum(r["seconds"]["consolidation"] + r["seconds"]["test"] for r in runs)
    lines += [
        "",
        f"Seeds {', '.join(map(str, res['seeds']))}; {cfg['n']} discs, {cfg['mode']} cell"
        + (" (25.3 x 22.15)" if tuple(cfg.get("aspect", (1, 1))) == THESIS_ASPECT else "")
        + f", mu = {cfg['mu']}, {100 * cfg['axial_strain']:.0f} % axial strain in {cfg['increments']} "
        f"increments "
        f"({lg['increment_percent']:.3f} % each; smoothed: centred moving average over {lg['smooth_points']} "
        f"points) at an axial strain rate of {cfg['strain_rate']}; {D.cost_note(secs)}. "
        + D.printed_by(
            "ch2_peak_strength.py",
            res["seeds"],
            cfg,
            f" --increments {cfg['increments']} --axial-strain {cfg['axial_strain']}",
        ),
    ]
    return "\n".join(lines)


def main(argv=None):
    import argparse

    ap = argparse.ArgumentParser(description="thesis Figs. 2.4-2.6")
    ap.add_argument("out_dir", nargs="?", default=".")
    ap.add_argument("--seeds", type=int, nargs="+", help="one run per seed; prints mean +/- std")
    ap.add_argument("--n", type=int, help="discs (default 1438)")
    ap.add_argument("--increments", type=int, help="increments (default 48)")
    ap.add_argument("--axial-strain", type=float, help="total axial strain (default 0.12)")
    ap.add_argument("--mode", choices=("periodic", "box"), default=MODE)
    ap.add_argument(
        "--aspect",
        choices=("square", "thesis"),
        default="square",
        help="box side ratio: square or the thesis' 25.3 x 22.15",
    )
    ap.add_argument("--write", action="store_true", help="rewrite the block in docs/diagnostics.md")
    a = ap.parse_args(argv)
    cfg = setup()
    cfg["mode"] = a.mode
    cfg["aspect"] = THESIS_ASPECT if a.aspect == "thesis" else (1.0, 1.0)
    for k, v in (("n", a.n), ("increments", a.increments), ("axial_strain", a.axial_strain)):
        if v:
            cfg[k] = v
    if a.seeds:
        res = run_seeds(cfg, a.seeds)
        text = seeds_table(res)
        print(text)
        if a.write:
            block = "ch2_peak_strength" + ("_box" if cfg["mode"] == "box" else "")
            replace_doc_block(
                os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "docs", "diagnostics.md"),
                block,
                text,
            )
        return
    out = run(cfg)
    print(
        f"{cfg['n']} discs: Phi_peak = {out['number']:.2f} deg at "
        f"{out['axial_strain_at_peak_percent']:.2f} % axial "
        f"strain (thesis 29.25 deg at 3.56 %)"
    )
    print(
        "axial strain [%] at the maximum of each Eq. 2.5 sum:",
        {k: round(v, 2) for k, v in out["sum_peaks_axial_percent"].items()},
    )
    print("lags behind Phi's maximum [% axial strain]:", {k: round(v, 3) for k, v in peak_lags(out).items()})
    print("final / maximum:", {k: round(v, 3) for k, v in out["final_over_max"].items()})
    print("seconds:", {k: round(v, 1) for k, v in out["seconds"].items()})
    d = a.out_dir
    D.save_run(out, d, "ch2_peak_strength")
    plot(out, os.path.join(d, "ch2_peak_strength.png"))


if __name__ == "__main__":
    main()
