"""Grain snapshots for ParaView: VTU files (meshio) and a ``.pvd`` time collection.

Geometry of one snapshot (:func:`grain_mesh`), in world coordinates (periodic grains at their
wrapped centroid, so a grain across the cell boundary is drawn whole on one side):

* 2D: each grain is a ``polygon`` cell through its surface nodes in contour order (level-set
  templates), or a circle sampled at ``disc_segments`` points (analytic discs); z = 0.
* 3D: ``surface = "hull"`` (default): the triangulated convex hull of each grain's surface
  nodes (analytic spheres: ``sphere_points`` Fibonacci points); a non-convex grain is drawn as
  its hull. ``surface = "points"``: one ``vertex`` cell per node.
* The cell (periodic parallelepiped, or the box of walls) as ``line`` cells; its points have
  ``grain_id = -1``.

Point data: ``grain_id`` (int), ``template`` (int), ``velocity`` (3, the grain's velocity
including the cell's affine field ``L x``, at the grain's centroid), ``omega`` (3, angular
velocity), ``rotation`` (3, rotation vector axis x angle; 2D: (0, 0, theta)), ``radius``
(bounding radius). Every field is constant over a grain.
"""

from __future__ import annotations

import os
from xml.sax.saxutils import quoteattr

import numpy as np

__all__ = ["grain_mesh", "write_grains_vtu", "write_pvd", "PVDCollection"]


def _fibonacci_sphere(n: int) -> np.ndarray:
    k = np.arange(n) + 0.5
    z = 1.0 - 2.0 * k / n
    r = np.sqrt(np.maximum(0.0, 1.0 - z * z))
    t = np.pi * (1.0 + 5.0**0.5) * k
    return np.stack([r * np.cos(t), r * np.sin(t), z], axis=1)


def _hull_triangles(pts: np.ndarray) -> np.ndarray:
    from scipy.spatial import ConvexHull

    return ConvexHull(pts).simplices.astype(np.int64)


def _rotations(orient: np.ndarray, dim: int) -> np.ndarray:
    if dim == 2:
        c, s = np.cos(orient[:, 0]), np.sin(orient[:, 0])
        R = np.zeros((orient.shape[0], 2, 2))
        R[:, 0, 0], R[:, 0, 1], R[:, 1, 0], R[:, 1, 1] = c, -s, s, c
        return R
    from ..integrate import quat_to_matrix

    return quat_to_matrix(orient)


def _rotation_vectors(orient: np.ndarray, dim: int) -> np.ndarray:
    n = orient.shape[0]
    out = np.zeros((n, 3))
    if dim == 2:
        out[:, 2] = orient[:, 0]
        return out
    q = orient / np.linalg.norm(orient, axis=1, keepdims=True)
    q = np.where(q[:, :1] < 0, -q, q)  # scalar part >= 0: angle in [0, pi]
    s = np.linalg.norm(q[:, 1:], axis=1)
    ang = 2.0 * np.arctan2(s, q[:, 0])
    fac = np.where(s > 1e-15, ang / np.where(s > 1e-15, s, 1.0), 2.0)
    return q[:, 1:] * fac[:, None]


def _cell_outline(sim) -> tuple[np.ndarray, np.ndarray]:
    """Corners (m, dim) and edges (k, 2) of the cell (box mode: of the walls' box)."""
    dim = sim.state.dim
    if sim.walls and not any(sim.cell.periodic):
        lo = np.array([sim.walls[2 * a].point[a] for a in range(dim)])
        hi = np.array([sim.walls[2 * a + 1].point[a] for a in range(dim)])
        h, o = np.diag(hi - lo), lo
    else:
        h, o = sim.cell.h, np.zeros(dim)
    corners = np.array(list(np.ndindex(*(2,) * dim)), dtype=float)  # unit cube corners
    pts = o + corners @ h.T
    edges = [
        (i, j)
        for i in range(len(corners))
        for j in range(i + 1, len(corners))
        if np.sum(np.abs(corners[i] - corners[j])) == 1
    ]
    return pts, np.array(edges, dtype=np.int64)


def grain_mesh(
    sim, surface: str = "hull", disc_segments: int = 32, sphere_points: int = 64, outline: bool = True
):
    """A ``meshio.Mesh`` of the grains of a :class:`rve.engine.Simulation` (see the module doc)."""
    import meshio

    if surface not in ("hull", "points"):
        raise ValueError(f"surface: {surface!r}; allowed: 'hull' or 'points'")
    st, b = sim.state, sim.bank
    dim, n = st.dim, st.n
    R = _rotations(st.orient, dim)
    rotvec = _rotation_vectors(st.orient, dim)
    L = sim.velocity_gradient if any(sim.cell.periodic) else np.zeros((dim, dim))
    vel = st.vel + st.pos @ L.T
    omega = np.zeros((n, 3))
    if dim == 2:
        omega[:, 2] = st.omega[:, 0]
    else:
        omega[:] = st.omega
    radius = b.radius[st.template] * st.scale

    # body-frame outline of each template (and its cells), computed once per template
    shapes: dict = {}
    if dim == 2:
        circle = np.stack(
            [
                np.cos(np.linspace(0, 2 * np.pi, disc_segments, endpoint=False)),
                np.sin(np.linspace(0, 2 * np.pi, disc_segments, endpoint=False)),
            ],
            axis=1,
        )
    else:
        ball = _fibonacci_sphere(sphere_points)
        ball_tri = _hull_triangles(ball) if surface == "hull" else None

    def template_shape(t):
        if t in shapes:
            return shapes[t]
        if b.is_disc[t]:
            r = float(b.disc_radius[t])
            if dim == 2:
                s = (circle * r, None)
            else:
                s = (ball * r, ball_tri)
        else:
            o, c = int(b.node_offset[t]), int(b.node_count[t])
            nodes = np.asarray(b.node_flat[o : o + c], dtype=float)
            tri = _hull_triangles(nodes) if (dim == 3 and surface == "hull") else None
            s = (nodes, tri)
        shapes[t] = s
        return s

    pts, gid, tmpl = [], [], []
    blocks: dict = {}  # cell type -> list of connectivity rows (polygons grouped by size)
    off = 0
    for g in range(n):
        t = int(st.template[g])
        body, tri = template_shape(t)
        x = st.pos[g] + (body * st.scale[g]) @ R[g].T
        m = len(x)
        pts.append(x)
        gid.append(np.full(m, g))
        tmpl.append(np.full(m, t))
        if dim == 2:
            blocks.setdefault(("polygon", m), []).append(np.arange(off, off + m))
        elif surface == "hull":
            blocks.setdefault(("triangle", 3), []).extend(list(tri + off))
        else:
            blocks.setdefault(("vertex", 1), []).extend([[k] for k in range(off, off + m)])
        off += m
    P = np.concatenate(pts) if pts else np.zeros((0, dim))
    gid = np.concatenate(gid) if gid else np.zeros(0, int)
    tmpl = np.concatenate(tmpl) if tmpl else np.zeros(0, int)
    if outline:
        cp, ce = _cell_outline(sim)
        blocks[("line", 2)] = list(ce + off)
        P = np.concatenate([P, cp])
        gid = np.concatenate([gid, np.full(len(cp), -1)])
        tmpl = np.concatenate([tmpl, np.full(len(cp), -1)])
    P3 = np.zeros((len(P), 3))
    P3[:, :dim] = P

    def per_point(a, fill=0.0):
        a = np.asarray(a)
        out = np.full((len(gid),) + a.shape[1:], fill, dtype=float)
        ok = gid >= 0
        out[ok] = a[gid[ok]]
        return out

    v3 = np.zeros((n, 3))
    v3[:, :dim] = vel
    cells = [
        meshio.CellBlock(kind, np.asarray(rows, dtype=np.int64)) for (kind, _), rows in blocks.items() if rows
    ]
    point_data = {
        "grain_id": gid.astype(np.int32),
        "template": tmpl.astype(np.int32),
        "velocity": per_point(v3),
        "omega": per_point(omega),
        "rotation": per_point(rotvec),
        "radius": per_point(radius),
    }
    return meshio.Mesh(P3, cells, point_data=point_data)


def write_grains_vtu(path, sim, **kw) -> str:
    """Write :func:`grain_mesh` to ``path`` (.vtu), atomically (mode 0666 less the umask); returns
    the path."""
    from ..util.files import atomic_write

    mesh = grain_mesh(sim, **kw)
    path = os.fspath(path)
    os.makedirs(os.path.dirname(os.path.abspath(path)), exist_ok=True)
    atomic_write(path, lambda tmp: mesh.write(tmp, file_format="vtu"), by_name=True, what="a VTU snapshot")
    return path


def write_pvd(path, entries) -> str:
    """A ParaView collection: entries are (time, file) with file relative to the .pvd's folder."""
    from ..util.files import atomic_write

    lines = [
        '<?xml version="1.0"?>',
        '<VTKFile type="Collection" version="0.1" byte_order="LittleEndian">',
        "  <Collection>",
    ]
    for time, f in entries:
        lines.append(
            f'    <DataSet timestep={quoteattr(repr(float(time)))} group="" part="0" '
            f"file={quoteattr(str(f))}/>"
        )
    lines += ["  </Collection>", "</VTKFile>", ""]
    path = os.fspath(path)
    os.makedirs(os.path.dirname(os.path.abspath(path)), exist_ok=True)
    atomic_write(path, "\n".join(lines), what="the VTU collection")
    return path


class PVDCollection:
    """Snapshots written one by one into a folder, with the ``.pvd`` rewritten after each."""

    def __init__(self, pvd_path, entries=()):
        self.path = os.fspath(pvd_path)
        self.entries = list(entries)

    def add(self, sim, name: str, time: float | None = None, **kw) -> str:
        folder = os.path.dirname(os.path.abspath(self.path))
        f = write_grains_vtu(os.path.join(folder, name), sim, **kw)
        self.entries.append((sim.time if time is None else time, os.path.relpath(f, folder)))
        write_pvd(self.path, self.entries)
        return f
