"""Plots of the diagnostics: fields, CCB, CSL, series, drained tests.

matplotlib is imported only when plotting.
"""

from __future__ import annotations

import numpy as np

from . import ccb as _ccb

__all__ = ["plot_fluctuating_velocity", "plot_ccb", "plot_csl", "plot_series", "plot_drained"]


def plot_fluctuating_velocity(ax, pos, fluct, radius=None, title=None, cmap="viridis"):
    """Quiver plot of a fluctuating velocity field coloured by magnitude (Fig. 2.15)."""
    from matplotlib.collections import PatchCollection
    from matplotlib.patches import Circle

    mag = np.linalg.norm(fluct, axis=1)
    if radius is not None:
        ax.add_collection(
            PatchCollection(
                [Circle(p, r) for p, r in zip(pos, radius)], facecolor="0.9", edgecolor="0.6", linewidth=0.2
            )
        )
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
    ax.add_collection(
        PatchCollection(
            [Circle(p, r) for p, r in zip(sim.state.pos, sim.radius)],
            facecolor="0.85",
            edgecolor="0.5",
            linewidth=0.2,
        )
    )
    if loop is not None:
        p = np.vstack([loop.points, loop.points[:1]])
        ax.plot(p[:, 0], p[:, 1], "r-", lw=1.0, **kw)
    ax.set_aspect("equal")
    ax.autoscale_view()


def plot_csl(ax, result):
    """e versus log10 p at critical state with the fitted line."""
    p, e = result["p_cs"], result["e_cs"]
    ax.semilogx(p, e, "o", label="critical states")
    pp = np.geomspace(p.min(), p.max(), 50)
    ax.semilogx(
        pp,
        result["Gamma"] - result["lambda"] * np.log10(pp / result["p_ref"]),
        "-",
        label=f"CSL: lambda={result['lambda']:.4f}, Gamma={result['Gamma']:.4f} "
        f"at p_ref={result['p_ref']:.3g}",
    )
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


def plot_drained(
    axial_strain,
    q_over_p,
    volumetric_strain,
    friction_angle,
    title="",
    peak=None,
    path=None,
    show=False,
    dpi=100,
):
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
