"""Surface nodes of a grain template (thesis App. B.4) and their weights.

The nodes lie on the zero level set of the (bi/tri)linear interpolant (Eq. B.1) to within
1e-9 g, with a spacing of at most ``node_spacing``: in 2D neighbouring nodes along the contour are
at most ``node_spacing`` apart; in 3D every point of the marching-cubes surface (vertices and
triangle centroids) lies within ``node_spacing / 2`` of a node, so that the largest node-free
disc on the surface has diameter <= node_spacing (node-to-node spacing of neighbours <=
node_spacing, as in 2D). Each node carries the boundary length (2D) / area (3D) it represents.
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components
from scipy.spatial import cKDTree
from skimage import measure

from .levelset import OUTSIDE


@nb.njit(cache=True)
def _farthest_points(cand, n_vert, first, radius, out):
    """Farthest-point sampling: greedily pick, among the first n_vert rows of cand, the one
    farthest from those picked (starting with ``first``) until every row of cand lies within
    ``radius`` of a pick. Writes the picks into out; returns their number (or -1 if out fills).
    """
    m = cand.shape[0]
    dim = cand.shape[1]
    dmin = np.full(m, np.inf)
    cur = first
    count = 0
    while True:
        if count >= out.shape[0]:
            return -1
        out[count] = cur
        count += 1
        worst_all = 0.0
        worst_v = -1.0
        arg_v = -1
        for p in range(m):
            d2 = 0.0
            for a in range(dim):
                t = cand[p, a] - cand[cur, a]
                d2 += t * t
            if d2 < dmin[p]:
                dmin[p] = d2
            if dmin[p] > worst_all:
                worst_all = dmin[p]
            if p < n_vert and dmin[p] > worst_v:
                worst_v = dmin[p]
                arg_v = p
        if worst_all <= radius * radius or arg_v < 0 or worst_v <= 0.0:
            return count
        cur = arg_v


def _newton_to_surface(ls, pts, iterations=20, tol=1e-12):
    """Move pts onto the interpolant's zero set by p <- p - phi grad / |grad|^2."""
    pts = np.array(pts, dtype=np.float64)
    step_cap = ls.spacing
    for _ in range(iterations):
        val, grad = ls.evaluate(pts)
        gg = np.einsum("ij,ij->i", grad, grad)
        if np.any(val >= OUTSIDE) or np.any(gg <= 0.0):
            raise ValueError(
                "levelset: a surface node left the grid or met a zero gradient; "
                "allowed: a level set with a margin of valid cells"
            )
        if np.max(np.abs(val)) <= tol * ls.spacing:
            break
        step = (val / gg)[:, None] * grad
        sl = np.sqrt(np.einsum("ij,ij->i", step, step))
        step *= np.minimum(1.0, step_cap / np.maximum(sl, 1e-300))[:, None]
        pts -= step
    return pts


def _nodes_2d(ls, spacing):
    """Nodes at uniform arc length on the single closed zero contour, projected onto phi = 0."""
    g = ls.spacing
    closed = _closed_contours_2d(ls)
    if closed is None:
        raise ValueError(
            "levelset: the zero contour reaches the grid border; allowed: a "
            "grain enclosed by the grid (use a larger margin)"
        )
    big = [c for a, c in closed if a >= 1.0]
    if len(big) != 1:
        raise ValueError(
            f"levelset: {len(big)} separate closed zero contours of area >= 1 cell (disjoint "
            "bodies or holes); allowed: exactly one simply connected grain"
        )
    poly = ls.origin + g * big[0]
    seg = np.linalg.norm(np.diff(poly, axis=0), axis=1)
    s = np.concatenate([[0.0], np.cumsum(seg)])
    perim = s[-1]
    n = max(3, math.ceil(perim / spacing))
    for _ in range(20):
        t = np.arange(n) * (perim / n)
        pts = np.stack([np.interp(t, s, poly[:, 0]), np.interp(t, s, poly[:, 1])], axis=1)
        pts = _newton_to_surface(ls, pts)
        gaps = np.linalg.norm(np.roll(pts, -1, axis=0) - pts, axis=1)
        if gaps.max() <= spacing:
            break
        n = math.ceil(n * gaps.max() / spacing) + 1
    weights = 0.5 * (gaps + np.roll(gaps, 1))
    return pts, weights


def _surface_3d(ls):
    """Marching-cubes surface of ls's zero set (vertices in space, faces, triangle areas) and the
    number of its connected pieces of area >= one grid cell squared (the node extraction needs 1)."""
    g = ls.spacing
    verts, faces, _, _ = measure.marching_cubes(np.asarray(ls.phi, dtype=np.float64), 0.0)
    verts = ls.origin + g * verts.astype(np.float64)
    tri = verts[faces]
    area = 0.5 * np.linalg.norm(np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]), axis=1)
    nv = len(verts)
    rows = np.concatenate([faces[:, 0], faces[:, 1], faces[:, 2]])
    cols = np.concatenate([faces[:, 1], faces[:, 2], faces[:, 0]])
    adj = coo_matrix((np.ones(len(rows)), (rows, cols)), shape=(nv, nv))
    n_comp, label = connected_components(adj, directed=False)
    n_big = 1
    if n_comp > 1:
        comp_area = np.bincount(label[faces[:, 0]], weights=area, minlength=n_comp)
        n_big = int(np.sum(comp_area >= g * g))
    return verts, faces, area, n_big


def _closed_contours_2d(ls):
    """The closed zero contours of a 2D ls (grid-index coordinates) with their areas in cells,
    or None where a contour is open (reaches the grid border)."""
    closed = []
    for c in measure.find_contours(np.asarray(ls.phi, dtype=np.float64), 0.0):
        if not np.allclose(c[0], c[-1]):
            return None
        x, y = c[:, 0], c[:, 1]
        closed.append((0.5 * abs(float(np.dot(x[:-1], y[1:]) - np.dot(x[1:], y[:-1]))), c))
    return closed


def separate_zero_surfaces(ls) -> int:
    """How many separate zero surfaces (3D: connected marching-cubes pieces of area >= g^2) or
    closed zero contours (2D: of area >= 1 cell) the node extraction of ls would find; it accepts
    exactly 1. -1 where a 2D contour is open. The grain constructions call it to repair only the
    level sets that extraction would refuse."""
    if ls.dim == 3:
        phi = np.asarray(ls.phi, dtype=np.float64)
        if phi.min() > 0.0 or phi.max() <= 0.0:
            return 0
        return _surface_3d(ls)[3]
    closed = _closed_contours_2d(ls)
    return -1 if closed is None else sum(1 for a, _ in closed if a >= 1.0)


def _nodes_3d(ls, spacing):
    """Farthest-point subset of the marching-cubes vertices covering the surface within
    spacing / 2, projected onto phi = 0; weights = mesh area nearest to each node (vertex
    areas assigned to the nearest node)."""
    phi = np.asarray(ls.phi, dtype=np.float64)
    for a in range(3):
        if np.min(np.moveaxis(phi, a, 0)[[0, -1]]) <= 0.0:
            raise ValueError(
                "levelset: the zero surface reaches the grid border; allowed: a "
                "grain enclosed by the grid (use a larger margin)"
            )
    verts, faces, area, n_big = _surface_3d(ls)
    tri = verts[faces]
    nv = len(verts)
    if n_big > 1:
        raise ValueError(
            f"levelset: {n_big} separate zero surfaces (disjoint bodies or cavities); "
            "allowed: exactly one grain"
        )
    cent = tri.mean(axis=1)
    cand = np.ascontiguousarray(np.concatenate([verts, cent]))
    # slack for the projection of picks onto phi = 0 (they are MC vertices: already on it)
    radius = 0.5 * spacing * 0.98
    first = int(np.argmax(np.einsum("ij,ij->i", verts, verts)))
    out = np.empty(nv, dtype=np.int64)
    count = _farthest_points(cand, nv, first, radius, out)
    if count < 0:
        count = nv
    nodes = _newton_to_surface(ls, verts[out[:count]])
    # vertex areas (a third of each incident triangle) go to the nearest node; every node is
    # a vertex, so every node gets a positive weight
    vert_area = np.bincount(faces.ravel(), weights=np.repeat(area / 3.0, 3), minlength=nv)
    _, owner = cKDTree(nodes).query(verts)
    weights = np.bincount(owner, weights=vert_area, minlength=len(nodes))
    return nodes, weights
