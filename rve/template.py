"""Grain templates: level set, surface nodes and mass properties (thesis App. B.3-B.4).

A :class:`GrainTemplate` is immutable and shared by every grain cloned from it. It lives in the
BODY frame: the level-set origin is shifted so that the centroid is at 0, the axes are the grid
axes (no rotation to principal axes). Its mass properties are per unit density.

Mass properties (Eq. B.3-B.5): with the smoothed Heaviside H of Eq. B.3 (smoothing half-width
``heaviside_eps_cells`` grid cells, thesis 1.5) applied to -phi/g at the grid points,

    V = g^d sum w,   c = g^d sum w x / V,   I = g^d sum w (|x - c|^2 1 - (x - c)(x - c)^T)

(d = 2: area and the polar moment Izz = g^2 sum w |x - c|^2; d = 3: volume and the full
tensor, off-diagonals minus the product sums as in B.5), with weights w = H(-phi / g).

Accuracy. On an exact signed distance the smoothing biases every sum by c eps^2 + O(eps^4)
(Steiner formula of the parallel bodies): +pi eps^2 (1/3 - 2/pi^2) g^2 ~ 0.92 g^2 on the area
of any smooth convex 2D grain, +M eps^2 (1/3 - 2/pi^2) g^2 on a 3D volume (M: integral of
mean curvature, 4 pi r for a sphere); on the moments the relative bias is several times larger
(disc 6 x 0.294 g^2 / r^2: +0.44 % at 40 cells across, sphere 10 x 0.294 g^2 / r^2: +0.74 %).
The literal thesis sums therefore miss 0.5 % on the inertia at 40 cells. By default
(``smoothing_correction=True``) the weights are the Richardson extrapolation to eps -> 0 of
the sums at eps and 2/3 eps (:func:`heaviside_weights`), which removes the eps^2 term. Measured
at 40 cells across the LONG axis (tests/rve/test_template.py; the 0.5 % acceptance holds with
a wide margin, also 40 across the long axis of a 3:2:1 ellipsoid):

    shape              volume      inertia (max)   thesis sums: volume, inertia
    disc               -0.001 %    +0.004 %        +0.07 %, +0.44 %
    sphere             +0.000 %    -0.001 %        +0.22 %, +0.74 %
    ellipse 2:1        -0.004 %    +0.004 %        +0.15 %, +0.82 %
    ellipse 3:1        +0.003 %    +0.004 %        +0.22 %, +1.15 %
    ellipsoid 2:1.5:1  +0.0003 %   0.003 %         +0.45 %, +1.66 %
    ellipsoid 3:2:1    +0.002 %    0.006 %         +0.70 %, +2.57 %

Surface nodes (B.4): on the zero level set of the (bi/tri)linear interpolant (Eq. B.1) to
within 1e-9 g, with a spacing of at most ``node_spacing``: in 2D neighbouring nodes along
the contour are at most ``node_spacing`` apart; in 3D every point of the marching-cubes
surface (vertices and triangle centroids) lies within ``node_spacing / 2`` of a node, so that
the largest node-free disc on the surface has diameter <= node_spacing (node-to-node spacing of
neighbours <= node_spacing, as in 2D). Each node carries the boundary length (2D) / area (3D)
it represents.

:class:`TemplateBank` packs several templates into flat arrays for the numba contact kernels;
:func:`_bank_interp2` / :func:`_bank_interp3` interpolate one template of a bank.
"""

from __future__ import annotations

import dataclasses
import math
import numbers
from dataclasses import dataclass

import numba as nb
import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components
from scipy.spatial import cKDTree
from skimage import measure

from . import shapes
from .levelset import OUTSIDE, LevelSet, _bank_eval2, _bank_eval3, _bank_interp2, _bank_interp3  # noqa: F401

__all__ = [
    "GrainTemplate",
    "TemplateBank",
    "pack_templates",
    "disc_template",
    "sphere_template",
    "heaviside",
    "heaviside_weights",
]

DEFAULT_NODE_SPACING_FRACTION = 0.08
"""Default node spacing as a fraction of the equivalent diameter (thesis B.4: below d/10)."""

HEAVISIDE_EPS_CELLS = 1.5
"""Thesis value of the Heaviside smoothing half-width epsilon of Eq. B.3, in grid cells."""


# --------------------------------------------------------------------------------------------
# kernels
# --------------------------------------------------------------------------------------------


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


# --------------------------------------------------------------------------------------------
# helpers
# --------------------------------------------------------------------------------------------


def heaviside(phi_cells, eps_cells=HEAVISIDE_EPS_CELLS):
    """Smoothed Heaviside of Eq. B.3 at phi (in grid cells), half-width eps (cells):
    0 below -eps, 1 above eps, (1 + phi/eps + sin(pi phi/eps)/pi)/2 between."""
    t = np.clip(np.asarray(phi_cells, dtype=np.float64) / eps_cells, -1.0, 1.0)
    h = 0.5 * (1.0 + t + np.sin(np.pi * t) / np.pi)
    return np.where(t <= -1.0, 0.0, np.where(t >= 1.0, 1.0, h))


def _readonly(a, dtype=np.float64):
    """A read-only C-contiguous copy of a (no copy if a already is one, so that copies of a
    template share their arrays)."""
    if isinstance(a, np.ndarray) and a.dtype == dtype and a.flags.c_contiguous and \
            not a.flags.writeable:
        return a
    a = np.array(a, dtype=dtype, order="C", copy=True)
    a.setflags(write=False)
    return a


def _positive(name, value):
    if isinstance(value, bool) or not isinstance(value, numbers.Real) or \
            not (float(value) > 0.0 and math.isfinite(float(value))):
        raise ValueError(f"{name}: {value!r}; allowed: a finite number > 0")
    return float(value)


SMOOTHING_CORRECTION_RATIO = 2.0 / 3.0
"""Second Heaviside half-width, as a fraction of the first, of the Richardson correction."""


def heaviside_weights(phi_cells, eps_cells=HEAVISIDE_EPS_CELLS, correct=True):
    """Quadrature weights (per cell volume g^d) of the mass sums Eq. B.4-B.5 at grid values
    phi (cells): H(-phi) of Eq. B.3, or with ``correct`` its Richardson extrapolation
    to eps -> 0 from half-widths eps and eps2 = 2/3 eps,

        w = (eps^2 H_eps2(-phi) - eps2^2 H_eps(-phi)) / (eps^2 - eps2^2) = 1.8 H_eps2 - 0.8 H_eps,

    which removes the O(eps^2) curvature bias of the smoothing (the sums are even in eps and
    the bias of area, volume and moments is c eps^2 + O(eps^4) on a signed distance). The band
    stays within eps of the surface. Weights slightly outside [0, 1] in the band are expected.
    """
    if not correct:
        return heaviside(-phi_cells, eps_cells)
    e2 = SMOOTHING_CORRECTION_RATIO * eps_cells
    a = eps_cells**2 / (eps_cells**2 - e2**2)
    return a * heaviside(-phi_cells, e2) + (1.0 - a) * heaviside(-phi_cells, eps_cells)


def _mass_properties(ls, eps_cells, correct=True):
    """Volume, centroid, second-moment tensor J = int (x - c)(x - c)^T of the unit-density body
    from the smoothed Heaviside sums of Eq. B.4-B.5 (grid-point coordinates, frame of ls)."""
    g = ls.spacing
    phi = np.asarray(ls.phi, dtype=np.float64) / g
    border = min(float(np.min(np.moveaxis(phi, a, 0)[[0, -1]])) for a in range(phi.ndim))
    if border < eps_cells * (1.0 - 1e-9):
        raise ValueError(
            f"levelset: phi reaches {border:.3g} cells at the grid border, within the Heaviside "
            f"band (heaviside_eps_cells={eps_cells:g}); allowed: a grid extending at least "
            "heaviside_eps_cells beyond the surface (use a larger margin)"
        )
    w = heaviside_weights(phi, eps_cells, correct)
    m0 = float(w.sum())
    if m0 <= 0.0:
        raise ValueError("levelset: no grid point is inside (phi < 0); allowed: a grain")
    dim = phi.ndim
    axes = ls.grid_points()
    vol = m0 * g**dim
    # separable sums: marginals of w along each axis
    cen = np.empty(dim)
    marg = []
    for a in range(dim):
        other = tuple(b for b in range(dim) if b != a)
        marg.append(w.sum(axis=other))
        cen[a] = float(marg[a] @ axes[a]) / m0
    rel = [axes[a] - cen[a] for a in range(dim)]
    J = np.empty((dim, dim))
    for a in range(dim):
        J[a, a] = float(marg[a] @ (rel[a] ** 2))
        for b in range(a + 1, dim):
            other = tuple(q for q in range(dim) if q not in (a, b))
            wab = w.sum(axis=other) if other else w
            J[a, b] = J[b, a] = float(rel[a] @ wab @ rel[b])
    J *= g**dim
    return vol, cen, J


def _inertia_from_second_moments(J):
    """Inertia per unit density from J (Eq. B.5): 2D [[Jxx + Jyy]], 3D tr(J) 1 - J."""
    if J.shape[0] == 2:
        return np.array([[J[0, 0] + J[1, 1]]])
    return np.trace(J) * np.eye(3) - J


def _principal(J, inertia):
    """Principal moments (ascending) and axes (columns). 3D: of the inertia tensor. 2D: of the
    in-plane tensor [[Jyy, -Jxy], [-Jxy, Jxx]] (trace = Izz), whose axes turn with the grain."""
    if J.shape[0] == 2:
        t = np.array([[J[1, 1], -J[0, 1]], [-J[0, 1], J[0, 0]]])
    else:
        t = inertia
    vals, vecs = np.linalg.eigh(0.5 * (t + t.T))
    return vals, vecs


def _newton_to_surface(ls, pts, iterations=20, tol=1e-12):
    """Move pts onto the interpolant's zero set by p <- p - phi grad / |grad|^2."""
    pts = np.array(pts, dtype=np.float64)
    step_cap = ls.spacing
    for _ in range(iterations):
        val, grad = ls.evaluate(pts)
        gg = np.einsum("ij,ij->i", grad, grad)
        if np.any(val >= OUTSIDE) or np.any(gg <= 0.0):
            raise ValueError("levelset: a surface node left the grid or met a zero gradient; "
                             "allowed: a level set with a margin of valid cells")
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
    phi = np.asarray(ls.phi, dtype=np.float64)
    contours = measure.find_contours(phi, 0.0)
    closed = []
    for c in contours:
        if not np.allclose(c[0], c[-1]):
            raise ValueError("levelset: the zero contour reaches the grid border; allowed: a "
                             "grain enclosed by the grid (use a larger margin)")
        x, y = c[:, 0], c[:, 1]
        area = 0.5 * abs(float(np.dot(x[:-1], y[1:]) - np.dot(x[1:], y[:-1])))
        closed.append((area, c))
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


def _nodes_3d(ls, spacing):
    """Farthest-point subset of the marching-cubes vertices covering the surface within
    spacing / 2, projected onto phi = 0; weights = mesh area nearest to each node (vertex
    areas assigned to the nearest node)."""
    g = ls.spacing
    phi = np.asarray(ls.phi, dtype=np.float64)
    for a in range(3):
        if np.min(np.moveaxis(phi, a, 0)[[0, -1]]) <= 0.0:
            raise ValueError("levelset: the zero surface reaches the grid border; allowed: a "
                             "grain enclosed by the grid (use a larger margin)")
    verts, faces, _, _ = measure.marching_cubes(phi, 0.0)
    verts = ls.origin + g * verts.astype(np.float64)
    tri = verts[faces]
    area = 0.5 * np.linalg.norm(np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]), axis=1)
    nv = len(verts)
    rows = np.concatenate([faces[:, 0], faces[:, 1], faces[:, 2]])
    cols = np.concatenate([faces[:, 1], faces[:, 2], faces[:, 0]])
    adj = coo_matrix((np.ones(len(rows)), (rows, cols)), shape=(nv, nv))
    n_comp, label = connected_components(adj, directed=False)
    if n_comp > 1:
        comp_area = np.bincount(label[faces[:, 0]], weights=area, minlength=n_comp)
        if np.sum(comp_area >= g * g) > 1:
            raise ValueError(
                f"levelset: {int(np.sum(comp_area >= g * g))} separate zero surfaces (disjoint "
                "bodies or cavities); allowed: exactly one grain"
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


def _equivalent_diameter(dim, volume):
    if dim == 2:
        return 2.0 * math.sqrt(volume / math.pi)
    return (6.0 * volume / math.pi) ** (1.0 / 3.0)


# --------------------------------------------------------------------------------------------
# templates
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class GrainTemplate:
    """An immutable grain shape in its body frame (centroid at 0, grid axes), unit density.

    dim:               2 or 3.
    levelset:          :class:`rve.levelset.LevelSet`, body frame.
    nodes:             (n_nodes, dim) float64 surface nodes on phi = 0 (B.4).
    node_weights:      (n_nodes,) boundary length (2D) / area (3D) each node represents; they
                       sum to the perimeter / surface area.
    volume:            area (2D) / volume (3D), Eq. B.4 with rho = 1.
    inertia:           2D (1, 1) [[Izz]]; 3D (3, 3) tensor about the centroid, Eq. B.5
                       (off-diagonals: minus the product sums), per unit density.
    principal_moments: ascending eigenvalues; 3D: of ``inertia``; 2D: of the in-plane tensor
                       [[int y^2, -int xy], [-int xy, int x^2]] (their sum is Izz).
    principal_axes:    (dim, dim) eigenvectors as columns (diagnostics only; the body frame is
                       not rotated onto them).
    radius:            bounding radius max |node|.
    kind:              "levelset", or "disc" / "sphere" (exact mass properties; contact may
                       use the analytic shape).
    disc_radius:       radius for kind disc / sphere, else nan.
    name:              free label.
    """

    dim: int
    levelset: LevelSet
    nodes: np.ndarray
    node_weights: np.ndarray
    volume: float
    inertia: np.ndarray
    principal_moments: np.ndarray
    principal_axes: np.ndarray
    radius: float
    kind: str
    disc_radius: float
    name: str = ""

    def __post_init__(self):
        if self.dim not in (2, 3):
            raise ValueError(f"GrainTemplate.dim: {self.dim!r}; allowed: 2 or 3")
        if not isinstance(self.levelset, LevelSet) or self.levelset.dim != self.dim:
            raise ValueError(f"GrainTemplate.levelset: must be a {self.dim}D LevelSet")
        nodes = _readonly(self.nodes)
        if nodes.ndim != 2 or nodes.shape[1] != self.dim or len(nodes) < 1:
            raise ValueError(f"GrainTemplate.nodes: shape {nodes.shape}; allowed: (n, {self.dim})")
        w = _readonly(self.node_weights)
        if w.shape != (len(nodes),):
            raise ValueError(f"GrainTemplate.node_weights: shape {w.shape}; allowed: "
                             f"({len(nodes)},)")
        ishape = (1, 1) if self.dim == 2 else (3, 3)
        inertia = _readonly(self.inertia)
        if inertia.shape != ishape:
            raise ValueError(f"GrainTemplate.inertia: shape {inertia.shape}; allowed: {ishape}")
        if self.kind not in ("levelset", "disc", "sphere"):
            raise ValueError(f"GrainTemplate.kind: {self.kind!r}; allowed: 'levelset', "
                             "'disc', 'sphere'")
        if not float(self.volume) > 0.0:
            raise ValueError(f"GrainTemplate.volume: {self.volume!r}; allowed: > 0")
        object.__setattr__(self, "nodes", nodes)
        object.__setattr__(self, "node_weights", w)
        object.__setattr__(self, "inertia", inertia)
        object.__setattr__(self, "principal_moments", _readonly(self.principal_moments))
        object.__setattr__(self, "principal_axes", _readonly(self.principal_axes))
        object.__setattr__(self, "volume", float(self.volume))
        object.__setattr__(self, "radius", float(self.radius))
        object.__setattr__(self, "disc_radius", float(self.disc_radius))

    @property
    def n_nodes(self) -> int:
        return len(self.nodes)

    @property
    def equivalent_diameter(self) -> float:
        """Diameter of the disc / sphere of the same area / volume."""
        return _equivalent_diameter(self.dim, self.volume)

    @classmethod
    def from_levelset(cls, ls, node_spacing=None,
                      max_node_spacing_fraction=DEFAULT_NODE_SPACING_FRACTION,
                      heaviside_eps_cells=HEAVISIDE_EPS_CELLS, name="", *,
                      smoothing_correction=True):
        """Template of the grain phi < 0 of ``ls`` (any frame; it is re-centred).

        Mass properties from the smoothed Heaviside sums (Eq. B.3-B.5, half-width
        ``heaviside_eps_cells`` cells), by default Richardson-corrected for the smoothing
        bias (``smoothing_correction``, see :func:`heaviside_weights`; False: the thesis'
        sums literally); the level set is translated so the centroid is at 0.
        Surface nodes (B.4) at spacing ``node_spacing`` (default
        ``max_node_spacing_fraction`` x equivalent diameter; 0.08 keeps below the thesis d/10):
        2D at uniform arc length along the single closed zero contour; 3D a farthest-point
        subset of the marching-cubes vertices (see the module docstring for the spacing
        definition); both projected onto phi = 0 by Newton steps along grad phi.
        """
        if not isinstance(ls, LevelSet):
            raise ValueError(f"ls: {type(ls).__name__}; allowed: an rve.levelset.LevelSet")
        eps = _positive("heaviside_eps_cells", heaviside_eps_cells)
        frac = _positive("max_node_spacing_fraction", max_node_spacing_fraction)
        if not isinstance(name, str):
            raise ValueError(f"name: {name!r}; allowed: a string")
        if not isinstance(smoothing_correction, (bool, np.bool_)):
            raise ValueError(f"smoothing_correction: {smoothing_correction!r}; allowed: True or "
                             "False")
        vol, cen, J = _mass_properties(ls, eps, bool(smoothing_correction))
        body = ls.translated(-cen)
        d = _equivalent_diameter(ls.dim, vol)
        spacing = frac * d if node_spacing is None else _positive("node_spacing", node_spacing)
        inertia = _inertia_from_second_moments(J)
        moments, axes = _principal(J, inertia)
        return cls._assemble(body, spacing, vol, inertia, moments, axes, "levelset", np.nan, name)

    @classmethod
    def _assemble(cls, body, spacing, vol, inertia, moments, axes, kind, disc_radius, name):
        if spacing < 0.05 * body.spacing:
            raise ValueError(f"node_spacing: {spacing!r}; allowed: >= 0.05 grid cells "
                             f"({0.05 * body.spacing:g})")
        nodes, weights = (_nodes_2d if body.dim == 2 else _nodes_3d)(body, spacing)
        radius = float(np.sqrt(np.max(np.einsum("ij,ij->i", nodes, nodes))))
        return cls(dim=body.dim, levelset=body, nodes=nodes, node_weights=weights, volume=vol,
                   inertia=inertia, principal_moments=moments, principal_axes=axes,
                   radius=radius, kind=kind, disc_radius=disc_radius, name=name)

    def with_dtype(self, dtype) -> "GrainTemplate":
        """A copy whose level set is stored as ``dtype`` (float32 halves memory)."""
        dt = np.dtype(dtype)
        if dt not in (np.dtype(np.float32), np.dtype(np.float64)):
            raise ValueError(f"dtype: {dtype!r}; allowed: numpy.float32 or numpy.float64")
        return dataclasses.replace(self, levelset=self.levelset.astype(dt))


def _round_template(dim, radius, spacing, cells_across, margin, node_spacing,
                    max_node_spacing_fraction, dtype, name):
    r = _positive("radius", radius)
    ls = (shapes.disc if dim == 2 else shapes.sphere)(r, spacing, cells_across, margin,
                                                       dtype=dtype)
    frac = _positive("max_node_spacing_fraction", max_node_spacing_fraction)
    s = frac * 2.0 * r if node_spacing is None else _positive("node_spacing", node_spacing)
    if dim == 2:
        vol = math.pi * r**2
        inertia = np.array([[0.5 * math.pi * r**4]])
        moments = np.full(2, 0.25 * math.pi * r**4)
        kind = "disc"
    else:
        vol = 4.0 / 3.0 * math.pi * r**3
        inertia = 0.4 * vol * r * r * np.eye(3)
        moments = np.full(3, 0.4 * vol * r * r)
        kind = "sphere"
    return GrainTemplate._assemble(ls, s, vol, inertia, moments, np.eye(dim), kind, r, name)


def disc_template(radius, spacing=None, cells_across=40, margin=3, *, node_spacing=None,
                  max_node_spacing_fraction=DEFAULT_NODE_SPACING_FRACTION, dtype=np.float64,
                  name="disc"):
    """Exact disc: level set |x| - r (:func:`rve.shapes.disc`), nodes as for any template,
    kind "disc" and the exact area pi r^2 and Izz = pi r^4 / 2."""
    return _round_template(2, radius, spacing, cells_across, margin, node_spacing,
                           max_node_spacing_fraction, dtype, name)


def sphere_template(radius, spacing=None, cells_across=40, margin=3, *, node_spacing=None,
                    max_node_spacing_fraction=DEFAULT_NODE_SPACING_FRACTION, dtype=np.float64,
                    name="sphere"):
    """Exact sphere: level set |x| - r, kind "sphere", volume 4/3 pi r^3, inertia 2/5 m r^2."""
    return _round_template(3, radius, spacing, cells_across, margin, node_spacing,
                           max_node_spacing_fraction, dtype, name)


# --------------------------------------------------------------------------------------------
# bank
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class TemplateBank:
    """Templates packed into flat arrays for the numba kernels (all read-only).

    dim, templates; per template t (n_t of them):
    phi_flat (sum of grid sizes,) float64, or float32 if every template is float32: each phi
    raveled in C order and concatenated; phi_offset (n_t,) int64 start in phi_flat;
    phi_shape (n_t, 3) int64 (2D: third = 1); phi_origin (n_t, 3) float64 body-frame grid
    origin (2D: third = 0); phi_spacing (n_t,); node_flat (total nodes, dim);
    node_weight_flat (total nodes,); node_offset, node_count (n_t,) int64; radius, volume
    (n_t,); inertia, inertia_inv (n_t, 3, 3) (2D: [0, 0] = Izz resp. 1/Izz, rest 0);
    is_disc (n_t,) bool (kind disc / sphere); disc_radius (n_t,) (nan if not a disc).
    """

    dim: int
    templates: tuple
    phi_flat: np.ndarray
    phi_offset: np.ndarray
    phi_shape: np.ndarray
    phi_origin: np.ndarray
    phi_spacing: np.ndarray
    node_flat: np.ndarray
    node_weight_flat: np.ndarray
    node_offset: np.ndarray
    node_count: np.ndarray
    radius: np.ndarray
    volume: np.ndarray
    inertia: np.ndarray
    inertia_inv: np.ndarray
    is_disc: np.ndarray
    disc_radius: np.ndarray

    @property
    def n_templates(self) -> int:
        return len(self.templates)

    def evaluate(self, t, points) -> tuple[np.ndarray, np.ndarray]:
        """phi and grad phi of template t at body-frame points (n, dim) through the bank
        kernels (same values as ``templates[t].levelset.evaluate``)."""
        if isinstance(t, bool) or not isinstance(t, numbers.Integral) or \
                not 0 <= t < self.n_templates:
            raise ValueError(f"t: {t!r}; allowed: an integer in [0, {self.n_templates})")
        pts = np.ascontiguousarray(points, dtype=np.float64).reshape(-1, self.dim)
        val = np.empty(len(pts))
        grad = np.empty((len(pts), self.dim))
        off = int(self.phi_offset[t])
        nx, ny, nz = (int(v) for v in self.phi_shape[t])
        o = self.phi_origin[t]
        g = float(self.phi_spacing[t])
        if self.dim == 2:
            _bank_eval2(self.phi_flat, off, nx, ny, o[0], o[1], g, pts, val, grad)
        else:
            _bank_eval3(self.phi_flat, off, nx, ny, nz, o[0], o[1], o[2], g, pts, val, grad)
        return val, grad


def pack_templates(templates) -> TemplateBank:
    """Pack grain templates (all of one dim) into a :class:`TemplateBank`."""
    temps = tuple(templates)
    if not temps:
        raise ValueError("templates: empty; allowed: at least one GrainTemplate")
    for i, t in enumerate(temps):
        if not isinstance(t, GrainTemplate):
            raise ValueError(f"templates[{i}]: {type(t).__name__}; allowed: GrainTemplate")
    dims = {t.dim for t in temps}
    if len(dims) != 1:
        raise ValueError(f"templates: mixed dims {sorted(dims)}; allowed: all 2D or all 3D")
    dim = dims.pop()
    n = len(temps)
    all32 = all(t.levelset.phi.dtype == np.float32 for t in temps)
    fdt = np.float32 if all32 else np.float64
    sizes = np.array([t.levelset.phi.size for t in temps], dtype=np.int64)
    phi_offset = np.concatenate([[0], np.cumsum(sizes)[:-1]]).astype(np.int64)
    phi_flat = np.concatenate([t.levelset.phi.ravel().astype(fdt) for t in temps])
    phi_shape = np.ones((n, 3), dtype=np.int64)
    phi_origin = np.zeros((n, 3))
    for i, t in enumerate(temps):
        phi_shape[i, :dim] = t.levelset.shape
        phi_origin[i, :dim] = t.levelset.origin
    counts = np.array([t.n_nodes for t in temps], dtype=np.int64)
    node_offset = np.concatenate([[0], np.cumsum(counts)[:-1]]).astype(np.int64)
    inertia = np.zeros((n, 3, 3))
    inertia_inv = np.zeros((n, 3, 3))
    for i, t in enumerate(temps):
        if dim == 2:
            inertia[i, 0, 0] = t.inertia[0, 0]
            inertia_inv[i, 0, 0] = 1.0 / t.inertia[0, 0]
        else:
            inertia[i] = t.inertia
            inertia_inv[i] = np.linalg.inv(t.inertia)
    arrays = dict(
        phi_flat=_readonly(phi_flat, fdt),
        phi_offset=_readonly(phi_offset, np.int64),
        phi_shape=_readonly(phi_shape, np.int64),
        phi_origin=_readonly(phi_origin),
        phi_spacing=_readonly([t.levelset.spacing for t in temps]),
        node_flat=_readonly(np.concatenate([t.nodes for t in temps])),
        node_weight_flat=_readonly(np.concatenate([t.node_weights for t in temps])),
        node_offset=_readonly(node_offset, np.int64),
        node_count=_readonly(counts, np.int64),
        radius=_readonly([t.radius for t in temps]),
        volume=_readonly([t.volume for t in temps]),
        inertia=_readonly(inertia),
        inertia_inv=_readonly(inertia_inv),
        is_disc=_readonly([t.kind in ("disc", "sphere") for t in temps], np.bool_),
        disc_radius=_readonly([t.disc_radius for t in temps]),
    )
    return TemplateBank(dim=dim, templates=temps, **arrays)
