"""Figures of the cloning (matplotlib's object API with the Agg canvas: no global pyplot state).

:func:`plot_histograms`: parents against clones per quantity (thesis Figs. 4.9-4.12);
:func:`plot_gallery`: parents beside clones (Fig. 4.8).
"""

from __future__ import annotations

import os

import numpy as np

from ..geometry.levelset import LevelSet
from .cloning import CloneSet
from .report import REPORT_QUANTITIES, _descs
from .surface import surface

__all__ = ["plot_histograms", "plot_gallery"]

_LABELS = {
    "aspect_ratio": "aspect ratio S/L",
    "roundness": "roundness",
    "equivalent_diameter": "equivalent diameter",
    "volume_surface_ratio": "volume / surface",
    "sphericity": "sphericity",
}


def _save(fig, path):
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    FigureCanvasAgg(fig)
    d = os.path.dirname(os.fspath(path))
    if d:
        os.makedirs(d, exist_ok=True)
    fig.savefig(path, dpi=110)


def plot_histograms(parents, clones, path, *, quantities=REPORT_QUANTITIES, bins: int = 25):
    """Histogram overlays parents (red) / clones (blue) per quantity (Figs. 4.9-4.12), plus the
    percent-passing curve of the equivalent diameter (Fig. 4.11 right); PNG at ``path``."""
    from matplotlib.figure import Figure

    p = _descs(parents, "parents")
    c = _descs(clones, "clones")
    nq = len(quantities) + 1
    ncol = 3
    nrow = int(np.ceil(nq / ncol))
    fig = Figure(figsize=(4.2 * ncol, 3.3 * nrow))
    for i, q in enumerate(quantities):
        ax = fig.add_subplot(nrow, ncol, i + 1)
        a = np.array([float(getattr(d, q)) for d in p])
        b = np.array([float(getattr(d, q)) for d in c])
        edges = np.histogram_bin_edges(np.concatenate([a, b]), bins=bins)
        ax.hist(
            a, bins=edges, density=True, histtype="step", color="tab:red", lw=1.6, label=f"parents ({len(a)})"
        )
        ax.hist(
            b, bins=edges, density=True, histtype="step", color="tab:blue", lw=1.6, label=f"clones ({len(b)})"
        )
        ax.set_xlabel(_LABELS.get(q, q))
        ax.set_ylabel("density")
        ax.legend(fontsize=7)
    ax = fig.add_subplot(nrow, ncol, nq)
    for ds, col, lab in ((p, "tab:red", "parents"), (c, "tab:blue", "clones")):
        d = np.sort([x.equivalent_diameter for x in ds])
        ax.semilogx(d, 100 * np.arange(1, len(d) + 1) / len(d), color=col, label=lab)
    ax.set_xlabel("equivalent diameter D")
    ax.set_ylabel("% passing")
    ax.legend(fontsize=7)
    fig.tight_layout()
    _save(fig, path)
    return path


def _draw(ax, ls: LevelSet, color):
    if ls.dim == 2:
        x, y = ls.grid_points()
        ax.contourf(x, y, np.asarray(ls.phi, dtype=np.float64).T, levels=[-1e30, 0.0], colors=[color])
        ax.contour(x, y, np.asarray(ls.phi, dtype=np.float64).T, levels=[0.0], colors="k", linewidths=0.8)
        ax.set_aspect("equal")
        ax.axis("off")
        return
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection

    s = surface(ls)
    tri = s.vertices[s.faces]
    nrm = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    nrm /= np.maximum(np.linalg.norm(nrm, axis=1, keepdims=True), 1e-300)
    shade = 0.35 + 0.65 * np.clip(nrm @ np.array([0.3, 0.4, 0.87]), 0, 1)
    base = np.array(__import__("matplotlib.colors", fromlist=["to_rgb"]).to_rgb(color))
    ax.add_collection3d(Poly3DCollection(tri, facecolors=shade[:, None] * base, edgecolor="none"))
    lo, hi = s.vertices.min(axis=0), s.vertices.max(axis=0)
    c, r = 0.5 * (lo + hi), 0.5 * np.max(hi - lo)
    ax.set_xlim(c[0] - r, c[0] + r)
    ax.set_ylim(c[1] - r, c[1] + r)
    ax.set_zlim(c[2] - r, c[2] + r)
    ax.set_box_aspect((1, 1, 1))
    ax.axis("off")


def plot_gallery(parents, clones, path, *, n: int = 5, seed=0):
    """``n`` random parents (left column) beside ``n`` clones (right column), Fig. 4.8; PNG."""
    from matplotlib.figure import Figure

    pl = [x for x in (parents.levelsets if isinstance(parents, CloneSet) else parents)]
    cl = [x for x in (clones.levelsets if isinstance(clones, CloneSet) else clones)]
    if not pl or not cl:
        raise ValueError("parents/clones: need level sets to draw")
    for name, lst in (("parents", pl), ("clones", cl)):
        for i, x in enumerate(lst):
            if not isinstance(x, LevelSet):
                raise ValueError(f"{name}[{i}]: {type(x).__name__}; allowed: LevelSet")
    rng = np.random.default_rng(seed)
    k = min(n, len(pl), len(cl))
    ip = rng.choice(len(pl), k, replace=False)
    ic = rng.choice(len(cl), k, replace=False)
    fig = Figure(figsize=(4.4, 2.2 * k))
    proj = "3d" if pl[0].dim == 3 else None
    for row in range(k):
        ax = fig.add_subplot(k, 2, 2 * row + 1, projection=proj)
        _draw(ax, pl[ip[row]], "tab:red")
        if row == 0:
            ax.set_title("parents")
        ax = fig.add_subplot(k, 2, 2 * row + 2, projection=proj)
        _draw(ax, cl[ic[row]], "tab:blue")
        if row == 0:
            ax.set_title("clones")
    fig.tight_layout()
    _save(fig, path)
    return path
