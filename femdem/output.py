"""Outputs of the FE² solver: XDMF fields, the reaction CSV and its plot.

Fields (one XDMF file per run segment, one time entry per written step, time = load factor):

- ``displacement``: P1 vector (a P2 displacement is interpolated to P1 for output);
- ``stress``, ``strain``: DG0 tensors, the cell averages of the Gauss-point values
  ``<f>_K = sum_q w_q |J_q| f_q / sum_q w_q |J_q|`` (strain: the total strain of the displacement);
- every model ``diagnostics()`` field as a DG0 scalar (cell average; NaN in cells whose model does
  not provide it).
"""

from __future__ import annotations

import csv
import os

import numpy as np

from ._fenics import fem, io
from .voigt import voigt_to_strain, voigt_to_stress

__all__ = ["FieldWriter", "write_csv", "plot_reactions"]


class FieldWriter:
    """Collective XDMF writer (every rank calls ``write`` with its owned-cell averages).

    ``u`` is written under its own name (the solver names it "displacement")."""

    def __init__(self, path: str, u: fem.Function):
        msh = u.function_space.mesh
        self.msh = msh
        self.u = u
        self.path = path
        dim = msh.geometry.dim
        self.dim = dim
        self.n_owned = msh.topology.index_map(msh.topology.dim).size_local
        cmaps = getattr(msh.geometry, "cmaps", None)
        geo_degree = (cmaps[0] if cmaps else msh.geometry.cmap).degree
        if u.function_space.ufl_element().basix_element.degree != geo_degree:
            self.V_out = fem.functionspace(msh, ("Lagrange", geo_degree, (dim,)))
            self.u_out = fem.Function(self.V_out, name="displacement")
        else:
            self.V_out = None
            self.u_out = u
        self.T = fem.functionspace(msh, ("DG", 0, (dim, dim)))
        self.S = fem.functionspace(msh, ("DG", 0))
        self.stress = fem.Function(self.T, name="stress")
        self.strain = fem.Function(self.T, name="strain")
        self._scalars: dict[str, fem.Function] = {}
        self.t_blocks = self.T.dofmap.list[: self.n_owned, 0]
        self.s_blocks = self.S.dofmap.list[: self.n_owned, 0]
        self.file = io.XDMFFile(msh.comm, path, "w")
        self.file.write_mesh(msh)

    def _tensor(self, f: fem.Function, voigt_cells: np.ndarray, strain: bool) -> None:
        t = voigt_to_strain(voigt_cells) if strain else voigt_to_stress(voigt_cells)
        arr = f.x.array.reshape(-1, self.dim * self.dim)
        arr[self.t_blocks] = t.reshape(self.n_owned, -1)
        f.x.scatter_forward()

    def write(self, t: float, stress_cells: np.ndarray, strain_cells: np.ndarray,
              diagnostics: dict[str, np.ndarray]) -> None:
        """``stress_cells``/``strain_cells`` (n_owned_cells, nv) Voigt cell averages;
        ``diagnostics`` name -> (n_owned_cells,); the same names on every rank (collective)."""
        if self.V_out is not None:
            self.u_out.interpolate(self.u)
        self.file.write_function(self.u_out, t)
        self._tensor(self.stress, stress_cells, strain=False)
        self._tensor(self.strain, strain_cells, strain=True)
        self.file.write_function(self.stress, t)
        self.file.write_function(self.strain, t)
        for key in sorted(diagnostics):
            f = self._scalars.get(key)
            if f is None:
                f = self._scalars[key] = fem.Function(self.S, name=key)
            f.x.array[self.s_blocks] = diagnostics[key]
            f.x.scatter_forward()
            self.file.write_function(f, t)

    def close(self) -> None:
        if self.file is not None:
            self.file.close()
            self.file = None


def write_csv(path: str, columns: list[str], rows: list[dict]) -> None:
    """Write (atomically) the reaction history; one row per step."""
    tmp = f"{path}.tmp{os.getpid()}"
    with open(tmp, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(columns)
        for r in rows:
            w.writerow([_fmt(r.get(c, "")) for c in columns])
    os.replace(tmp, path)


def _fmt(v):
    if isinstance(v, float):
        return repr(v)
    return v


def plot_reactions(path: str, rows: list[dict], x: str, y: str, title: str = "") -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    xs = [r[x] for r in rows]
    ys = [r[y] for r in rows]
    fig, ax = plt.subplots(figsize=(5, 3.6))
    ax.plot(xs, ys, "o-", ms=3)
    ax.set_xlabel(x)
    ax.set_ylabel(y)
    if title:
        ax.set_title(title)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
