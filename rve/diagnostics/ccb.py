"""Closed-connected boundaries (CCB) of contacting grains and the strain they enclose (Eq. 2.6-2.8).

A CCB (thesis Fig. 2.7) is a closed chain of grains in which each grain touches the next; the
polygon through their centroids bounds a domain whose average strain rate follows from the
velocities of the chain alone (Eq. 2.8):

    <eps_dot> = (1 / V_ccb) sum_alpha |d^alpha| sym(v^alpha (x) t^alpha),

with d^alpha the branch vector of link alpha, v^alpha the mean velocity of its two grains and
t^alpha the outward unit normal to d^alpha (counterclockwise loop: t = (d_y, -d_x) / |d|).
This is the divergence theorem (Eq. 2.7) on the centroid polygon with the velocity interpolated
linearly along each link, so it is *exact* for any affine motion of the chain.

Construction (the thesis calls CCB construction an open problem and surrounds its sample with
a regular boundary belt instead). Here it is automatic:

1. the contact graph: grains are vertices at their centroids, grain-grain contacts are straight
   edges (for discs with small overlaps this drawing is planar);
2. a region: the whole sample (wall-bounded box), or a window of the periodic cell (a fraction
   ``window`` of each cell vector around ``centre``, in reduced coordinates; positions are
   unwrapped about the centre, so a window may straddle the cell boundary) -- a periodic cell has
   no outer boundary of its own;
3. the largest connected component of the graph restricted to the region (rattlers and loose
   clusters drop out);
4. its *outer face*: starting from the leftmost vertex, walk the planar graph always taking the
   next edge counterclockwise from the one we came along (the face to the right of the walk is
   the unbounded one). The walk is a closed chain of contacting grains, counterclockwise, around
   every other grain of the component.

Bridges and dangling chains are walked in both directions: their two passes cancel in Eq. 2.8
and in the area, so the chain needs no pruning.

Strain over a finite interval: the tracker in :mod:`rve.diagnostics` moves the vertices of the
chain built at the start of the interval by the grains' displacements and evaluates Eq. 2.8 on the
mid-interval polygon (``strain_increment``), which is exact for affine motion to third order in
the increment (a centred rule).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

DEFAULT_PERIODIC_WINDOW = 0.8


@dataclass(frozen=True, eq=False)
class CCB:
    """A closed-connected boundary.

    grains (m,) grain indices along the loop, counterclockwise; link k joins vertex k and
    vertex k+1 (mod m); a grain may appear more than once (bridges are walked both ways).
    points (m, 2) centroid positions at build time in one contiguous (unwrapped) frame.
    area: area enclosed (shoelace, > 0). n_component: grains in the component it bounds.
    """

    grains: np.ndarray
    points: np.ndarray
    area: float
    n_component: int

    @property
    def n_links(self) -> int:
        return int(self.grains.shape[0])

    @property
    def n_grains(self) -> int:
        return int(np.unique(self.grains).shape[0])


def polygon_area(points) -> float:
    """Signed shoelace area (positive for a counterclockwise loop)."""
    p = np.asarray(points, float)
    q = np.roll(p, -1, axis=0)
    return 0.5 * float(np.sum(p[:, 0] * q[:, 1] - q[:, 0] * p[:, 1]))


def outer_face(points, ei, ej) -> np.ndarray:
    """Vertex sequence of the outer face of a planar straight-line graph, counterclockwise.

    points (nv, 2); edges (ei[k], ej[k]). The graph should be connected (otherwise the face of
    the component holding the leftmost vertex is returned). A closed walk: vertex k links to
    vertex k+1 and the last to the first.
    """
    pts = np.asarray(points, float)
    ei = np.asarray(ei, np.int64)
    ej = np.asarray(ej, np.int64)
    keep = ei != ej
    a, b = np.minimum(ei[keep], ej[keep]), np.maximum(ei[keep], ej[keep])
    if a.size == 0:
        return np.zeros(0, np.int64)
    und = np.unique(np.stack([a, b], axis=1), axis=0)
    src = np.concatenate([und[:, 0], und[:, 1]])
    dst = np.concatenate([und[:, 1], und[:, 0]])
    vec = pts[dst] - pts[src]
    ang = np.arctan2(vec[:, 1], vec[:, 0])
    order = np.lexsort((ang, src))  # darts grouped by source, counterclockwise by angle
    src, dst, ang = src[order], dst[order], ang[order]
    nv = pts.shape[0]
    start = np.searchsorted(src, np.arange(nv + 1))
    # position of each dart's reverse in the sorted list
    key = src * nv + dst
    rkey = dst * nv + src
    # within a source the darts are sorted by angle, not by destination: look keys up by index map
    idx = np.argsort(key, kind="stable")
    rev = idx[np.searchsorted(key[idx], rkey)]

    def nxt(d):
        # at v = dst[d], the dart following the reverse dart (v -> src[d]) counterclockwise
        r = rev[d]
        v = src[r]
        k = r + 1
        return start[v] if k >= start[v + 1] else k

    used = np.unique(src)
    cand = used[np.lexsort((pts[used, 1], pts[used, 0]))]
    v0 = int(cand[0])
    first = int(start[v0])  # smallest angle from the leftmost vertex: straight down-ish first
    walk = [v0]
    d = nxt(first)
    limit = src.shape[0] + 1
    while d != first and len(walk) <= limit:
        walk.append(int(src[d]))
        d = nxt(d)
    return np.asarray(walk, np.int64)


def _largest_component(n, ei, ej) -> np.ndarray:
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

    g = coo_matrix((np.ones(ei.shape[0]), (ei, ej)), shape=(n, n))
    nc, lab = connected_components(g, directed=False)
    if ei.size == 0:
        return np.zeros(n, bool)
    counts = np.bincount(lab[np.concatenate([ei, ej])], minlength=nc)
    return lab == int(np.argmax(counts))


def build(pos, i, j, branch, h=None, periodic=(False, False), window=None, centre=None) -> CCB | None:
    """The CCB of a contact network (see the module text for the construction).

    pos (n, 2) centroids; contacts i, j (m,) with branch (m, 2) = x_j + h S - x_i.
    h: cell matrix (columns = cell vectors), needed for a periodic cell; periodic: flags.
    window: fraction (0, 1] of each cell vector kept around ``centre`` (reduced coordinates,
    default the cell centre); None keeps everything (allowed only without periodic axes). For a
    non-periodic sample, window and centre refer to the bounding box of the centroids.
    Returns None when fewer than 3 grains are connected.
    """
    pos = np.asarray(pos, float)
    if pos.ndim != 2 or pos.shape[1] != 2:
        raise ValueError(f"ccb.build: pos shape {pos.shape}; allowed: (n, 2) (CCBs are two-dimensional)")
    i = np.asarray(i, np.int64)
    j = np.asarray(j, np.int64)
    branch = np.asarray(branch, float)
    n = pos.shape[0]
    per = tuple(bool(p) for p in periodic)
    if any(per):
        if h is None:
            raise ValueError("ccb.build: a periodic cell needs h (cell vectors as columns)")
        if window is None:
            raise ValueError(
                "ccb.build: a periodic cell has no outer boundary; give window in (0, 1) "
                f"(e.g. {DEFAULT_PERIODIC_WINDOW})"
            )
        H = np.asarray(h, float)
        origin = np.zeros(2)
    else:
        lo, hi = pos.min(axis=0), pos.max(axis=0)
        H = np.diag(np.maximum(hi - lo, 1e-300))
        origin = lo  # reduced coordinates in [0, 1] of the bounding box
    if window is not None and not (0 < float(window) <= 1):
        raise ValueError(f"ccb.build: window {window!r}; allowed: 0 < window <= 1")
    c = np.full(2, 0.5) if centre is None else np.asarray(centre, float)
    s = (pos - origin) @ np.linalg.inv(H).T
    if any(per):
        for a in range(2):
            if per[a]:
                s[:, a] -= np.round(s[:, a] - c[a])
    x = s @ H.T + origin
    if window is None:
        inside = np.ones(n, bool)
    else:
        w = float(window)
        inside = np.all(np.abs(s - c) <= 0.5 * w + 1e-12, axis=1)
    m = inside[i] & inside[j] & (i != j)
    if any(per) and m.any():
        # keep only links whose two grains are the same periodic images in the unwrapped frame
        gap = x[j[m]] - x[i[m]] - branch[m]
        scale = np.linalg.norm(branch[m], axis=1) + 1e-300
        ok = np.linalg.norm(gap, axis=1) <= 1e-6 * scale
        mm = np.flatnonzero(m)
        m[mm[~ok]] = False
    ei, ej = i[m], j[m]
    if ei.size < 2:
        return None
    comp = _largest_component(n, ei, ej)
    k = comp[ei] & comp[ej]
    ei, ej = ei[k], ej[k]
    if int(comp.sum()) < 3:
        return None
    walk = outer_face(x, ei, ej)
    if walk.size < 3:
        return None
    pts = x[walk]
    area = polygon_area(pts)
    if not area > 0:
        return None
    return CCB(grains=walk, points=pts, area=area, n_component=int(comp.sum()))


def from_cell(cell, window=None, centre=None) -> CCB | None:
    """The CCB of a :class:`rve.cell.Cell` from its current grain-grain contacts.

    Periodic cells use ``window`` (default ``DEFAULT_PERIODIC_WINDOW``) around ``centre``;
    wall-bounded boxes use the whole sample unless a window is given.
    """
    sim = cell.sim
    if sim.state.dim != 2:
        raise ValueError(f"ccb.from_cell: dimension {sim.state.dim}; allowed: 2 (Eq. 2.8 is two-dimensional)")
    c = sim.contacts(fresh=True)
    per = tuple(sim.cell.periodic)
    if any(per) and window is None:
        window = DEFAULT_PERIODIC_WINDOW
    return build(sim.state.pos, c.i, c.j, c.branch, h=sim.cell.h, periodic=per, window=window, centre=centre)


def strain_increment(points0, points1):
    """Eq. 2.8 over an interval: the chain's vertices move from points0 to points1 (m, 2).

    Returns (eps, grad, area_mid): the symmetric strain increment (2, 2), the mean displacement
    gradient (1/A) sum_links |d| u_bar (x) t (2, 2) (so grad = F - I for affine motion, measured
    on the mid-interval polygon) and the mid-interval area.
    """
    p0 = np.asarray(points0, float)
    p1 = np.asarray(points1, float)
    pm = 0.5 * (p0 + p1)
    du = p1 - p0
    d = np.roll(pm, -1, axis=0) - pm
    ubar = 0.5 * (du + np.roll(du, -1, axis=0))
    nd = np.stack([d[:, 1], -d[:, 0]], axis=1)  # |d| t (outward for a counterclockwise loop)
    area = polygon_area(pm)
    grad = np.einsum("ki,kj->ij", ubar, nd) / area
    return 0.5 * (grad + grad.T), grad, area


def link_vectors(points) -> np.ndarray:
    """Branch vectors (m, 2) of the loop's links, vertex k -> k+1."""
    p = np.asarray(points, float)
    return np.roll(p, -1, axis=0) - p


__all__ = [
    "CCB",
    "DEFAULT_PERIODIC_WINDOW",
    "build",
    "from_cell",
    "outer_face",
    "polygon_area",
    "strain_increment",
    "link_vectors",
]
