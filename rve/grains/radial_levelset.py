"""A star-shaped surface given by its radius on a radial mesh, turned into a signed-distance level set.

The surface through the mesh points (linear or cubic between them in angle) is sampled densely;
the distance of each grid point is that to the nearest sample (point-to-plane near the surface),
its sign from the radial inside test. :func:`_reinitialize` applies the same construction to the
zero level set of an existing level set (after polishing).
"""

from __future__ import annotations

import numpy as np
from scipy import ndimage
from scipy.spatial import cKDTree

from ..geometry.grid import _grid_coords
from ..geometry.levelset import LevelSet
from ..geometry.nodes import separate_zero_surfaces
from .knobs import INTERPOLATIONS
from .radial_mesh import RadialMesh
from .surface import surface

__all__ = ["radial_levelset"]


def _padded_mesh_grid(mesh: RadialMesh, values: np.ndarray):
    g = mesh.to_grid(values)
    if mesh.dim == 2:
        p = 4
        return np.pad(g, p, mode="wrap"), p, 0
    n_rows = g.shape[0]
    p = min(3, n_rows - 1)
    half = mesh.n_azimuth // 2
    top = np.roll(g[p:0:-1], half, axis=1)
    bottom = np.roll(g[n_rows - 2 : n_rows - 2 - p : -1], half, axis=1)
    rows = np.concatenate([top, g, bottom], axis=0)
    q = 4
    return np.pad(rows, ((0, 0), (q, q)), mode="wrap"), p, q


class _RadialSurface:
    """R(direction) of a star-shaped surface from its values on a RadialMesh."""

    def __init__(self, mesh: RadialMesh, values: np.ndarray, interpolation: str):
        self.mesh = mesh
        self.order = 1 if interpolation == "linear" else 3
        self.grid, self.prow, self.pcol = _padded_mesh_grid(mesh, values)
        if self.order == 3:
            self.coef = ndimage.spline_filter(self.grid, order=3, mode="nearest")
        else:
            self.coef = self.grid

    def __call__(self, *angles) -> np.ndarray:
        m = self.mesh
        if m.dim == 2:
            (t,) = angles
            x = np.mod(t, 2 * np.pi) / (2 * np.pi / m.n_azimuth) + self.prow
            return ndimage.map_coordinates(self.coef, [x], order=self.order, mode="nearest", prefilter=False)
        ph, th = angles
        r = th / (np.pi / (m.n_polar + 1)) + self.prow
        c = np.mod(ph, 2 * np.pi) / (2 * np.pi / m.n_azimuth) + self.pcol
        return ndimage.map_coordinates(self.coef, [r, c], order=self.order, mode="nearest", prefilter=False)

    def at_points(self, x: np.ndarray) -> np.ndarray:
        """R along the directions of points x (n, dim)."""
        if self.mesh.dim == 2:
            return self(np.arctan2(x[:, 1], x[:, 0]))
        rr = np.maximum(np.linalg.norm(x, axis=1), 1e-300)
        th = np.arccos(np.clip(x[:, 2] / rr, -1.0, 1.0))
        ph = np.arctan2(x[:, 1], x[:, 0])
        return self(ph, th)

    def samples(self, spacing: float, rmax: float):
        """Dense surface points (n, dim), outward unit normals (n, dim)."""
        m = self.mesh
        if m.dim == 2:
            nt = int(np.ceil(2 * np.pi * rmax / spacing))
            t = 2 * np.pi * np.arange(nt) / nt
            r = self(t)
            d = np.column_stack([np.cos(t), np.sin(t)])
            x = r[:, None] * d
            tan = np.roll(x, -1, axis=0) - np.roll(x, 1, axis=0)
            nrm = np.column_stack([tan[:, 1], -tan[:, 0]])
        else:
            nth = int(np.ceil(np.pi * rmax / spacing))
            nph = int(np.ceil(2 * np.pi * rmax / spacing))
            th = (np.arange(nth) + 0.5) * np.pi / nth
            ph = 2 * np.pi * np.arange(nph) / nph
            pp, tt = np.meshgrid(ph, th)
            r = self(pp.ravel(), tt.ravel()).reshape(pp.shape)
            d = np.stack([np.sin(tt) * np.cos(pp), np.sin(tt) * np.sin(pp), np.cos(tt)], axis=-1)
            x = r[..., None] * d
            dph = np.roll(x, -1, axis=1) - np.roll(x, 1, axis=1)
            dth = np.gradient(x, axis=0)
            nrm = np.cross(dth, dph).reshape(-1, 3)
            x = x.reshape(-1, 3)
            d = d.reshape(-1, 3)
            # near the poles the Phi-tangent vanishes: fall back to the radial direction
            weak = np.linalg.norm(nrm, axis=1) < 1e-12 * rmax**2
            nrm[weak] = d[weak]
        nn = np.linalg.norm(nrm, axis=1, keepdims=True)
        nrm = nrm / np.maximum(nn, 1e-300)
        flip = np.sum(nrm * x, axis=1) < 0
        nrm[flip] = -nrm[flip]
        return x, nrm


def _plane_distance(x, pts, nrm, d, j, lateral):
    v = x - pts[j]
    dn = np.abs(np.einsum("ij,ij->i", v, nrm[j]))
    lat2 = np.maximum(d * d - dn * dn, 0.0)
    return np.where(lat2 <= lateral**2, dn, d)


def _sdf_from_samples(origin, shape, g, fine, coarse, sign, band: float = 1.5) -> np.ndarray:
    """Signed distance on a grid from surface samples.

    fine, coarse: (points, outward unit normals, sample spacing) of the surface, the fine one
    with spacing well below g, the coarse one about g. Within ``band`` cells of the surface:
    distance to the nearest fine sample, point-to-plane where that sample is within 1.5 sample
    spacings laterally (first-order exact near the surface); farther, the same with the coarse
    samples (never less than the band). The sign is given.
    """
    x = _grid_coords(origin, shape, g)
    pts, nrm, sp = fine
    d, j = cKDTree(pts).query(x, distance_upper_bound=band * g)
    near = np.isfinite(d)
    out = np.empty(len(x))
    out[near] = _plane_distance(x[near], pts, nrm, d[near], j[near], 1.5 * sp)
    far = np.flatnonzero(~near)
    if len(far):
        pc, nc, spc = coarse
        tree = cKDTree(pc)
        bound = 4.0 * band * g
        while len(far):  # growing bounds: KD queries are slow for points far from everything
            ub = bound if bound < 1e3 * band * g else np.inf
            dc, jc = tree.query(x[far], distance_upper_bound=ub)
            ok = np.isfinite(dc)
            sel = far[ok]
            out[sel] = np.maximum(_plane_distance(x[sel], pc, nc, dc[ok], jc[ok], 1.5 * spc), band * g)
            far = far[~ok]
            bound *= 4.0
    return (sign.reshape(-1) * out).reshape(shape)


def _extent_grid(pts, cells_across, margin):
    ext = pts.max(axis=0) - pts.min(axis=0)
    g = float(ext.min()) / cells_across
    lo = pts.min(axis=0) - margin * g
    hi = pts.max(axis=0) + margin * g
    shape = tuple(int(s) for s in np.ceil((hi - lo) / g).astype(int) + 1)
    return lo, shape, g


def radial_levelset(
    values, mesh: RadialMesh, *, cells_across: int = 24, interpolation: str = "linear", margin: int = 4
) -> LevelSet:
    """Signed-distance LevelSet of the star-shaped surface R(direction) given on ``mesh`` (centre
    at the origin, mesh frame = grid frame), on a grid of ``cells_across`` cells across its
    shortest extent (knob 1)."""
    if not isinstance(mesh, RadialMesh):
        raise ValueError(f"mesh: {mesh!r}; allowed: a RadialMesh")
    v = np.asarray(values, dtype=np.float64)
    if v.shape != (mesh.size,):
        raise ValueError(f"values: shape {v.shape}; allowed: ({mesh.size},) for mesh {mesh.name}")
    if not np.all(np.isfinite(v)) or np.any(v <= 0):
        raise ValueError("values: radii must be finite and > 0")
    if interpolation not in INTERPOLATIONS:
        raise ValueError(f"interpolation: {interpolation!r}; allowed: {INTERPOLATIONS}")
    if int(cells_across) != cells_across or cells_across < 6:
        raise ValueError(f"cells_across: {cells_across!r}; allowed: an integer >= 6")
    surf = _RadialSurface(mesh, v, interpolation)
    rmax = float(v.max()) * 1.1
    coarse, _ = surf.samples(rmax * 2 * np.pi / 720, rmax)
    lo, shape, g = _extent_grid(coarse, cells_across, margin)
    s = g / 3.0 if mesh.dim == 2 else 0.75 * g
    fine = (*surf.samples(s, rmax), s)
    coarse = (*surf.samples(g, rmax), g)
    x = _grid_coords(lo, shape, g)
    sign = np.where(np.linalg.norm(x, axis=1) < surf.at_points(x), -1.0, 1.0)
    phi = _sdf_from_samples(lo, shape, g, fine, coarse, sign)
    ls = LevelSet(phi, lo, g)
    if separate_zero_surfaces(ls) <= 1:
        return ls  # the level set the node extraction accepts, untouched
    # a spike thinner than the grid fell apart into separate pieces, which the node extraction
    # (rve.geometry.nodes) would refuse: keep one body and take the distance to what remains
    one = _one_body(sign.reshape(shape)).ravel()
    return _reinitialize(LevelSet(_sdf_from_samples(lo, shape, g, fine, coarse, one), lo, g))


def _one_body(sign: np.ndarray) -> np.ndarray:
    """The sign field of one grain: the largest face-connected inside region (sign < 0), with the
    outside regions that do not reach the grid border (cavities) filled. A star-shaped surface is
    one body, but its grid samples fall apart where a spike is thinner than a cell. Applied only
    to a level set with more than one zero surface (``radial_levelset``), so every grain that
    extracts as one body keeps its level set bit for bit."""
    inside = sign < 0
    lab, n = ndimage.label(inside)
    if n > 1:
        sizes = np.bincount(lab.ravel())[1:]
        inside = lab == 1 + int(np.argmax(sizes))
    inside = ndimage.binary_fill_holes(inside)
    return np.where(inside, -1.0, 1.0)


def _reinitialize(ls: LevelSet) -> LevelSet:
    """Signed distance to the zero level set of ls on the same grid (sign kept)."""
    surf = surface(ls)
    g = ls.spacing
    s = g / 3.0 if ls.dim == 2 else 0.75 * g

    def with_normals(p, sp):
        _, grad = ls.evaluate(p)
        return p, grad / np.maximum(np.linalg.norm(grad, axis=1, keepdims=True), 1e-300), sp

    fine = with_normals(surf.dense_points(s), s)
    coarse = with_normals(surf.vertices, g)
    phi = _sdf_from_samples(
        ls.origin, ls.shape, g, fine, coarse, np.sign(np.asarray(ls.phi, dtype=np.float64))
    )
    return LevelSet(phi, ls.origin, g)
