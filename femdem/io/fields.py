"""Crash-safe XDMF fields of the FE² solver: one HDF5 file per written step, one atomic index.

Layout of ``<output.dir>``::

    fields.xdmf                     the index ParaView opens: one temporal collection, one grid
                                    per written step, time = the load factor
    fields/index.json               the steps the index lists (step, load factor, segment)
    fields/s<NNN>_mesh.xdmf / .h5   the mesh of run segment NNN (a run, or a restart of it)
    fields/s<NNN>_step<KKKKKKK>.h5  the fields of one step (and its own .xdmf)

Each step is written by DOLFINx into its own file, which is closed before the index that names it
is rewritten (temporary file + rename) by rank 0; so a run killed at any moment leaves an index
whose every step reads back (the step being written when it died is simply not listed). A
restart from step k drops the listed steps after k (they are recomputed) and appends: one time
series across restarts. A new run (not a restart) in a folder with older results leaves the old
index and its files alone until it has written its first load step, then replaces them.

Fields per step: ``displacement`` (P1 vector at the nodes; a P2 displacement is interpolated),
``stress`` and ``strain`` (cell averages of the Gauss-point values, DG0 3 x 3 tensors; in 2D the
out-of-plane row and column are written as zero, so sigma_zz = 0 there), and every diagnostic
field of the material models (DG0 scalars, cell averages, NaN where a model has none).
"""

from __future__ import annotations

import functools
import json
import os
import re
import xml.etree.ElementTree as ET

import numpy as np

from rve.util.files import atomic_write, remove_quietly

from .._fenics import dolfinx, fem, io
from ..voigt import voigt_to_strain, voigt_to_stress
from .collective import on_every_rank, on_rank0
from .fieldindex import FOLDER, INDEX, read_index

__all__ = ["FieldWriter", "INDEX", "FOLDER", "read_index", "remove_temporaries"]


def remove_temporaries(out_dir: str) -> None:
    """Remove the hidden temporary files (``.<name>.<random>.tmp``) that a killed run's atomic
    writes left in ``out_dir`` and its fields folder (rank 0, at the start of a run)."""
    for folder in (out_dir, os.path.join(out_dir, FOLDER)):
        try:
            names = os.listdir(folder)
        except OSError:
            continue
        for f in names:
            if f.startswith(".") and f.endswith(".tmp"):
                remove_quietly(os.path.join(folder, f))


_SEG = re.compile(r"^s(\d{3,})_")


class FieldWriter:
    """Collective writer of the fields (every rank calls :meth:`write` with its owned cells).

    ``keep_until``: on a restart from step k, the listed steps up to k are kept (None: a new run,
    whose first written load step replaces the old index)."""

    def __init__(self, out_dir: str, u: fem.Function, keep_until: int | None = None):
        msh = u.function_space.mesh
        self.msh, self.u, self.comm = msh, u, msh.comm
        self.out_dir = out_dir
        self.folder = os.path.join(out_dir, FOLDER)
        self.path = os.path.join(out_dir, INDEX)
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
        # 3 x 3 in 2D as well: XDMF/ParaView read a tensor as 9 row-major components, and DOLFINx
        # writes a 2 x 2 one as its 4 values followed by 5 zeros (xz would read as yx)
        self.T = fem.functionspace(msh, ("DG", 0, (3, 3)))
        self.S = fem.functionspace(msh, ("DG", 0))
        self.stress = fem.Function(self.T, name="stress")
        self.strain = fem.Function(self.T, name="strain")
        self._scalars: dict[str, fem.Function] = {}
        self.t_blocks = self.T.dofmap.list[: self.n_owned, 0]
        self.s_blocks = self.S.dofmap.list[: self.n_owned, 0]

        def prepare():
            os.makedirs(self.folder, exist_ok=True)
            old = read_index(out_dir)
            used = [int(m.group(1)) for f in os.listdir(self.folder) if (m := _SEG.match(f))]
            return old, 1 + max(used, default=0)

        old, seg = self.comm.bcast(on_rank0(self.comm, prepare, self.folder, "the fields folder"), root=0)
        self.seg = f"s{seg:03d}"
        self.restart = keep_until is not None
        self.steps = [s for s in old if s.get("step", 0) <= keep_until] if self.restart else []
        self.committed = self.restart  # a new run commits the index at its first load step
        mesh_name = f"{self.seg}_mesh.xdmf"
        self._write_file(mesh_name, lambda f: f.write_mesh(msh))
        self.mesh_xdmf = mesh_name

    # -------------------------------------------------------------------------------------
    def _write_file(self, name: str, fill) -> None:
        """DOLFINx writes ``fields/<name>`` (and its .h5), collectively; a failure removes both."""
        path = os.path.join(self.folder, name)

        def write():
            level = dolfinx.log.get_log_level()
            dolfinx.log.set_log_level(dolfinx.log.LogLevel.ERROR)  # "write mesh before function"
            try:
                with io.XDMFFile(self.comm, path, "w") as f:
                    fill(f)
            finally:
                dolfinx.log.set_log_level(level)

        def cleanup():
            if self.comm.rank == 0:
                remove_quietly(path)
                remove_quietly(path[:-5] + ".h5")

        on_every_rank(self.comm, write, path, "the fields", cleanup=cleanup)
        if self.comm.rank == 0:
            for p in (path, path[:-5] + ".h5"):
                if os.path.exists(p):
                    os.chmod(p, _mode())

    def _tensor(self, f: fem.Function, voigt_cells: np.ndarray, strain: bool) -> None:
        t = voigt_to_strain(voigt_cells) if strain else voigt_to_stress(voigt_cells)
        full = np.zeros((self.n_owned, 3, 3))
        full[:, : self.dim, : self.dim] = t  # the out-of-plane row and column of 2D: zero
        arr = f.x.array.reshape(-1, 9)
        arr[self.t_blocks] = full.reshape(self.n_owned, 9)
        f.x.scatter_forward()

    def write(
        self,
        step: int,
        t: float,
        stress_cells: np.ndarray,
        strain_cells: np.ndarray,
        diagnostics: dict[str, np.ndarray],
    ) -> None:
        """Write step ``step`` (load factor ``t``): ``stress_cells`` / ``strain_cells`` (n_owned_cells,
        nv) Voigt cell averages, ``diagnostics`` name -> (n_owned_cells,), the same names on every
        rank. Collective; returns once the index lists the step (or, for step 0 of a new run,
        once its file is written: the index follows with the first load step)."""
        if self.V_out is not None:
            self.u_out.interpolate(self.u)
        self._tensor(self.stress, stress_cells, strain=False)
        self._tensor(self.strain, strain_cells, strain=True)
        funcs = [self.u_out, self.stress, self.strain]
        for key in sorted(diagnostics):
            f = self._scalars.get(key)
            if f is None:
                f = self._scalars[key] = fem.Function(self.S, name=key)
            f.x.array[self.s_blocks] = diagnostics[key]
            f.x.scatter_forward()
            funcs.append(f)
        name = f"{self.seg}_step{step:07d}.xdmf"

        def fill(fh):
            for fn in funcs:
                fh.write_function(fn, t)

        self._write_file(name, fill)
        self.steps = [s for s in self.steps if s["step"] != step]
        self.steps.append({"step": int(step), "time": float(t), "xdmf": name, "mesh": self.mesh_xdmf})
        if step > 0:
            self.committed = True
        if self.committed:
            on_rank0(self.comm, self._commit_index, self.path, "the fields index")

    def _commit_index(self) -> None:
        """Rewrite index.json and fields.xdmf (atomically, rank 0), then drop unlisted files."""
        atomic_write(self.path, _index_xml(self.folder, self.steps), what="the fields index")
        atomic_write(
            os.path.join(self.folder, "index.json"),
            json.dumps({"steps": self.steps}, indent=1),
            what="the fields index",
        )
        keep = {s["xdmf"] for s in self.steps} | {s["mesh"] for s in self.steps} | {self.mesh_xdmf}
        keep |= {k[:-5] + ".h5" for k in list(keep)} | {"index.json"}
        for f in os.listdir(self.folder):
            if f not in keep and (_SEG.match(f) or f.startswith(".")):
                remove_quietly(os.path.join(self.folder, f))
        legacy = os.path.join(self.out_dir, "fields.h5")  # the single-file output of older versions
        remove_quietly(legacy)

    def close(self) -> None:
        """Nothing stays open between steps; kept for the writer protocol."""


def _mode() -> int:
    from rve.util.files import file_mode

    return file_mode()


def _grid_parts(xdmf_path: str) -> tuple[list, list]:
    """(Topology and Geometry elements, Attribute elements) of a file DOLFINx wrote (cached by
    path, size and modification time, so the index costs one parse per new step)."""
    st = os.stat(xdmf_path)
    return _parse_parts(xdmf_path, st.st_size, st.st_mtime_ns)


@functools.lru_cache(maxsize=4096)
def _parse_parts(xdmf_path: str, size: int, mtime: int) -> tuple[list, list]:
    root = ET.parse(xdmf_path).getroot()
    mesh_parts, attrs = [], []
    for grid in root.iter("Grid"):
        for child in grid:
            if child.tag in ("Topology", "Geometry"):
                mesh_parts.append(child)
            elif child.tag == "Attribute":
                attrs.append(child)
    return mesh_parts, attrs


def _relink(elem: ET.Element) -> ET.Element:
    """A copy whose HDF5 references point into ``fields/`` (relative to the index)."""
    out = ET.fromstring(ET.tostring(elem))
    for item in out.iter("DataItem"):
        if item.get("Format") == "HDF" and item.text:
            item.text = f"{FOLDER}/{item.text.strip()}"
    return out


def _index_xml(folder: str, steps: list[dict]) -> str:
    root = ET.Element("Xdmf", {"Version": "3.0"})
    domain = ET.SubElement(root, "Domain")
    series = ET.SubElement(
        domain, "Grid", {"Name": "fields", "GridType": "Collection", "CollectionType": "Temporal"}
    )
    meshes: dict[str, list] = {}
    for s in sorted(steps, key=lambda s: s["step"]):
        if s["mesh"] not in meshes:
            meshes[s["mesh"]] = _grid_parts(os.path.join(folder, s["mesh"]))[0]
        grid = ET.SubElement(series, "Grid", {"Name": f"step{s['step']:07d}", "GridType": "Uniform"})
        for part in meshes[s["mesh"]]:
            grid.append(_relink(part))
        ET.SubElement(grid, "Time", {"Value": repr(float(s["time"]))})
        for a in _grid_parts(os.path.join(folder, s["xdmf"]))[1]:
            grid.append(_relink(a))
    ET.indent(root, "  ")
    return (
        '<?xml version="1.0"?>\n<!DOCTYPE Xdmf SYSTEM "Xdmf.dtd" []>\n'
        + ET.tostring(root, encoding="unicode")
        + "\n"
    )
