"""A rigid strip footing on a DEM-RVE soil, to collapse (scenes/fe2_footing.toml; issue 13, item 3).

Plane strain, the symmetric half of a footing of width B = 2 b on a weightless soil under a
surcharge q: gmsh builds the mesh with the physical groups footing, surface, symmetry, far_side,
bottom and soil (:func:`femdem.footing.footing_mesh`), the scene's BCs name them, and every
triangle's Gauss point is one DEM RVE. The footing is pushed down under displacement control.

What it writes into the output folder (``results/fe2_footing`` unless ``--out``):

- ``footing_curve.csv`` / ``footing_curve.png``: the load-settlement curve (settlement s and s / B,
  mean footing pressure q_f = -F_y / b and q_f / q);
- ``shear_strain.xdmf`` (+ .h5): ParaView-ready cell fields per load step, ``shear_strain`` (the
  largest in-plane shear strain of the total strain) and ``shear_strain_increment`` (that of the
  strain increment since the previous step: the mechanism at collapse), time = load factor;
- ``fields.xdmf``, ``reactions.csv``: what every FE² run writes.

It prints the collapse load (the peak of q_f) beside

- Prandtl (1921) / Reissner (1924) q_u = q N_q (c = 0 and no self-weight, so N_c and N_gamma, printed
  for reference, do not enter: q_u = c N_c + q N_q + 1/2 gamma B N_gamma), with the friction angle
  of the RVE itself: an RVE-alone biaxial test of the same packing (same parameters, seed and
  consolidation pressure; lateral stress held at the pressure), its peak and its critical-state
  (mean of the last 30 % of the test) angles and its peak dilation angle;
- the lower bound K_p^2 q of the two-zone stress field (docs/localization.md, "Strip footing"),
  with the critical-state angle and with Davis's (1968) non-associated reduction of it.

    python examples/fe2_footing.py                 # the full scene (long; see docs/localization.md)
    python examples/fe2_footing.py --size medium   # a smaller mesh and load-step count
    python examples/fe2_footing.py --smoke         # seconds: the smoke test's size
    python examples/fe2_footing.py --mesh-only     # rewrite scenes/fe2_footing.msh and stop
"""

from __future__ import annotations

import argparse
import csv
import math
import os
import sys
import tomllib

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))
from femdem.footing import (  # noqa: E402
    FootingGeometry,
    N_c,
    N_gamma,
    N_q,
    davis_friction_angle,
    footing_mesh,
    lower_bound_pressure,
)

HERE = os.path.dirname(os.path.abspath(__file__))
SCENE = os.path.join(HERE, "..", "scenes", "fe2_footing.toml")
SCENE_MESH = os.path.join(HERE, "..", "scenes", "fe2_footing.msh")

#: mesh sizes: the scene's (``full``, the committed scenes/fe2_footing.msh), a medium one, the smoke test's
SIZES = {
    "full": FootingGeometry(half_width=0.5, width=3.0, depth=2.0, h_fine=0.1, h_coarse=0.4),
    "medium": FootingGeometry(half_width=0.5, width=2.0, depth=1.5, h_fine=0.15, h_coarse=0.5),
    "smoke": FootingGeometry(half_width=0.5, width=1.5, depth=1.0, h_fine=0.35, h_coarse=0.6),
}
#: the RVE-alone biaxial test: axial strain and increments (a critical state by its end)
BIAXIAL = {"full": (0.12, 60), "medium": (0.12, 60), "smoke": (0.08, 20)}
#: DEM steps per biaxial increment, in units of the material's steps_per_increment (slower than the
#: FE² increments, so that the lateral servo holds the pressure)
BIAXIAL_STEPS = 4
#: the peak angles of the biaxial test are the largest means over this many consecutive increments
SMOOTH = 5
#: the load-settlement curve has reached its plateau when the slope of its last step is below this
#: fraction of its first (elastic) step's slope, or it has passed a peak
PLATEAU_SLOPE_RATIO = 0.25


def setup(
    smoke: bool | None = None, out_dir: str | None = None, size: str | None = None, final: float | None = None
) -> dict:
    """The run's configuration: the scene as a dict, the mesh geometry, the biaxial test.

    ``final``: stop at this load factor, with the scene's own load steps up to it (their count
    times ``final`` must be whole), e.g. to end a run restarted from its checkpoint earlier."""
    smoke = os.environ.get("FEMDEM_SMOKE") == "1" if smoke is None else smoke
    size = size or ("smoke" if smoke else "full")
    with open(SCENE, "rb") as f:
        scene = tomllib.load(f)
    out_dir = out_dir or os.path.join("results", f"fe2_footing_{size}" if size != "full" else "fe2_footing")
    if size == "medium":
        scene["load"]["steps"] = 16
        scene["bcs"][0]["displacement"] = -0.04
    if size == "smoke":
        for m in scene["materials"].values():
            m["steps_per_increment"] = 30
            m["relax"] = False
        scene["solver"].update(max_strain_correction=0.0, noise_rtol=5e-2, max_iterations=8)
        scene["load"]["steps"] = 4
        scene["bcs"][0]["displacement"] = -0.024
        scene["checkpoint"]["every"] = 0
        scene["output"]["plot"] = False
    if final is not None:
        # the scene's own load factors (computed as femdem.scene does) up to `final`
        steps, last = scene["load"]["steps"], scene["load"].get("final", 1.0)
        n = steps * final / last
        if abs(n - round(n)) > 1e-6 or round(n) < 1:
            raise SystemExit(
                f"--final {final}: expected a multiple of the scene's load step {last / steps:g}"
            )
        scene["load"] = {"factors": [last * k / steps for k in range(1, int(round(n)) + 1)]}
    scene["output"]["dir"] = out_dir
    scene["mesh"]["path"] = os.path.abspath(os.path.join(out_dir, "fe2_footing.msh"))
    return {
        "scene": scene,
        "size": size,
        "geometry": SIZES[size],
        "out_dir": out_dir,
        "biaxial": BIAXIAL[size],
    }


# ------------------------------------------------------------------------------------------------
def rve_biaxial(params: dict, strain: float, n_inc: int) -> dict:
    """The RVE alone, the packing every Gauss point starts from, in a drained biaxial test:
    axial (y) compression, lateral stress held at the consolidation pressure, no shear.
    Returns the mobilized friction angle and dilation angle per increment and their summary."""
    from femdem.materials import create, validate
    from rve.cell import CellKnobs

    p = validate("dem", dict(params), "materials.sand")
    model = create("dem", 2, 1, p)
    cell = model.cells[0]
    # no relaxation: CellKnobs.relax frees the lateral stress target while relaxing
    cell.knobs = CellKnobs(steps_per_increment=BIAXIAL_STEPS * int(p["steps_per_increment"]))
    pc = float(p["pressure"])
    target = np.array([-pc, np.nan, np.nan])
    de = strain / n_inc
    eps, phi, psi, sxx = [], [], [], []
    for k in range(n_inc):
        r = cell.deform(np.array([0.0, -de, 0.0]), stress_target=target)
        d = r.strain  # the increment the cell took (xx from the servo)
        dv, dg = d[0] + d[1], d[0] - d[1]  # tension positive: dv > 0 dilates
        eps.append(de * (k + 1))
        phi.append(r.diagnostics["friction_angle"])
        psi.append(math.degrees(math.asin(max(-1.0, min(1.0, dv / dg)))) if dg > 0 else 0.0)
        sxx.append(r.stress[0])
    phi, psi = np.array(phi), np.array(psi)
    tail = max(1, int(round(0.3 * n_inc)))
    w = min(SMOOTH, n_inc)  # a small RVE's angle jumps from increment to increment: peaks of a moving mean
    smooth = np.convolve(phi, np.ones(w) / w, mode="valid")
    smooth_psi = np.convolve(psi, np.ones(w) / w, mode="valid")
    return {
        "axial_strain": np.array(eps),
        "phi": phi,
        "psi": psi,
        "lateral_stress": np.array(sxx),
        "phi_peak": float(smooth.max()),
        "phi_cs": float(phi[-tail:].mean()),
        "phi_cs_std": float(phi[-tail:].std()),
        "psi_peak": float(smooth_psi.max()),
        "lateral_error": float(np.max(np.abs(np.array(sxx[1:]) + pc)) / pc) if n_inc > 1 else 0.0,
    }


def _shear(strain: np.ndarray) -> np.ndarray:
    from femdem.localization import shear_strain

    return shear_strain(strain)


def _write_shear_fields(path: str, solver, frames: list) -> None:
    """shear_strain / shear_strain_increment (DG0, one value per cell) per recorded step."""
    from femdem._fenics import fem, io

    msh = solver.msh
    Q = fem.functionspace(msh, ("DG", 0))
    g = fem.Function(Q, name="shear_strain")
    dg = fem.Function(Q, name="shear_strain_increment")
    dofs = Q.dofmap.list[: solver.n_cells, 0]
    # a run from the start records step 0 (zero strain); a restarted one starts at its checkpoint,
    # whose increment is not known: written as zero
    prev = frames[0][2].copy() if frames else None
    with io.XDMFFile(msh.comm, path, "w") as f:
        f.write_mesh(msh)
        for _, lam, strain in frames:
            g.x.array[dofs] = _shear(strain)
            dg.x.array[dofs] = _shear(strain - prev)
            g.x.scatter_forward()
            dg.x.scatter_forward()
            f.write_function(g, lam)
            f.write_function(dg, lam)
            prev = strain


def _solver_class():
    from femdem.solver import FE2Solver

    class FootingSolver(FE2Solver):
        """The FE² solver that also keeps each step's cell strains (for the shear-strain fields)."""

        frames: list

        def _record(self, stats, timers):
            row = super()._record(stats, timers)
            _, strain, _ = self._cell_fields()
            if not hasattr(self, "frames"):
                self.frames = []
            self.frames.append((self.step, self.lam, strain))
            return row

    return FootingSolver


def curve_summary(settlement: np.ndarray, pressure: np.ndarray) -> dict:
    """Collapse pressure (the peak of q_f) and whether the curve has a plateau or a peak: the
    slope of the last step below PLATEAU_SLOPE_RATIO x that of the first, or the peak before the end."""
    s, q = np.asarray(settlement, float), np.asarray(pressure, float)
    k = int(np.argmax(q))
    slope0 = (q[1] - q[0]) / (s[1] - s[0]) if s.size > 1 and s[1] != s[0] else float("nan")
    slope_end = (q[-1] - q[-2]) / (s[-1] - s[-2]) if s.size > 2 and s[-1] != s[-2] else float("nan")
    ratio = slope_end / slope0 if slope0 and math.isfinite(slope0) else float("nan")
    return {
        "collapse_pressure": float(q[k]),
        "collapse_settlement": float(s[k]),
        "peak_step": k,
        "initial_slope": float(slope0),
        "final_slope": float(slope_end),
        "slope_ratio": float(ratio),
        "peaked": bool(k < q.size - 1),
        "plateau": bool(k < q.size - 1 or ratio < PLATEAU_SLOPE_RATIO),
    }


def run(config: dict, progress: bool = True, restart: bool = False) -> dict:
    from femdem._fenics import MPI
    from femdem.scene import load_scene

    comm = MPI.COMM_WORLD
    out_dir = config["out_dir"]
    scene = config["scene"]
    geo: FootingGeometry = config["geometry"]
    if comm.rank == 0:
        os.makedirs(out_dir, exist_ok=True)
        mesh_info = footing_mesh(scene["mesh"]["path"], geo)
    else:
        mesh_info = None
    mesh_info = comm.bcast(mesh_info, root=0)
    mat = scene["materials"]["sand"]
    q = float(next(b["value"] for b in scene["bcs"] if b["type"] == "pressure"))
    biax = rve_biaxial({k: v for k, v in mat.items() if k != "model"}, *config["biaxial"])

    solver = _solver_class()(load_scene(scene), comm)
    res = solver.run(progress=progress, restart=restart)
    b = geo.half_width
    settlement = -res.displacement("footing", "y")
    pressure = -res.reaction("footing", "y") / b
    summ = curve_summary(settlement, pressure)
    phi_pk, phi_cs = biax["phi_peak"], biax["phi_cs"]
    phi_star = davis_friction_angle(phi_cs, 0.0)
    theory = {
        "N_q_peak": N_q(phi_pk),
        "N_q_cs": N_q(phi_cs),
        "N_c_peak": N_c(phi_pk),
        "N_gamma_vesic_peak": N_gamma(phi_pk, "vesic"),
        "N_gamma_meyerhof_peak": N_gamma(phi_pk, "meyerhof"),
        "q_u_peak": q * N_q(phi_pk),
        "q_u_cs": q * N_q(phi_cs),
        "q_lb_cs": lower_bound_pressure(phi_cs, q),
        "q_lb_davis": lower_bound_pressure(phi_star, q),
        "phi_star": phi_star,
    }
    out = {
        "result": res,
        "settlement": settlement,
        "pressure": pressure,
        "q": q,
        "B": 2 * b,
        "mesh": mesh_info,
        "cells": comm.allreduce(solver.n_cells),
        "biaxial": biax,
        **summ,
        **theory,
    }
    if comm.rank == 0:
        with open(os.path.join(out_dir, "footing_curve.csv"), "w", newline="") as f:
            w = csv.writer(f)
            w.writerow(
                ["step", "load_factor", "settlement_m", "settlement_over_B", "pressure_Pa", "pressure_over_q"]
            )
            for k, (lam, s_, p_) in enumerate(zip(res.load_factors, settlement, pressure)):
                w.writerow(
                    [k, f"{lam:.6g}", f"{s_:.6e}", f"{s_ / (2 * b):.6e}", f"{p_:.6e}", f"{p_ / q:.6g}"]
                )
        if scene["output"].get("plot", True):
            _plot(os.path.join(out_dir, "footing_curve.png"), out)
    comm.barrier()
    frames = getattr(solver, "frames", None) or [(solver.step, solver.lam, solver._cell_fields()[1])]
    _write_shear_fields(os.path.join(out_dir, "shear_strain.xdmf"), solver, frames)
    return out


def _plot(path: str, out: dict) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6.0, 4.2))
    q = out["q"]
    ax.plot(100 * out["settlement"] / out["B"], out["pressure"] / q, "o-", ms=3, label="FE² (DEM RVEs)")
    for key, style, label in (
        ("q_u_peak", "--", "Prandtl q N_q, peak phi"),
        ("q_u_cs", ":", "Prandtl q N_q, phi_cs"),
        ("q_lb_cs", "-.", "lower bound K_p^2 q, phi_cs"),
    ):
        ax.axhline(out[key] / q, ls=style, lw=1, color="k", label=label)
    ax.set_xlabel("settlement s / B (%)")
    ax.set_ylabel("mean footing pressure q_f / q")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def report(out: dict) -> str:
    bx = out["biaxial"]
    q = out["q"]
    return "\n".join(
        [
            f"mesh: {out['cells']} triangles (one RVE each), {out['mesh']['nodes']} nodes",
            f"RVE-alone biaxial: phi_peak = {bx['phi_peak']:.1f} deg, phi_cs = {bx['phi_cs']:.1f} +- "
            f"{bx['phi_cs_std']:.1f} deg, psi_peak = {bx['psi_peak']:.1f} deg (lateral stress within "
            f"{100 * bx['lateral_error']:.1f} % of the pressure)",
            f"collapse: q_f = {out['collapse_pressure']:.4g} Pa = {out['collapse_pressure'] / q:.2f} q "
            f"at s / B = {100 * out['collapse_settlement'] / out['B']:.2f} % (step {out['peak_step']}; "
            f"{'peak' if out['peaked'] else 'no peak'}, last-step slope {out['slope_ratio']:.2f} x first; "
            f"last step s / B = {100 * out['settlement'][-1] / out['B']:.2f} %, "
            f"q_f = {out['pressure'][-1] / q:.2f} q)",
            f"Prandtl/Reissner q N_q: {out['q_u_peak']:.4g} Pa ({out['N_q_peak']:.2f} q) with phi_peak, "
            f"{out['q_u_cs']:.4g} Pa ({out['N_q_cs']:.2f} q) with phi_cs; N_c = {out['N_c_peak']:.2f}, "
            f"N_gamma = {out['N_gamma_vesic_peak']:.2f} (Vesic 1973) / {out['N_gamma_meyerhof_peak']:.2f} "
            "(Meyerhof 1963) at phi_peak (c = 0, weightless: they do not enter)",
            f"lower bound K_p^2 q: {out['q_lb_cs']:.4g} Pa ({out['q_lb_cs'] / q:.2f} q) with phi_cs; "
            f"{out['q_lb_davis']:.4g} Pa ({out['q_lb_davis'] / q:.2f} q) with tan phi* = sin phi_cs "
            f"(Radenkovic / Davis, psi = 0): phi* = {out['phi_star']:.1f} deg",
            f"q_f / q N_q(phi_peak) = {out['collapse_pressure'] / out['q_u_peak']:.2f}; "
            f"q_f / lower bound(phi_cs) = {out['collapse_pressure'] / out['q_lb_cs']:.2f}",
        ]
    )


DOC = os.path.join(HERE, "..", "docs", "localization.md")


def _write_doc(config: dict, out: dict, text: str) -> None:
    """Replace the block ``fe2_footing`` of docs/localization.md with this run's numbers."""
    import time

    sc = config["scene"]
    mat = sc["materials"]["sand"]
    g = config["geometry"]
    h = out["result"].history
    wall = sum(r.get("t_wall", 0.0) for r in h)
    cmd = " ".join(["python examples/fe2_footing.py", *sys.argv[1:]])
    head = (
        f"`{cmd}` (size {config['size']}, {time.strftime('%Y-%m-%d')}, {os.cpu_count()} cores shared, load "
        f"average {os.getloadavg()[0]:.1f} at the end; serial; {len(h) - 1} load steps to s = "
        f"{out['settlement'][-1]:.3g} m, {wall / 60:.1f} min in load steps; mesh b = {g.half_width:g} m, "
        f"W = {g.width:g} m, D = {g.depth:g} m, h = {g.h_fine:g} to {g.h_coarse:g} m; RVEs of "
        f"{mat['n_grains']} discs, mu = {mat['mu']:g}, q = p = {out['q']:g} Pa; one packing seed):"
    )
    from rve.util.docblock import replace_doc_block

    replace_doc_block(DOC, "fe2_footing", "\n".join([head, "", "```", text, "```"]))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--size", choices=sorted(SIZES), default=None)
    ap.add_argument("--smoke", action="store_true", help="the smoke test's size (--size smoke)")
    ap.add_argument("--out", default=None, help="output folder")
    ap.add_argument(
        "--mesh-only", action="store_true", help="write scenes/fe2_footing.msh (full size) and stop"
    )
    ap.add_argument("--no-progress", action="store_true")
    ap.add_argument("--write", action="store_true", help="rewrite the numbers block of docs/localization.md")
    ap.add_argument("--restart", action="store_true", help="continue from the run's latest checkpoint")
    ap.add_argument(
        "--final",
        type=float,
        default=None,
        help="last load factor (the scene's steps up to it; with --restart: end a run earlier)",
    )
    a = ap.parse_args(argv)
    if a.mesh_only:
        info = footing_mesh(SCENE_MESH, SIZES["full"])
        print(f"wrote {SCENE_MESH}: {info['cells']} triangles, {info['nodes']} nodes")
        return 0
    config = setup(smoke=a.smoke, out_dir=a.out, size="smoke" if a.smoke else a.size, final=a.final)
    out = run(config, progress=not a.no_progress, restart=a.restart)
    from femdem._fenics import MPI

    if MPI.COMM_WORLD.rank == 0:
        text = report(out)
        print(text)
        if a.write:
            _write_doc(config, out, text)
        print(f"outputs in {config['out_dir']} (footing_curve.csv/.png, shear_strain.xdmf, fields.xdmf)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
