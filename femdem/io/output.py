"""The reaction history of the FE² solver: ``reactions.csv`` and ``reactions.png``.

``reactions.csv`` (rewritten atomically after every load step, so it is whole after a kill): one
row per load step, step 0 the initial state. Columns, units of the scene (SI: m, N, s):

- ``step``; ``load_factor`` (lambda, the multiplier of every BC schedule);
- ``u_<side>_<c>``: mean displacement of the side's nodes along c (m), ``F_<side>_<c>``: the
  reaction, the force that the supports of the side exert on the body along c (N per metre of
  thickness in 2D, N in 3D; tension positive: a top platen pressing down reads F_top_y < 0);
- ``substeps``, ``iterations``, ``backtracks``, ``trust_cuts``, ``noise_substeps``: counts of the
  step; ``residual_ratio``: the worst accepted |R| / F_ref of its substeps;
- ``t_material``, ``t_fe`` (s, rank maximum), ``imbalance`` (max / mean material time of the ranks),
  ``rve_imbalance`` (max / mean of the DEM steps each rank computed), ``rve_moves`` (RVEs moved
  between ranks), ``t_wall`` (s).

``reactions.png`` plots what a geomechanics user reads: axial strain (%) against the platen force
(kN/m in 2D, kN in 3D) and the mean axial stress or deviator stress (kPa), compression positive.
"""

from __future__ import annotations

import csv

from rve.util.files import atomic_write

__all__ = ["write_csv", "plot_reactions", "COLUMN_DOCS"]

#: the CSV's columns (patterns) and their meaning, for docs/scenes.md
COLUMN_DOCS = (
    ("step", "", "load step, 0 = the initial state"),
    ("load_factor", "", "lambda, the multiplier of every BC schedule (the XDMF 'time')"),
    ("u_<side>_<c>", "m", "mean displacement of the side's nodes along c"),
    (
        "F_<side>_<c>",
        "N/m (2D), N (3D)",
        "reaction: the force the supports of the side exert on the body "
        "along c (tension positive: a top platen pressing down reads F_top_y < 0)",
    ),
    ("substeps", "", "converged load substeps of the step"),
    ("iterations", "", "Newton iterations of the step (all substeps and cut attempts)"),
    ("backtracks", "", "line-search halvings"),
    ("trust_cuts", "", "Newton corrections shortened by solver.max_strain_correction"),
    ("noise_substeps", "", "substeps accepted at the noise floor (solver.noise_rtol), not at rtol"),
    ("residual_ratio", "", "worst accepted |R| / F_ref of the step's substeps"),
    ("t_material", "s", "material-point time (rank maximum)"),
    ("t_fe", "s", "assembly and linear-solver time (rank maximum)"),
    ("imbalance", "", "max / mean material time of the ranks (1 = balanced)"),
    (
        "rve_imbalance",
        "",
        "max / mean of the DEM steps each rank computed in the step (the RVE cost; 1 = balanced)",
    ),
    ("rve_moves", "", "RVEs moved between ranks after the step's commits (materials.X.rebalance_threshold)"),
    ("t_wall", "s", "wall time of the step"),
)


def _fmt(v):
    if isinstance(v, float):
        return repr(v)
    return v


def write_csv(path: str, columns: list[str], rows: list[dict]) -> None:
    """Write (atomically) the reaction history; one row per step."""

    def write(fh):
        w = csv.writer(fh)
        w.writerow(columns)
        for r in rows:
            w.writerow([_fmt(r.get(c, "")) for c in columns])

    atomic_write(path, write, what="the reaction CSV")


def _axial(rows, side, axis, length):
    """Axial strain (%) and compressive force of a side, compression positive."""
    from femdem.predicates import SIDES

    c = "xyz"[axis]
    sign = -1.0 if SIDES[side][1] == 1 else 1.0  # a max side compresses moving to -axis
    strain = [100.0 * sign * r[f"u_{side}_{c}"] / length for r in rows]
    force = [sign * r[f"F_{side}_{c}"] for r in rows]
    return strain, force


def plot_reactions(
    path: str,
    rows: list[dict],
    x: str | None,
    y: str | None,
    title: str = "",
    *,
    dim: int = 2,
    side: str | None = None,
    length: float | None = None,
    width: float | None = None,
    confining: float | None = None,
) -> None:
    """``reactions.png``. With ``side`` (a platen side), ``length`` (the specimen's extent along its
    axis) and ``width`` (its cross-section: m in 2D, m^2 in 3D): axial strain (%) against the
    compressive force (kN/m, kN) and, on the right axis, the mean axial stress F / width (kPa), or
    the deviator stress F / width - ``confining`` when the sides carry a constant pressure.
    Otherwise the CSV columns ``x`` and ``y`` as they are."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.ticker import MaxNLocator

    fig, ax = plt.subplots(figsize=(6.0, 4.2))
    if side is not None and length:
        from femdem.predicates import side_axis

        strain, force = _axial(rows, side, side_axis(side), length)
        ax.plot(strain, [f / 1e3 for f in force], "o-", ms=3)
        ax.set_xlabel("axial strain (%) (compression +)")
        ax.set_ylabel(f"platen force on {side} (kN{'/m' if dim == 2 else ''}) (compression +)")
        if width:
            shift = (confining or 0.0) / 1e3  # kPa; kN / m (2D) over m, or kN over m^2 (3D), is kPa
            sec = ax.secondary_yaxis(
                "right",
                functions=(lambda f, w=width, s=shift: f / w - s, lambda q, w=width, s=shift: (q + s) * w),
            )
            sec.set_ylabel(
                "deviator stress q = sigma_a - p_c (kPa)" if confining else "mean axial stress (kPa)"
            )
            sec.yaxis.set_major_locator(MaxNLocator(6))
            sec.ticklabel_format(axis="y", style="sci", scilimits=(-3, 4), useOffset=False)
    else:
        ax.plot([r[x] for r in rows], [r[y] for r in rows], "o-", ms=3)
        ax.set_xlabel(x)
        ax.set_ylabel(y)
    ax.xaxis.set_major_locator(MaxNLocator(6))
    ax.yaxis.set_major_locator(MaxNLocator(6))
    ax.ticklabel_format(axis="both", style="sci", scilimits=(-3, 4), useOffset=False)
    if title:
        ax.set_title(title, fontsize=10)
    ax.grid(alpha=0.3)
    fig.tight_layout()

    def save(fh):
        fig.savefig(fh, dpi=120, format="png")

    atomic_write(path, save, binary=True, what="the reaction plot")
    plt.close(fig)
