"""Macroscale meshes: built-in rectangles/boxes or files.

- XDMF files are read by DOLFINx (``io.XDMFFile.read_mesh``);
- a gmsh ``.msh`` with named physical groups: rank 0 reads it with gmsh, ``dolfinx.io.gmsh``
  distributes the cells and the tags of the groups (cells, facets, lower entities). The groups
  (:func:`mesh_groups`) select regions (:func:`cell_mask`), BC facets
  (:func:`locate_boundary_facets`) and nodes (:func:`group_entities`). Every cell must be in
  exactly one physical group of the mesh's dimension (a dolfinx.io.gmsh rule);
- every other ``.msh`` and meshio format: rank 0 reads the file with meshio, the cells go to
  ``mesh.create_mesh`` (VTK -> DOLFINx vertex order) and DOLFINx partitions them.
  :func:`convert_to_xdmf` writes such a mesh as XDMF (via DOLFINx; meshio's own XDMF writer needs
  h5py, which cannot share a process with the HDF5 of the DOLFINx wheel).

DOLFINx partitions the mesh over the communicator; everything downstream works on owned cells
(``index_map(tdim).size_local``) so that results do not depend on the rank count.
"""

from __future__ import annotations

import weakref
from pathlib import Path

import numpy as np

from ._fenics import MPI, basix, dolfinx, io, mesh, ufl
from .groups import describe_groups, physical_groups
from .predicates import Geometry, Predicate
from .scene import MeshSpec
from .validate import SceneError

__all__ = [
    "build_mesh",
    "check_mesh",
    "bounding_geometry",
    "locate_boundary_facets",
    "convert_to_xdmf",
    "read_meshio_arrays",
    "MeshGroups",
    "mesh_groups",
    "group_entities",
    "cell_mask",
]

_CELL_TYPES = {
    "triangle": mesh.CellType.triangle,
    "quadrilateral": mesh.CellType.quadrilateral,
    "tetrahedron": mesh.CellType.tetrahedron,
    "hexahedron": mesh.CellType.hexahedron,
}
_DIAG = {
    "left": mesh.DiagonalType.left,
    "right": mesh.DiagonalType.right,
    "crossed": mesh.DiagonalType.crossed,
    "left/right": mesh.DiagonalType.left_right,
    "right/left": mesh.DiagonalType.right_left,
}
#: meshio cell block names accepted per dimension (linear cells only) and their DOLFINx type
_MESHIO_CELLS = {2: ("triangle", "quad"), 3: ("tetra", "hexahedron")}
_MESHIO_TO_DOLFINX = {
    "triangle": mesh.CellType.triangle,
    "quad": mesh.CellType.quadrilateral,
    "tetra": mesh.CellType.tetrahedron,
    "hexahedron": mesh.CellType.hexahedron,
}


def read_meshio_arrays(path: str, dim: int) -> tuple[np.ndarray, np.ndarray, str]:
    """Points (n, dim), cells (DOLFINx vertex order) and meshio cell type of the ``dim``-D cells
    of a meshio-readable file (one linear cell type; lower-dimensional cells are dropped). Serial.
    """
    import meshio

    m = meshio.read(path)
    blocks = [c for c in m.cells if c.type in _MESHIO_CELLS[dim]]
    types = sorted({c.type for c in blocks})
    if len(types) != 1:
        found = sorted({c.type for c in m.cells})
        raise ValueError(
            f"expected exactly one {dim}D linear cell type ({' or '.join(_MESHIO_CELLS[dim])}), found {found}"
        )
    cells = np.vstack([c.data for c in blocks]).astype(np.int64)
    pts = np.asarray(m.points[:, :dim], dtype=float)
    used = np.unique(cells)
    remap = -np.ones(pts.shape[0], dtype=np.int64)
    remap[used] = np.arange(used.size)
    cells = remap[cells]
    perm = np.asarray(dolfinx.cpp.io.perm_vtk(_MESHIO_TO_DOLFINX[types[0]], cells.shape[1]))
    return np.ascontiguousarray(pts[used]), np.ascontiguousarray(cells[:, perm]), types[0]


def _read_meshio(path: str, dim: int, comm):
    err = None
    data = (np.zeros((0, dim)), np.zeros((0, dim + 1), dtype=np.int64), "")
    if comm.rank == 0:
        import contextlib
        import io as _stdio

        try:
            with contextlib.redirect_stdout(_stdio.StringIO()), contextlib.redirect_stderr(_stdio.StringIO()):
                data = read_meshio_arrays(path, dim)
        except (Exception, SystemExit) as e:  # noqa: BLE001 - meshio may sys.exit; reported on every rank below
            err = (
                f"{type(e).__name__}: {e}"
                if not isinstance(e, SystemExit)
                else "not a mesh file meshio knows"
            )
    err, ncol, ctype = comm.bcast((err, data[1].shape[1], data[2]), root=0)
    if err:
        raise SceneError(
            f"mesh.path = {path!r}: could not read it with meshio ({err}); allowed: a mesh file "
            f"of {dim}D linear cells (gmsh .msh, .vtu, .xdmf, ...)"
        )
    pts, cells = data[0], data[1]
    if comm.rank != 0:
        pts = np.zeros((0, dim))
        cells = np.zeros((0, ncol), dtype=np.int64)
    cell_name = _MESHIO_TO_DOLFINX[ctype].name
    domain = ufl.Mesh(basix.ufl.element("Lagrange", cell_name, 1, shape=(dim,)))
    return mesh.create_mesh(comm, cells, domain, pts)


class MeshGroups:
    """The physical groups of a mesh read from gmsh: ``groups`` (name -> femdem.groups.PhysicalGroup)
    and ``tags`` (entity dimension -> dolfinx MeshTags of that dimension, or None)."""

    def __init__(self, groups: dict, tags: dict):
        self.groups = dict(groups)
        self.tags = dict(tags)

    def entities(self, name: str) -> tuple[int, np.ndarray]:
        """(dimension, local entity indices, sorted) of the group ``name`` on this rank."""
        g = self.groups[name]
        t = self.tags.get(g.dim)
        if t is None:
            return g.dim, np.zeros(0, dtype=np.int32)
        return g.dim, np.sort(t.indices[t.values == g.tag]).astype(np.int32)


#: the groups of each mesh read from a gmsh file (kept beside the DOLFINx mesh, dropped with it)
_GROUPS: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()


def mesh_groups(msh) -> MeshGroups | None:
    """The physical groups of ``msh`` (None unless it was read from a gmsh file with named groups)."""
    return _GROUPS.get(msh)


def group_entities(msh, predicate: Predicate) -> tuple[int, np.ndarray]:
    """(dimension, local indices) of the entities of a ``group`` predicate (collective-free)."""
    groups = mesh_groups(msh)
    name = predicate.params["name"]
    if groups is None or name not in groups.groups:
        known = describe_groups(groups.groups) if groups is not None else "none (not read from a gmsh file)"
        raise SceneError(
            f"where = {{type = 'group', name = {name!r}}}: the mesh has no such physical group; "
            f"allowed: one of its groups: {known}"
        )
    return groups.entities(name)


def cell_mask(
    msh, predicate: Predicate, geo: Geometry, cells: np.ndarray, midpoints: np.ndarray
) -> np.ndarray:
    """Boolean mask over ``cells`` (local indices, midpoints (n, 3)): the cells a region selects
    (a group: its cells; any other predicate: evaluated at the midpoints)."""
    if predicate.kind == "group":
        _, ents = group_entities(msh, predicate)
        return np.isin(np.asarray(cells), ents)
    return np.asarray(predicate(np.asarray(midpoints).T, geo), dtype=bool)


def _read_gmsh(path: str, dim: int, comm):
    """A gmsh .msh with named physical groups, read by gmsh on rank 0 and distributed by
    dolfinx.io.gmsh with its tags (collective). Returns the mesh (groups registered)."""
    try:
        import gmsh
    except ImportError:
        gmsh = None
    if gmsh is None:
        raise SceneError(
            f"mesh.path = {path!r}: a gmsh mesh with physical groups needs the `gmsh` Python "
            "package (pip install gmsh; make setup installs it)"
        )
    from dolfinx.io import gmsh as dgmsh

    err = None
    if comm.rank == 0:
        try:
            gmsh.initialize(interruptible=False)
            gmsh.option.setNumber("General.Terminal", 0)
            gmsh.model.add("femdem")
            gmsh.merge(str(path))
        except Exception as e:  # noqa: BLE001 - reported on every rank below
            err = str(e).strip().splitlines()[-1][:160] if str(e).strip() else type(e).__name__
    err = comm.bcast(err, root=0)
    if err is not None:
        if comm.rank == 0 and gmsh.isInitialized():
            gmsh.finalize()
        raise SceneError(f"mesh.path = {path!r}: gmsh could not read it ({err}); allowed: a gmsh .msh file")
    try:
        data = dgmsh.model_to_mesh(gmsh.model, comm, 0, gdim=dim)
    except (RuntimeError, KeyError, AssertionError) as e:
        raise SceneError(
            f"mesh.path = {path!r}: DOLFINx could not build a mesh from its physical groups "
            f"({str(e).strip()[:160]}); allowed: a .msh whose every {dim}D cell is in exactly one "
            f"physical group of dimension {dim}, linear or higher-order Lagrange cells"
        ) from None
    finally:
        if comm.rank == 0 and gmsh.isInitialized():
            gmsh.finalize()
    msh = data.mesh
    tdim = msh.topology.dim
    tags = {tdim: data.cell_tags, tdim - 1: data.facet_tags}
    if tdim >= 2:
        tags[tdim - 2] = data.ridge_tags
    if tdim >= 3:
        tags[tdim - 3] = data.peak_tags
    names = comm.bcast(physical_groups(path) if comm.rank == 0 else None, root=0)
    _GROUPS[msh] = MeshGroups(names, tags)
    return msh


def convert_to_xdmf(path: str, dim: int, out: str | None = None, comm=MPI.COMM_WORLD) -> str:
    """Convert a meshio-readable mesh file to XDMF written by DOLFINx (collective).

    Returns the XDMF path (``<stem>_femdem.xdmf`` next to the input unless ``out`` is given);
    read it back with ``[mesh] kind = "file", path = ..., xdmf_mesh_name = "mesh"``.
    """
    msh = _read_meshio(path, dim, comm)
    out = out or str(Path(path).with_name(Path(path).stem + "_femdem.xdmf"))
    with io.XDMFFile(comm, out, "w") as f:
        f.write_mesh(msh)
    return out


def build_mesh(spec: MeshSpec, comm=MPI.COMM_WORLD):
    """Create the DOLFINx mesh described by ``spec`` on ``comm``."""
    if spec.kind == "rectangle":
        ct = _CELL_TYPES[spec.cell_type]
        kw = {"diagonal": _DIAG[spec.diagonal]} if spec.cell_type == "triangle" else {}
        return mesh.create_rectangle(
            comm, [np.array(spec.min), np.array(spec.max)], list(spec.cells), cell_type=ct, **kw
        )
    if spec.kind == "box":
        return mesh.create_box(
            comm,
            [np.array(spec.min), np.array(spec.max)],
            list(spec.cells),
            cell_type=_CELL_TYPES[spec.cell_type],
        )
    path = spec.path
    if path.lower().endswith(".xdmf"):
        try:
            with io.XDMFFile(comm, path, "r") as f:
                msh = f.read_mesh(name=spec.xdmf_mesh_name)
        except RuntimeError as exc:
            raise SceneError(
                f"mesh.path = {path!r}: DOLFINx could not read a mesh named "
                f"{spec.xdmf_mesh_name!r} from it ({str(exc).strip().splitlines()[-1][:120]}); "
                "allowed: an XDMF mesh file written by DOLFINx or meshio (mesh.xdmf_mesh_name "
                "names the grid)"
            ) from None
    elif path.lower().endswith(".msh") and physical_groups(path):
        msh = _read_gmsh(path, spec.dim, comm)
        if msh.geometry.cmaps[0].degree != 1:
            raise SceneError(
                f"mesh.path = {path!r}: cells of geometric degree {msh.geometry.cmaps[0].degree}; "
                "allowed: linear cells (gmsh Mesh.ElementOrder = 1)"
            )
    else:  # a .msh without named groups and every other meshio format
        msh = _read_meshio(path, spec.dim, comm)
    if msh.geometry.dim != spec.dim or msh.topology.dim != spec.dim:
        raise SceneError(
            f"mesh.dim = {spec.dim}: the file {spec.path!r} holds a mesh of "
            f"topological dimension {msh.topology.dim}, geometric dimension "
            f"{msh.geometry.dim}"
        )
    check_mesh(msh, f"mesh.path = {spec.path!r}")
    return msh


#: corners of each cell type (DOLFINx vertex order) and, per corner, the two (2D) or three (3D)
#: (from, to) vertex pairs along the reference axes: the columns of the Jacobian there
_CORNER_EDGES = {
    "triangle": [((0, 1), (0, 2))],
    "tetrahedron": [((0, 1), (0, 2), (0, 3))],
    "quadrilateral": [((0, 1), (0, 2)), ((0, 1), (1, 3)), ((2, 3), (0, 2)), ((2, 3), (1, 3))],
    "hexahedron": [
        (((c & 6), (c & 6) | 1), ((c & 5), (c & 5) | 2), ((c & 3), (c & 3) | 4)) for c in range(8)
    ],
}
_MEASURE = {2: "area", 3: "volume"}


def check_mesh(msh, source: str = "mesh", rel_tol: float = 1e-12, overlap_tol: float = 1e-9):
    """Refuse a mesh whose cells are degenerate, inverted inside, or overlapping (collective).

    DOLFINx integrates with |det J|, so such meshes otherwise solve silently wrong (or reach the
    linear solver with a singular matrix). For every owned cell the Jacobian determinant is
    evaluated at each corner (simplices: once; for bilinear quads det J is bilinear, so its
    corners bound it):

    - |det J| <= rel_tol x diameter^dim at a corner: zero area/volume (collapsed cell);
    - det J changing sign between corners: a non-convex or self-intersecting quad/hex;
    - the cells' total |area| exceeding the area the boundary encloses (the integral of
      x n_x over the exterior facets) by more than overlap_tol: cells overlap (a tangled mesh).

    Cells may be oriented either way (clockwise cells are fine). Raises ValueError naming
    ``source``, the cell (input index) and what is allowed, on every rank.
    """
    tdim, gdim = msh.topology.dim, msh.geometry.dim
    name = msh.topology.cell_type.name
    comm = msh.comm
    bad = None
    if name in _CORNER_EDGES and tdim == gdim:
        n_owned = msh.topology.index_map(tdim).size_local
        nverts = {"triangle": 3, "tetrahedron": 4, "quadrilateral": 4, "hexahedron": 8}[name]
        P = msh.geometry.x[:, :gdim][msh.geometry.dofmaps[0][:n_owned, :nverts]]  # (cells, corners, gdim)
        dets = np.stack(
            [
                np.linalg.det(np.stack([P[:, b] - P[:, a] for a, b in corner], axis=2))
                for corner in _CORNER_EDGES[name]
            ],
            axis=1,
        )  # (cells, corners)
        diam2 = np.max(
            [np.sum((P[:, a] - P[:, b]) ** 2, axis=1) for a in range(nverts) for b in range(a)], axis=0
        )
        tiny = np.abs(dets) <= rel_tol * diam2[:, None] ** (tdim / 2.0)
        mixed = (np.max(dets, axis=1) > 0) & (np.min(dets, axis=1) < 0)
        orig = np.asarray(msh.topology.original_cell_index[:n_owned], dtype=np.int64)
        kinds = [(tiny.any(axis=1), "zero"), (mixed, "mixed")]
        cand = []
        for m, kind in kinds:
            if m.any():
                k = int(np.argmin(np.where(m, orig, np.iinfo(np.int64).max)))
                cand.append(
                    (
                        int(orig[k]),
                        kind,
                        float(np.min(np.abs(dets[k]))),
                        float(np.sqrt(diam2[k])),
                        P[k].mean(axis=0).tolist(),
                    )
                )
        if cand:
            bad = min(cand)
    found = [b for b in comm.allgather(bad) if b is not None]
    if found:
        cell, kind, det, diam, mid = min(found)
        where = f"cell {cell} (0-based, in the order of the input; midpoint {np.round(mid, 6).tolist()})"
        if kind == "zero":
            raise SceneError(
                f"{source}: {where} has zero {_MEASURE[tdim]} (|det J| = {det:.3g} at a corner, "
                f"diameter {diam:.3g}); allowed: cells with |det J| > {rel_tol:g} x diameter^{tdim} "
                "at every corner (remove collapsed cells or duplicate nodes)"
            )
        raise SceneError(
            f"{source}: {where} is not convex (det J changes sign between its corners: "
            f"a re-entrant or self-intersecting {name}); allowed: convex cells, det J of one "
            "sign throughout each cell"
        )
    # overlapping cells: the total |measure| against the measure the boundary encloses
    x = ufl.SpatialCoordinate(msh)
    n = ufl.FacetNormal(msh)
    # x_0 - x0 with x0 the smallest x_0: the same integral (the normals sum to 0), less cancellation
    xg = msh.geometry.x[:, 0]
    x0 = comm.allreduce(float(xg.min()) if xg.size else np.inf, op=MPI.MIN)
    md = {"quadrature_degree": 2}
    fem = dolfinx.fem
    total = comm.allreduce(fem.assemble_scalar(fem.form(1.0 * ufl.dx(domain=msh, metadata=md))), op=MPI.SUM)
    enclosed = comm.allreduce(
        fem.assemble_scalar(fem.form((x[0] - x0) * n[0] * ufl.ds(domain=msh, metadata=md))), op=MPI.SUM
    )
    if abs(total - enclosed) > overlap_tol * abs(enclosed):
        raise SceneError(
            f"{source}: cells overlap (tangled mesh: the cells' total {_MEASURE[tdim]} {total:.10g} "
            f"differs from the {enclosed:.10g} the boundary encloses, relative "
            f"{abs(total - enclosed) / abs(enclosed):.3g}); allowed: cells that tile the domain "
            f"without overlapping (relative difference <= {overlap_tol:g})"
        )


def bounding_geometry(msh, rel_tol: float) -> Geometry:
    """Global bounding box (MPI reduction) and absolute tolerance."""
    gdim = msh.geometry.dim
    x = msh.geometry.x[:, :gdim]
    lo = x.min(axis=0) if x.size else np.full(gdim, np.inf)
    hi = x.max(axis=0) if x.size else np.full(gdim, -np.inf)
    glo, ghi = np.empty(gdim), np.empty(gdim)
    msh.comm.Allreduce(np.ascontiguousarray(lo, dtype=float), glo, op=MPI.MIN)
    msh.comm.Allreduce(np.ascontiguousarray(hi, dtype=float), ghi, op=MPI.MAX)
    return Geometry.from_bbox(glo, ghi, rel_tol)


def locate_boundary_facets(msh, predicate: Predicate, geo: Geometry) -> np.ndarray:
    """Local indices of exterior facets all of whose vertices satisfy ``predicate`` (a ``group``
    predicate: the facets of that physical group)."""
    fdim = msh.topology.dim - 1
    msh.topology.create_connectivity(fdim, msh.topology.dim)
    if predicate.kind == "group":
        d, ents = group_entities(msh, predicate)
        if d != fdim:
            raise SceneError(
                f"where = {{type = 'group', name = {predicate.params['name']!r}}}: a {d}D group; "
                f"allowed: a group of {fdim}D facets"
            )
        return ents
    return mesh.locate_entities_boundary(msh, fdim, lambda x: predicate(x, geo)).astype(np.int32)
