"""Grain morphology from a level set: sphericity, roundness, regularity and the rest.

Thesis Chapter 3 (Eq. 3.1-3.2) and the "morphological DNA" of Chapter 4, measured on a
:class:`rve.levelset.LevelSet` (phi < 0 inside), in 2D and 3D.

Definitions (all lengths in the level set's units)
---------------------------------------------------
* **Surface.** The zero level set, extracted with sub-cell accuracy: marching squares
  (``skimage.measure.find_contours``) in 2D, marching cubes in 3D. The grid is padded by one
  positive cell first, so a grain that touches the grid edge is still closed.
* **Volume, surface area** (area and perimeter in 2D): of that closed polygon / triangle mesh
  (shoelace / divergence theorem), which is second-order accurate in the grid spacing.
  ``volume_surface_ratio = V / A``; ``equivalent_diameter`` is the diameter of the disc (2D) or
  sphere (3D) of the same area / volume.
* **Principal axes**: eigenvectors of the second moment of the enclosed region about its
  centroid (the principal axes of inertia), ordered by the extent of the grain along them,
  longest first. Each axis is oriented so the third
  moment of the region along it is positive; no handedness is imposed, so the frame may be a
  reflection (mirror images are morphologically equivalent). **Principal dimensions**: extent
  of the surface along each axis (max minus min of the projections), descending, L >= I >= S.
  **Aspect ratio** (thesis Sec. 4.2, "min.-prin.-dir./max.-prin.-dir."): S / L.
* **Sphericity** (Eq. 3.1): ``S = r_in,max / r_cir,min``. The largest inscribed radius is the
  maximum of -phi, located on the grid and then refined off the grid by maximising the distance
  to the extracted surface (Nelder-Mead); the smallest circumscribed radius is the minimal
  enclosing circle/sphere of the surface vertices (Welzl's randomised incremental algorithm on
  the convex-hull vertices, exact up to round-off).
* **Roundness** following Cho, Dodds & Santamarina (2006):
  ``R = mean_i(r_i) / r_in,max``, the mean radius of curvature of the corners over the largest
  inscribed radius. The thesis prints Eq. 3.2 with ``r_cir,min`` in the denominator; we follow
  Cho et al. (the definition the thesis says it uses, and the one whose disc value is 1 and whose
  values match the Krumbein chart).
  Corner detection works at a scale tied to the grain size, so that pixelation and
  segmentation noise (a rasterized disc's staircase has flats about sqrt(8 r g) long, whose
  curvature grows with the resolution) are not read as corners: the surface is smoothed by a
  Gaussian of width ``sigma = smoothing * r_in`` (knob ``smoothing``, default 0.15; in 2D never
  below one grid spacing g). Corners sharper than about sigma are not resolved: on exact 2D level
  sets a corner of radius r reads about sqrt(r^2 + sigma^2), in 3D more (docs/morphology.md,
  ``benchmarks/bench_morphology_noise.py``); ``smoothing=0`` (2D: sigma = g; 3D: none) suits
  exact, noise-free level sets.
  2D: the zero contour is resampled at uniform arc length (``n_points`` points, default spacing
  g/2), smoothed along its length by a periodic Gaussian of width sigma, and its curvature kappa
  taken by central differences (times exp(-sigma^2 kappa^2 / 2), which undoes the shrinkage of a
  circle by the Gaussian). Candidate corners are the maximal stretches with
  ``kappa r_in > 1 + tolerance`` (default 0); one is kept if it turns the boundary by more than
  the inscribed circle would over the same arc by at least ``min_excess`` (default 0.05 rad:
  ``int (kappa - 1/r_in) ds``; a rounded corner of radius r turning by theta gives
  theta (1 - r/r_in), a noise bump on a round grain far less). A circle is fitted (algebraic Kasa
  fit refined by geometric Gauss-Newton) to the *unsmoothed* points of each kept stretch, and the
  stretch is a corner when its fitted radius ``r_i < r_in``.
  3D analogue (the thesis' "Laplacian" curvature of Sec. 4.2/4.4, made principal): at every
  surface vertex the largest principal curvature kappa_max is the largest eigenvalue of the
  tangentially projected Hessian of phi divided by |grad phi| (central differences on the grid
  after a Gaussian of width sigma, the grid extended by odd reflection; trilinear interpolation
  to the vertex). Corner points are vertices with ``kappa_max r_in > 1 + tolerance`` (default
  0.1: on a voxelized sphere kappa_max, the larger of two noisy curvatures, sits above 1/r_in),
  grouped into corner patches by mesh connectivity; a patch is kept if
  ``int (kappa_max - 1/r_in) dA / r_in >= min_excess`` (default 0.5). The corners' radius is the
  area-weighted *median* of ``1/kappa_max`` over the kept corner surface (one global statistic:
  per-patch averages proved fragile, as patches merge and split with the grid, while the median
  over the corner surface tracks the true radius of rounded polytopes; the thesis averaged over
  corner points, Sec. 4.4). A rounded edge (cylinder of radius r) and a rounded vertex (sphere of
  radius r) both give r.
  A grain without corners (disc, sphere) has roundness 1; roundness is capped at 1.
  Resolution: see docs/morphology.md, "Morphology on images", for the accuracy on rasterized
  and noisy grains at several resolutions.
* **Regularity** (Cho et al.; thesis Sec. 3.4): ``rho = (S + R) / 2``.
* **Radius field** (thesis Sec. 4.2): the distance from the centroid to the surface along the
  directions of a :class:`RadialMesh` given in the principal frame (outermost crossing along
  each ray). 3D: ``16 x (8 + poles)`` by default, the longest axis at (Phi=0, Theta=pi/2) and the
  shortest at the poles; 2D: a polar field R(theta) on N equally spaced angles.

Kernels first (numba, arrays only), public validated functions after them.
"""

from __future__ import annotations

import weakref
from dataclasses import dataclass, field, fields

import numba as nb
import numpy as np
from scipy import ndimage, optimize
from scipy.spatial import ConvexHull, cKDTree

from rve.levelset import LevelSet

__all__ = [
    "RadialMesh",
    "Surface",
    "Corners",
    "Descriptors",
    "surface",
    "clear_cache",
    "volume",
    "surface_area",
    "volume_surface_ratio",
    "equivalent_diameter",
    "centroid",
    "principal_frame",
    "principal_dimensions",
    "aspect_ratio",
    "inscribed_radius",
    "circumscribed_radius",
    "min_enclosing_ball",
    "sphericity",
    "CornerSettings",
    "SMOOTHING_DEFAULT",
    "corners",
    "roundness",
    "regularity",
    "radius_field",
    "describe",
    "describe_many",
    "descriptor_table",
]


# ----------------------------------------------------------------------------------------------
# kernels: minimal enclosing circle / sphere (Welzl, randomised incremental form)
# ----------------------------------------------------------------------------------------------


@nb.njit(cache=True)
def _ball2(a, b):
    c = 0.5 * (a + b)
    return c, 0.5 * np.sqrt(np.sum((a - b) ** 2))


@nb.njit(cache=True)
def _ball3(a, b, c):
    """Smallest ball with a, b, c on its boundary: their circumcircle (in their plane)."""
    d = a.shape[0]
    u = b - a
    v = c - a
    if d == 2:
        den = 2.0 * (u[0] * v[1] - u[1] * v[0])
        uu = u[0] * u[0] + u[1] * u[1]
        vv = v[0] * v[0] + v[1] * v[1]
        scale = max(uu, vv)
        if abs(den) <= 1e-14 * scale:
            # collinear: the diameter ball of the farthest pair
            c1, r1 = _ball2(a, b)
            c2, r2 = _ball2(a, c)
            c3, r3 = _ball2(b, c)
            if r1 >= r2 and r1 >= r3:
                return c1, r1
            if r2 >= r3:
                return c2, r2
            return c3, r3
        cen = np.empty(2)
        cen[0] = a[0] + (v[1] * uu - u[1] * vv) / den
        cen[1] = a[1] + (u[0] * vv - v[0] * uu) / den
        return cen, np.sqrt(np.sum((cen - a) ** 2))
    w = np.empty(3)
    w[0] = u[1] * v[2] - u[2] * v[1]
    w[1] = u[2] * v[0] - u[0] * v[2]
    w[2] = u[0] * v[1] - u[1] * v[0]
    ww = np.sum(w * w)
    uu = np.sum(u * u)
    vv = np.sum(v * v)
    if ww <= 1e-28 * max(uu, vv) ** 2:
        c1, r1 = _ball2(a, b)
        c2, r2 = _ball2(a, c)
        c3, r3 = _ball2(b, c)
        if r1 >= r2 and r1 >= r3:
            return c1, r1
        if r2 >= r3:
            return c2, r2
        return c3, r3
    vxw = np.empty(3)
    vxw[0] = v[1] * w[2] - v[2] * w[1]
    vxw[1] = v[2] * w[0] - v[0] * w[2]
    vxw[2] = v[0] * w[1] - v[1] * w[0]
    wxu = np.empty(3)
    wxu[0] = w[1] * u[2] - w[2] * u[1]
    wxu[1] = w[2] * u[0] - w[0] * u[2]
    wxu[2] = w[0] * u[1] - w[1] * u[0]
    cen = a + (uu * vxw + vv * wxu) / (2.0 * ww)
    return cen, np.sqrt(np.sum((cen - a) ** 2))


@nb.njit(cache=True)
def _ball4(a, b, c, e):
    """Circumsphere of a tetrahedron (3D); falls back to the largest face circle if flat."""
    m = np.empty((3, 3))
    rhs = np.empty(3)
    pts = (b, c, e)
    aa = np.sum(a * a)
    for r in range(3):
        p = pts[r]
        for k in range(3):
            m[r, k] = 2.0 * (p[k] - a[k])
        rhs[r] = np.sum(p * p) - aa
    det = np.linalg.det(m)
    scale = max(np.sum((b - a) ** 2), np.sum((c - a) ** 2), np.sum((e - a) ** 2))
    if abs(det) <= 1e-12 * scale**1.5:
        best_c, best_r = _ball3(a, b, c)
        for trip in range(3):
            if trip == 0:
                cc, rr = _ball3(a, b, e)
            elif trip == 1:
                cc, rr = _ball3(a, c, e)
            else:
                cc, rr = _ball3(b, c, e)
            if rr > best_r:
                best_c, best_r = cc, rr
        return best_c, best_r
    cen = np.linalg.solve(m, rhs)
    return cen, np.sqrt(np.sum((cen - a) ** 2))


@nb.njit(cache=True)
def _outside(p, c, r, tol):
    return np.sqrt(np.sum((p - c) ** 2)) > r + tol


@nb.njit(cache=True)
def _min_ball(pts, tol):
    """Minimal enclosing ball of pts (n, d), d = 2 or 3; pts must be randomly shuffled.

    Welzl (1991) in its randomised incremental (loop) form; expected O(n).
    """
    n, d = pts.shape
    c = pts[0].copy()
    r = 0.0
    for i in range(1, n):
        if _outside(pts[i], c, r, tol):
            c = pts[i].copy()
            r = 0.0
            for j in range(i):
                if _outside(pts[j], c, r, tol):
                    c, r = _ball2(pts[i], pts[j])
                    for k in range(j):
                        if _outside(pts[k], c, r, tol):
                            c, r = _ball3(pts[i], pts[j], pts[k])
                            if d == 3:
                                for m in range(k):
                                    if _outside(pts[m], c, r, tol):
                                        c, r = _ball4(pts[i], pts[j], pts[k], pts[m])
    return c, r


# ----------------------------------------------------------------------------------------------
# radial meshes
# ----------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class RadialMesh:
    """Directions on which a radius field R is sampled, in a grain's principal frame.

    2D (``dim=2``, ``n_polar=0``): ``n_azimuth`` angles ``theta_k = 2 pi k / n_azimuth``; the
    longest principal axis is theta = 0.
    3D: the thesis' ``n_azimuth x (n_polar + poles)`` mesh (Fig. 4.6-4.7, default 16 x (8 + poles)):
    azimuths ``Phi_i = 2 pi i / n_azimuth``, polar angles ``Theta_j = pi j / (n_polar + 1)``
    for j = 1..n_polar, plus the two poles Theta = 0 and pi. Directions
    ``(sin Theta cos Phi, sin Theta sin Phi, cos Theta)``: longest axis at (Phi=0, Theta=pi/2),
    shortest along the poles. Order of :meth:`directions`: pole Theta=0, then the rings
    j = 1..n_polar (each ``n_azimuth`` long, increasing Phi), then the pole Theta=pi.
    """

    dim: int
    n_azimuth: int
    n_polar: int = 0

    def __post_init__(self):
        if self.dim not in (2, 3):
            raise ValueError(f"RadialMesh.dim: {self.dim!r}; allowed: 2 or 3")
        if int(self.n_azimuth) != self.n_azimuth or self.n_azimuth < 4:
            raise ValueError(f"RadialMesh.n_azimuth: {self.n_azimuth!r}; allowed: an integer >= 4")
        if self.dim == 2 and self.n_polar != 0:
            raise ValueError(f"RadialMesh.n_polar: {self.n_polar!r}; allowed: 0 in 2D")
        if self.dim == 3:
            if int(self.n_polar) != self.n_polar or self.n_polar < 1:
                raise ValueError(f"RadialMesh.n_polar: {self.n_polar!r}; allowed: an integer >= 1 in 3D")
            if self.n_azimuth % 2:
                raise ValueError(
                    f"RadialMesh.n_azimuth: {self.n_azimuth!r}; allowed: an even integer in 3D "
                    "(the interpolation across the poles pairs Phi with Phi + pi)"
                )

    @classmethod
    def thesis(cls) -> "RadialMesh":
        """The thesis' 3D mesh, 16 x (8 + poles) (Fig. 4.6)."""
        return cls(3, 16, 8)

    @classmethod
    def default(cls, dim: int) -> "RadialMesh":
        """16 x (8 + poles) in 3D, 64 angles in 2D."""
        return cls.thesis() if dim == 3 else cls(2, 64, 0)

    @property
    def name(self) -> str:
        if self.dim == 2:
            return f"polar-{self.n_azimuth}"
        return f"sphere-{self.n_azimuth}x({self.n_polar}+poles)"

    @property
    def size(self) -> int:
        return self.n_azimuth if self.dim == 2 else self.n_azimuth * self.n_polar + 2

    @property
    def azimuths(self) -> np.ndarray:
        return 2.0 * np.pi * np.arange(self.n_azimuth) / self.n_azimuth

    @property
    def polar_angles(self) -> np.ndarray:
        """All polar rows including the poles: Theta_j = pi j / (n_polar + 1), j = 0..n_polar+1."""
        return np.pi * np.arange(self.n_polar + 2) / (self.n_polar + 1)

    def angles(self) -> np.ndarray:
        """(size,) theta in 2D; (size, 2) columns (Phi, Theta) in 3D, in :meth:`directions` order."""
        if self.dim == 2:
            return self.azimuths
        th = self.polar_angles
        ph, tt = np.meshgrid(self.azimuths, th[1:-1])
        out = np.concatenate([[[0.0, 0.0]], np.column_stack([ph.ravel(), tt.ravel()]), [[0.0, np.pi]]])
        return out

    def directions(self) -> np.ndarray:
        """(size, dim) unit vectors in the principal frame."""
        if self.dim == 2:
            t = self.azimuths
            return np.column_stack([np.cos(t), np.sin(t)])
        a = self.angles()
        ph, th = a[:, 0], a[:, 1]
        return np.column_stack([np.sin(th) * np.cos(ph), np.sin(th) * np.sin(ph), np.cos(th)])

    def to_grid(self, values) -> np.ndarray:
        """A field on the mesh as a (n_polar + 2, n_azimuth) array (pole rows repeated); 2D: as is."""
        v = np.asarray(values, dtype=np.float64)
        if v.shape[-1] != self.size:
            raise ValueError(f"values: last axis {v.shape[-1]}; allowed: mesh size {self.size}")
        if self.dim == 2:
            return v
        lead = v.shape[:-1]
        rings = v[..., 1:-1].reshape(*lead, self.n_polar, self.n_azimuth)
        north = np.repeat(v[..., :1, None], self.n_azimuth, axis=-1)
        south = np.repeat(v[..., -1:, None], self.n_azimuth, axis=-1)
        return np.concatenate([north, rings, south], axis=-2)


# ----------------------------------------------------------------------------------------------
# surface extraction (cached per LevelSet object)
# ----------------------------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class Surface:
    """The zero level set of a LevelSet as a closed polygon set (2D) or triangle mesh (3D).

    vertices: (n, dim) physical coordinates.
    faces:    (m, 2) segments (2D) / (m, 3) triangles (3D), oriented with the grain on the left
              (2D, counterclockwise outer loops) / outward normals (3D).
    loops:    2D only: list of index arrays, one closed loop each (vertex order).
    """

    dim: int
    vertices: np.ndarray
    faces: np.ndarray
    loops: tuple = ()

    def face_measures(self) -> np.ndarray:
        """Segment lengths (2D) or triangle areas (3D)."""
        v = self.vertices[self.faces]
        if self.dim == 2:
            return np.linalg.norm(v[:, 1] - v[:, 0], axis=1)
        return 0.5 * np.linalg.norm(np.cross(v[:, 1] - v[:, 0], v[:, 2] - v[:, 0]), axis=1)

    def dense_points(self, max_spacing: float) -> np.ndarray:
        """Surface points no farther apart than about ``max_spacing`` (vertices + subdivisions;
        points on shared edges appear more than once)."""
        v = self.vertices[self.faces]
        if self.dim == 2:
            lengths = np.linalg.norm(v[:, 1] - v[:, 0], axis=1)
            k = int(max(1, np.ceil(lengths.max() / max_spacing))) if len(lengths) else 1
            t = np.arange(k)[None, :, None] / k
            pts = v[:, :1] + t * (v[:, 1:2] - v[:, :1])
            return pts.reshape(-1, 2)
        e = np.max(np.linalg.norm(v - np.roll(v, 1, axis=1), axis=2)) if len(v) else 0.0
        k = int(max(1, np.ceil(e / max_spacing)))
        bary = [(i / k, j / k) for i in range(k + 1) for j in range(k + 1 - i)]
        b = np.array(bary)
        w = np.column_stack([1.0 - b[:, 0] - b[:, 1], b[:, 0], b[:, 1]])
        return np.einsum("bk,fkd->fbd", w, v).reshape(-1, 3)


_SURFACE_CACHE: "weakref.WeakKeyDictionary[LevelSet, Surface]" = weakref.WeakKeyDictionary()


def _padded(ls: LevelSet) -> np.ndarray:
    phi = np.asarray(ls.phi, dtype=np.float64)
    pad = max(float(phi.max()), ls.spacing)
    return np.pad(phi, 1, mode="constant", constant_values=pad)


def _check_levelset(ls, name="levelset") -> LevelSet:
    if not isinstance(ls, LevelSet):
        raise ValueError(f"{name}: {type(ls).__name__}; allowed: an rve.levelset.LevelSet")
    if not np.any(ls.phi < 0):
        raise ValueError(f"{name}: phi has no negative value (no grain inside the grid)")
    return ls


def _extract_2d(ls: LevelSet) -> Surface:
    from skimage import measure

    g = ls.spacing
    pp = _padded(ls)
    raw = measure.find_contours(pp, 0.0)
    loops_pts = []
    for c in raw:
        if len(c) < 4:
            continue
        if np.allclose(c[0], c[-1]):
            c = c[:-1]
        pts = ls.origin + g * (c - 1.0)
        loops_pts.append(pts)
    if not loops_pts:
        raise ValueError("levelset: no closed zero contour found")
    verts, faces, loops = [], [], []
    off = 0
    for pts in loops_pts:
        nxt = np.roll(pts, -1, axis=0)
        mid = 0.5 * (pts + nxt)
        d = nxt - pts
        nrm = np.column_stack([d[:, 1], -d[:, 0]])  # right-hand normal: outward if CCW
        nrm /= np.maximum(np.linalg.norm(nrm, axis=1, keepdims=True), 1e-300)
        fo, _ = ls.evaluate(mid + 0.25 * g * nrm)
        fi, _ = ls.evaluate(mid - 0.25 * g * nrm)
        ok = (fo < 1e29) & (fi < 1e29)
        if np.sum((fo - fi)[ok]) < 0:
            pts = pts[::-1].copy()
        n = len(pts)
        idx = np.arange(n) + off
        verts.append(pts)
        faces.append(np.column_stack([idx, np.roll(idx, -1)]))
        loops.append(idx)
        off += n
    return Surface(2, np.concatenate(verts), np.concatenate(faces), tuple(loops))


def _extract_3d(ls: LevelSet, step_size: int = 1) -> Surface:
    from skimage import measure

    g = ls.spacing
    pp = _padded(ls)
    verts, faces, _, _ = measure.marching_cubes(pp, 0.0, step_size=step_size, allow_degenerate=False)
    verts = ls.origin + g * (verts - 1.0)
    v = verts[faces]
    vol = np.sum(np.einsum("ij,ij->i", v[:, 0], np.cross(v[:, 1], v[:, 2]))) / 6.0
    if vol < 0:
        faces = faces[:, [0, 2, 1]]
    return Surface(3, np.ascontiguousarray(verts), np.ascontiguousarray(faces))


def clear_cache(levelset: LevelSet | None = None) -> None:
    """Forget the cached surface of one level set (or of all): the cache holds one
    :class:`Surface` per live LevelSet object, which adds up over thousands of 3D grains."""
    if levelset is None:
        _SURFACE_CACHE.clear()
    else:
        _SURFACE_CACHE.pop(levelset, None)


def surface(levelset: LevelSet) -> Surface:
    """The extracted zero level set (cached per LevelSet object)."""
    ls = _check_levelset(levelset)
    s = _SURFACE_CACHE.get(ls)
    if s is None:
        s = _extract_2d(ls) if ls.dim == 2 else _extract_3d(ls)
        _SURFACE_CACHE[ls] = s
    return s


# ----------------------------------------------------------------------------------------------
# mass-like properties of the enclosed region
# ----------------------------------------------------------------------------------------------


def _moments(surf: Surface):
    """Volume, centroid, and second central moment tensor of the enclosed region."""
    v = surf.vertices[surf.faces]
    if surf.dim == 2:
        p, q = v[:, 0], v[:, 1]
        cr = p[:, 0] * q[:, 1] - q[:, 0] * p[:, 1]
        a = 0.5 * np.sum(cr)
        cx = np.sum((p[:, 0] + q[:, 0]) * cr) / (6.0 * a)
        cy = np.sum((p[:, 1] + q[:, 1]) * cr) / (6.0 * a)
        ixx = np.sum((p[:, 0] ** 2 + p[:, 0] * q[:, 0] + q[:, 0] ** 2) * cr) / 12.0
        iyy = np.sum((p[:, 1] ** 2 + p[:, 1] * q[:, 1] + q[:, 1] ** 2) * cr) / 12.0
        ixy = np.sum((p[:, 0] * q[:, 1] + 2 * p[:, 0] * p[:, 1] + 2 * q[:, 0] * q[:, 1] + q[:, 0] * p[:, 1]) * cr) / 24.0
        c = np.array([cx, cy])
        m2 = np.array([[ixx, ixy], [ixy, iyy]]) - a * np.outer(c, c)
        return a, c, m2
    a, b, cc = v[:, 0], v[:, 1], v[:, 2]
    vol6 = np.einsum("ij,ij->i", a, np.cross(b, cc))
    vt = vol6 / 6.0
    vol = np.sum(vt)
    s = a + b + cc
    c = np.sum(vt[:, None] * s, axis=0) / (4.0 * vol)
    # int x x^T over tetra (0, a, b, c) = V/20 (a a^T + b b^T + c c^T + s s^T)
    m = np.einsum("i,ij,ik->jk", vt, a, a) + np.einsum("i,ij,ik->jk", vt, b, b)
    m += np.einsum("i,ij,ik->jk", vt, cc, cc) + np.einsum("i,ij,ik->jk", vt, s, s)
    m /= 20.0
    m2 = m - vol * np.outer(c, c)
    return vol, c, m2


def volume(levelset: LevelSet) -> float:
    """Area (2D) or volume (3D) enclosed by the zero level set."""
    return float(_moments(surface(levelset))[0])


def surface_area(levelset: LevelSet) -> float:
    """Perimeter (2D) or surface area (3D) of the zero level set."""
    return float(np.sum(surface(levelset).face_measures()))


def volume_surface_ratio(levelset: LevelSet) -> float:
    """V / A (2D: area / perimeter); the control quantity of thesis Fig. 4.5 and 4.12."""
    return volume(levelset) / surface_area(levelset)


def _eq_diameter(vol: float, dim: int) -> float:
    return float(2.0 * np.sqrt(vol / np.pi) if dim == 2 else (6.0 * vol / np.pi) ** (1.0 / 3.0))


def equivalent_diameter(levelset: LevelSet) -> float:
    """Diameter of the disc (2D) / sphere (3D) with the same area / volume."""
    return _eq_diameter(volume(levelset), levelset.dim)


def centroid(levelset: LevelSet) -> np.ndarray:
    """Centroid of the enclosed region."""
    return _moments(surface(levelset))[1]


def _frame(ls: LevelSet, surf: Surface):
    vol, c, m2 = _moments(surf)
    w, vec = np.linalg.eigh(m2)
    order = np.argsort(w)[::-1]
    axes = vec[:, order]
    # orientation: third moment of the region along each axis positive (smoothed Heaviside)
    g = ls.spacing
    pts = np.stack(np.meshgrid(*ls.grid_points(), indexing="ij"), axis=-1).reshape(-1, ls.dim)
    h = np.clip(0.5 - np.asarray(ls.phi, dtype=np.float64).ravel() / (2.0 * g), 0.0, 1.0)
    sel = h > 0
    proj = (pts[sel] - c) @ axes
    m3 = np.sum(h[sel, None] * proj**3, axis=0)
    scale = np.sum(h[sel]) * (np.sqrt(np.maximum(w[order], 0.0) / vol) ** 3 + 1e-300)
    for a in range(ls.dim):
        if m3[a] < -1e-9 * scale[a]:
            axes[:, a] = -axes[:, a]
    proj_s = (surf.vertices - c) @ axes
    dims = proj_s.max(axis=0) - proj_s.min(axis=0)
    order = np.argsort(-dims, kind="stable")  # longest extent first (the thesis' L, I, S)
    return vol, c, np.ascontiguousarray(axes[:, order]), dims[order]


def principal_frame(levelset: LevelSet) -> tuple[np.ndarray, np.ndarray]:
    """(centroid (dim,), axes (dim, dim)) with the principal axes as columns, longest first."""
    ls = _check_levelset(levelset)
    _, c, axes, _ = _frame(ls, surface(ls))
    return c, axes


def principal_dimensions(levelset: LevelSet) -> np.ndarray:
    """Extents (L, I, S) (3D) or (L, S) (2D) of the surface along the principal axes."""
    ls = _check_levelset(levelset)
    return _frame(ls, surface(ls))[3]


def aspect_ratio(levelset: LevelSet) -> float:
    """Shortest over longest principal dimension, S / L (thesis Sec. 4.2)."""
    d = principal_dimensions(levelset)
    return float(d[-1] / d[0])


# ----------------------------------------------------------------------------------------------
# inscribed / circumscribed radii and sphericity (Eq. 3.1)
# ----------------------------------------------------------------------------------------------


def min_enclosing_ball(points) -> tuple[np.ndarray, float]:
    """Exact minimal enclosing circle (2D) / sphere (3D) of points (n, dim): (center, radius)."""
    p = np.asarray(points, dtype=np.float64)
    if p.ndim != 2 or p.shape[1] not in (2, 3) or len(p) < 1:
        raise ValueError(f"points: shape {p.shape}; allowed: (n >= 1, 2 or 3)")
    if not np.all(np.isfinite(p)):
        raise ValueError("points: contains NaN or inf; allowed: finite values")
    if len(p) > p.shape[1] + 1:
        try:
            p = p[ConvexHull(p).vertices]
        except Exception:  # degenerate (flat) point sets: use them all
            pass
    rng = np.random.default_rng(12345)  # fixed: the result is exact, the order only sets the cost
    p = np.ascontiguousarray(p[rng.permutation(len(p))])
    scale = float(np.max(np.abs(p - p.mean(axis=0)))) + 1e-300
    c, r = _min_ball(p, 1e-12 * scale)
    return np.asarray(c), float(r)


def _inscribed(ls: LevelSet, surf: Surface):
    g = ls.spacing
    tree = cKDTree(surf.vertices)
    phi = np.asarray(ls.phi)
    k = int(np.argmin(phi))
    x0 = ls.origin + g * np.array(np.unravel_index(k, phi.shape), dtype=np.float64)

    def f(x):
        v, _ = ls.evaluate(x)
        d = tree.query(x)[0]
        return -d if v[0] < 0 else d

    simplex = np.vstack([x0, x0 + 0.5 * g * np.eye(ls.dim)])
    res = optimize.minimize(
        f, x0, method="Nelder-Mead",
        options=dict(initial_simplex=simplex, xatol=1e-4 * g, fatol=1e-6 * g, maxiter=400),
    )
    r0 = -f(x0)
    if -res.fun >= r0:
        return np.asarray(res.x), float(-res.fun)
    return x0, float(r0)


def inscribed_radius(levelset: LevelSet) -> float:
    """Largest inscribed radius r_in,max: the maximum of -phi, refined off the grid."""
    ls = _check_levelset(levelset)
    return _inscribed(ls, surface(ls))[1]


def circumscribed_radius(levelset: LevelSet) -> float:
    """Smallest circumscribed radius r_cir,min: minimal enclosing ball of the surface."""
    return min_enclosing_ball(surface(levelset).vertices)[1]


def sphericity(levelset: LevelSet) -> float:
    """Eq. 3.1: S = r_in,max / r_cir,min."""
    return inscribed_radius(levelset) / circumscribed_radius(levelset)


# ----------------------------------------------------------------------------------------------
# corners and roundness (Cho et al. 2006; thesis Eq. 3.2 with r_in, see module docstring)
# ----------------------------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class Corners:
    """Detected corners.

    2D: one entry per corner: radii (k,) fitted radius, weights (k,) ones, points (k, 2) the
    point of largest curvature of each.
    3D: one entry per corner *vertex*: radii (k,) 1/kappa_max, weights (k,) vertex areas,
    points (k, 3); ``n_patches`` connected corner patches (of >= 3 vertices) hold them.
    r_in: the largest inscribed radius used as the threshold.
    min_radius: the smallest local radius of curvature measured on the (smoothed) surface,
    1 / max kappa (3D: 1 / max kappa_max), inf where no point is convex; a grain without corners
    has min_radius >= r_in (up to ``tolerance``), the disc and the sphere exactly r_in.
    """

    radii: np.ndarray
    weights: np.ndarray
    points: np.ndarray
    r_in: float
    n_patches: int
    min_radius: float = float("inf")

    @property
    def count(self) -> int:
        """Number of corners (2D) / corner patches (3D)."""
        return int(self.n_patches)

    def radius(self) -> float:
        """The corners' representative radius: mean (2D, Cho et al.) / area-weighted median over
        the corner surface (3D); nan without corners."""
        if len(self.radii) == 0:
            return float("nan")
        if self.points.shape[1] == 2:
            return float(np.mean(self.radii))
        o = np.argsort(self.radii)
        cw = np.cumsum(self.weights[o])
        return float(self.radii[o][int(np.searchsorted(cw, 0.5 * cw[-1]))])


SMOOTHING_DEFAULT = 0.15
"""Default ``smoothing``: the Gaussian width of the corner detection, as a fraction of r_in."""
TOLERANCE_DEFAULT = {2: 0.0, 3: 0.1}
"""Default ``tolerance`` by dimension: corner points need ``kappa r_in > 1 + tolerance``."""
MIN_EXCESS_DEFAULT = {2: 0.05, 3: 0.5}
"""Default ``min_excess`` by dimension: the least excess curvature of a kept corner (see
:func:`corners`)."""


@dataclass(frozen=True)
class CornerSettings:
    """The numerical settings of the corner detection (see :func:`corners`), validated.

    smoothing:  Gaussian width as a fraction of the grain's r_in (2D: never below one grid spacing).
    tolerance:  corner points need ``kappa r_in > 1 + tolerance``.
    min_excess: the least excess curvature of a kept corner (2D: radians; 3D: area integral
                over r_in, see :func:`corners`).
    n_points:   surface points used (None: contour spacing g/2 in 2D, all vertices in 3D).
    """

    dim: int
    smoothing: float = SMOOTHING_DEFAULT
    tolerance: float | None = None
    min_excess: float | None = None
    n_points: int | None = None

    def __post_init__(self):
        for name in ("smoothing", "tolerance", "min_excess"):
            v = getattr(self, name)
            if v is None and name != "smoothing":
                v = (TOLERANCE_DEFAULT if name == "tolerance" else MIN_EXCESS_DEFAULT)[self.dim]
            if isinstance(v, bool) or not isinstance(v, (int, float, np.floating, np.integer)) \
                    or not (np.isfinite(v) and v >= 0):
                raise ValueError(f"{name}: {v!r}; allowed: a finite value >= 0")
            object.__setattr__(self, name, float(v))
        n = self.n_points
        if n is not None and (isinstance(n, bool) or int(n) != n or n < 16):
            raise ValueError(f"n_points: {n!r}; allowed: None or an integer >= 16")
        object.__setattr__(self, "n_points", None if n is None else int(n))

    def sigma(self, r_in: float, spacing: float) -> float:
        """The Gaussian width in length units: ``smoothing * r_in``; in 2D at least one grid
        spacing (the contour's curvature is taken by differences at g/2, which the marching-squares
        kinks would otherwise dominate)."""
        return max(self.smoothing * r_in, spacing) if self.dim == 2 else self.smoothing * r_in


def _circular_runs(mask: np.ndarray) -> list[np.ndarray]:
    n = len(mask)
    if n == 0 or not mask.any():
        return []
    if mask.all():
        return [np.arange(n)]
    start = int(np.argmin(mask))  # a False entry: runs never wrap past it
    m = np.roll(mask, -start).astype(np.int8)
    d = np.diff(np.concatenate([[0], m, [0]]))
    s = np.flatnonzero(d == 1)
    e = np.flatnonzero(d == -1)
    return [(np.arange(a, b) + start) % n for a, b in zip(s, e)]


def _fit_circle(p: np.ndarray):
    """Least-squares circle through 2D points: Kasa fit, then geometric Gauss-Newton."""
    x, y = p[:, 0], p[:, 1]
    a = np.column_stack([x, y, np.ones_like(x)])
    b = -(x * x + y * y)
    sol, *_ = np.linalg.lstsq(a, b, rcond=None)
    c = np.array([-0.5 * sol[0], -0.5 * sol[1]])
    r = np.sqrt(max(c @ c - sol[2], 0.0))
    for _ in range(20):
        d = p - c
        rho = np.linalg.norm(d, axis=1)
        rho = np.maximum(rho, 1e-300)
        res = rho - r
        j = np.column_stack([-d[:, 0] / rho, -d[:, 1] / rho, -np.ones_like(rho)])
        step, *_ = np.linalg.lstsq(j, -res, rcond=None)
        c = c + step[:2]
        r = r + step[2]
        if np.abs(step).max() < 1e-10 * (abs(r) + 1e-300):
            break
    return c, abs(r)


def _resample_loop(pts: np.ndarray, n: int) -> np.ndarray:
    closed = np.vstack([pts, pts[:1]])
    seg = np.linalg.norm(np.diff(closed, axis=0), axis=1)
    s = np.concatenate([[0.0], np.cumsum(seg)])
    t = np.linspace(0.0, s[-1], n, endpoint=False)
    return np.column_stack([np.interp(t, s, closed[:, 0]), np.interp(t, s, closed[:, 1])])


def _corners_2d(ls: LevelSet, surf: Surface, r_in: float, cs: CornerSettings) -> Corners:
    g = ls.spacing
    total = float(np.sum(surf.face_measures()))
    sigma = cs.sigma(r_in, g)
    radii, where = [], []
    kmax = 0.0
    for loop in surf.loops:
        pts = surf.vertices[loop]
        length = float(np.sum(np.linalg.norm(np.roll(pts, -1, axis=0) - pts, axis=1)))
        if cs.n_points is None:
            n = int(np.ceil(length / (0.5 * g)))
        else:
            n = int(np.ceil(cs.n_points * length / total))
        n = max(n, 16)
        q = _resample_loop(pts, n)
        ds = length / n
        sig = sigma / ds
        qs = ndimage.gaussian_filter1d(q, sig, axis=0, mode="wrap")
        d1 = (np.roll(qs, -1, axis=0) - np.roll(qs, 1, axis=0)) / (2 * ds)
        d2 = (np.roll(qs, -1, axis=0) - 2 * qs + np.roll(qs, 1, axis=0)) / ds**2
        speed = np.maximum(np.sqrt(np.sum(d1 * d1, axis=1)), 1e-300)
        kappa = (d1[:, 0] * d2[:, 1] - d1[:, 1] * d2[:, 0]) / speed**3
        # a Gaussian of width sigma shrinks a circle of radius r by exp(-sigma^2 / 2 r^2): undone
        kappa = kappa * np.exp(-0.5 * (sigma * kappa) ** 2)
        kmax = max(kmax, float(kappa.max()))
        for run in _circular_runs(kappa * r_in > 1.0 + cs.tolerance):
            if len(run) < 3:
                continue
            excess = float(np.sum((kappa[run] - 1.0 / r_in) * speed[run]) * ds)
            if excess < cs.min_excess:
                continue
            c, r = _fit_circle(q[run])
            if r < r_in:
                radii.append(r)
                where.append(q[run[np.argmax(kappa[run])]])
    radii = np.array(radii, dtype=np.float64)
    return Corners(radii, np.ones_like(radii), np.array(where, dtype=np.float64).reshape(-1, 2), r_in, len(radii),
                   1.0 / kmax if kmax > 0 else float("inf"))


def _smoothed_phi(phi: np.ndarray, sigma_cells: float) -> np.ndarray:
    """phi convolved with a Gaussian of ``sigma_cells`` cells; the grid is extended by odd
    reflection (linear extrapolation of phi, exact for a planar surface) so the grid edge, a few
    cells from the grain, does not pull the surface outward as a constant extension would."""
    if sigma_cells <= 0:
        return phi
    pad = int(np.ceil(4.0 * sigma_cells)) + 1
    ext = np.pad(phi, pad, mode="reflect", reflect_type="odd")
    return ndimage.gaussian_filter(ext, sigma_cells)[(slice(pad, -pad),) * phi.ndim]


def _hessian_curvature(ls: LevelSet, verts: np.ndarray, sigma_cells: float) -> np.ndarray:
    """Largest principal curvature at 3D points from the projected Hessian of phi smoothed by a
    Gaussian of ``sigma_cells`` cells."""
    g = ls.spacing
    phi = _smoothed_phi(np.asarray(ls.phi, dtype=np.float64), sigma_cells)
    p = np.pad(phi, 1, mode="edge")
    c = p[1:-1, 1:-1, 1:-1]
    sl = {-1: slice(0, -2), 0: slice(1, -1), 1: slice(2, None)}

    def sh(dx, dy, dz):
        return p[sl[dx], sl[dy], sl[dz]]

    grads = [(sh(1, 0, 0) - sh(-1, 0, 0)), (sh(0, 1, 0) - sh(0, -1, 0)), (sh(0, 0, 1) - sh(0, 0, -1))]
    grads = [q / (2 * g) for q in grads]
    hxx = (sh(1, 0, 0) - 2 * c + sh(-1, 0, 0)) / g**2
    hyy = (sh(0, 1, 0) - 2 * c + sh(0, -1, 0)) / g**2
    hzz = (sh(0, 0, 1) - 2 * c + sh(0, 0, -1)) / g**2
    hxy = (sh(1, 1, 0) - sh(1, -1, 0) - sh(-1, 1, 0) + sh(-1, -1, 0)) / (4 * g**2)
    hxz = (sh(1, 0, 1) - sh(1, 0, -1) - sh(-1, 0, 1) + sh(-1, 0, -1)) / (4 * g**2)
    hyz = (sh(0, 1, 1) - sh(0, 1, -1) - sh(0, -1, 1) + sh(0, -1, -1)) / (4 * g**2)
    idx = ((verts - ls.origin) / g).T
    ip = [ndimage.map_coordinates(a, idx, order=1, mode="nearest") for a in (*grads, hxx, hyy, hzz, hxy, hxz, hyz)]
    gv = np.column_stack(ip[:3])
    hm = np.empty((len(verts), 3, 3))
    hm[:, 0, 0], hm[:, 1, 1], hm[:, 2, 2] = ip[3], ip[4], ip[5]
    hm[:, 0, 1] = hm[:, 1, 0] = ip[6]
    hm[:, 0, 2] = hm[:, 2, 0] = ip[7]
    hm[:, 1, 2] = hm[:, 2, 1] = ip[8]
    gn = np.maximum(np.linalg.norm(gv, axis=1), 1e-300)
    n = gv / gn[:, None]
    pm = np.eye(3)[None] - n[:, :, None] * n[:, None, :]
    a = pm @ hm @ pm / gn[:, None, None]
    return np.linalg.eigvalsh(a)[:, -1]


def _corners_3d(ls: LevelSet, surf: Surface, r_in: float, cs: CornerSettings) -> Corners:
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

    if cs.n_points is not None:
        # about n_points surface vertices, through a coarser marching-cubes step
        step = int(max(1, np.round(np.sqrt(len(surf.vertices) / max(cs.n_points, 1)))))
        if step > 1:
            surf = _extract_3d(ls, step_size=step)
    verts, faces = surf.vertices, surf.faces
    kmax = _hessian_curvature(ls, verts, cs.sigma(r_in, ls.spacing) / ls.spacing)
    corner = kmax * r_in > 1.0 + cs.tolerance
    area = np.zeros(len(verts))
    np.add.at(area, faces.ravel(), np.repeat(surf.face_measures() / 3.0, 3))
    e = np.concatenate([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]])
    e = e[corner[e[:, 0]] & corner[e[:, 1]]]
    nv = len(verts)
    adj = coo_matrix((np.ones(len(e)), (e[:, 0], e[:, 1])), shape=(nv, nv))
    _, lab = connected_components(adj, directed=False)
    lab = np.where(corner, lab, -1)
    excess = np.zeros(nv)
    np.add.at(excess, lab[corner], (kmax[corner] - 1.0 / r_in) * area[corner] / r_in)
    good = np.flatnonzero(excess >= cs.min_excess)
    keep = corner & np.isin(lab, good)
    top = float(kmax.max())
    return Corners(1.0 / kmax[keep], area[keep], verts[keep], r_in, int(len(good)),
                   1.0 / top if top > 0 else float("inf"))


def _settings(dim: int, n_points, smoothing, tolerance, min_excess) -> CornerSettings:
    return CornerSettings(dim, SMOOTHING_DEFAULT if smoothing is None else smoothing, tolerance, min_excess,
                          n_points)


def corners(levelset: LevelSet, *, n_points: int | None = None, smoothing: float | None = None,
            tolerance: float | None = None, min_excess: float | None = None) -> Corners:
    """Detected corners and their radii of curvature (see the module docstring).

    smoothing:  width of the Gaussian that removes pixel and segmentation noise before the
                curvature is taken, as a fraction of the grain's largest inscribed radius r_in
                (default :data:`SMOOTHING_DEFAULT` = 0.15; in 2D never below one grid spacing). 2D: along
                the contour; 3D: on phi. Corners sharper than about this width are not resolved.
    tolerance:  corner points need ``kappa r_in > 1 + tolerance`` (default 0 in 2D, 0.1 in 3D,
                where the largest principal curvature of a noisy sphere sits above 1 / r_in).
    min_excess: a candidate corner is kept if its excess curvature over the inscribed circle
                reaches this (default 0.05 in 2D, 0.5 in 3D): 2D, the turning angle in excess of
                the inscribed circle's over the same arc, ``int (kappa - 1/r_in) ds`` [rad]; 3D,
                ``int (kappa_max - 1/r_in) dA / r_in`` over the patch. Noise bumps on a round
                grain turn little; a rounded corner of radius r turning by theta gives
                ``theta (1 - r / r_in)``.
    n_points:   surface points used (2D: contour resampling, default spacing g/2; 3D: about this
                many marching-cubes vertices, default all); knob 5 of the cloning algorithm.
    """
    ls = _check_levelset(levelset)
    cs = _settings(ls.dim, n_points, smoothing, tolerance, min_excess)
    surf = surface(ls)
    r_in = _inscribed(ls, surf)[1]
    if ls.dim == 2:
        return _corners_2d(ls, surf, r_in, cs)
    return _corners_3d(ls, surf, r_in, cs)


def _roundness_from(c: Corners) -> float:
    if len(c.radii) == 0:
        return 1.0
    return float(min(1.0, c.radius() / c.r_in))


def roundness(levelset: LevelSet, **kw) -> float:
    """Roundness R = mean corner radius / r_in,max (Cho et al. 2006; thesis Eq. 3.2 uses r_cir,min
    in print, see the module docstring); 1 when no corner is found, capped at 1. Keywords: those
    of :func:`corners`."""
    return _roundness_from(corners(levelset, **kw))


def regularity(levelset: LevelSet, **kw) -> float:
    """Regularity rho = (S + R) / 2 (Cho et al. 2006, thesis Sec. 3.4)."""
    return 0.5 * (sphericity(levelset) + roundness(levelset, **kw))


# ----------------------------------------------------------------------------------------------
# radius field (thesis Sec. 4.2, Fig. 4.6)
# ----------------------------------------------------------------------------------------------


def _radii_along(ls: LevelSet, center, dirs_world, rmax, n_bisect=30):
    g = ls.spacing
    k = int(np.ceil(rmax / (0.5 * g))) + 2
    r = np.linspace(0.0, rmax, k)
    pts = center[None, None, :] + r[None, :, None] * dirs_world[:, None, :]
    phi, _ = ls.evaluate(pts.reshape(-1, ls.dim))
    phi = phi.reshape(len(dirs_world), k)
    inside = phi < 0
    has = inside.any(axis=1)
    last = k - 1 - np.argmax(inside[:, ::-1], axis=1)
    last = np.minimum(last, k - 2)
    lo = r[last].copy()
    hi = r[last + 1].copy()
    for _ in range(n_bisect):
        mid = 0.5 * (lo + hi)
        v, _ = ls.evaluate(center[None, :] + mid[:, None] * dirs_world)
        ins = v < 0
        lo = np.where(ins, mid, lo)
        hi = np.where(ins, hi, mid)
    out = 0.5 * (lo + hi)
    return np.where(has, out, 0.0)


def radius_field(levelset: LevelSet, mesh: RadialMesh | None = None, *, center=None, axes=None) -> np.ndarray:
    """R on the mesh directions (given in the principal frame), from the centroid: (mesh.size,).

    center, axes: override the centroid and principal axes (columns) if given.
    Along each ray the outermost surface crossing is taken (bisection on the interpolant).
    """
    ls = _check_levelset(levelset)
    mesh = RadialMesh.default(ls.dim) if mesh is None else mesh
    if not isinstance(mesh, RadialMesh) or mesh.dim != ls.dim:
        raise ValueError(f"mesh: {mesh!r}; allowed: a RadialMesh with dim={ls.dim}")
    surf = surface(ls)
    if center is None or axes is None:
        _, c0, a0, _ = _frame(ls, surf)
        center = c0 if center is None else np.asarray(center, dtype=np.float64)
        axes = a0 if axes is None else np.asarray(axes, dtype=np.float64)
    dirs = mesh.directions() @ np.asarray(axes).T
    rmax = float(np.max(np.linalg.norm(surf.vertices - center, axis=1))) * 1.05 + 2 * ls.spacing
    return _radii_along(ls, np.asarray(center, dtype=np.float64), dirs, rmax)


# ----------------------------------------------------------------------------------------------
# all descriptors at once
# ----------------------------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class Descriptors:
    """Morphological descriptors of one grain (see the module docstring for the definitions).

    Scalars: volume (area in 2D), surface_area (perimeter in 2D), volume_surface_ratio,
    equivalent_diameter, aspect_ratio (S/L), inscribed_radius, circumscribed_radius,
    sphericity (Eq. 3.1), roundness (Cho et al.), regularity.
    Arrays: centroid (dim,), principal_axes (dim, dim) columns longest first,
    principal_dimensions (dim,) descending, inscribed_center (dim,), circumscribed_center (dim,),
    corner_radii, corner_weights (k,): see :class:`Corners` (2D: one per corner; 3D: one per
    corner vertex, weights = areas); n_corners: corners (2D) / corner patches (3D);
    radius_field (mesh.size,) on ``mesh``.
    """

    dim: int
    volume: float
    surface_area: float
    volume_surface_ratio: float
    equivalent_diameter: float
    centroid: np.ndarray
    principal_axes: np.ndarray
    principal_dimensions: np.ndarray
    aspect_ratio: float
    inscribed_radius: float
    inscribed_center: np.ndarray
    circumscribed_radius: float
    circumscribed_center: np.ndarray
    sphericity: float
    roundness: float
    regularity: float
    corner_radii: np.ndarray
    corner_weights: np.ndarray
    n_corners: int
    radius_field: np.ndarray
    mesh: RadialMesh = field(default=None)

    @property
    def min_dimension(self) -> float:
        return float(self.principal_dimensions[-1])

    def to_dict(self) -> dict:
        """Plain dict of numbers / arrays (the mesh as dim, n_azimuth, n_polar)."""
        out = {}
        for f in fields(self):
            v = getattr(self, f.name)
            if f.name == "mesh":
                out["mesh"] = np.array([v.dim, v.n_azimuth, v.n_polar], dtype=np.int64)
            else:
                out[f.name] = v
        return out

    @classmethod
    def from_dict(cls, d: dict) -> "Descriptors":
        kw = {}
        for f in fields(cls):
            if f.name not in d:
                raise ValueError(f"Descriptors: missing field {f.name!r}")
            v = d[f.name]
            if f.name == "mesh":
                m = np.asarray(v).astype(int)
                v = RadialMesh(int(m[0]), int(m[1]), int(m[2]))
            elif f.name in ("dim", "n_corners"):
                v = int(np.asarray(v))
            elif np.ndim(v) == 0:
                v = float(np.asarray(v))
            else:
                v = np.asarray(v, dtype=np.float64)
            kw[f.name] = v
        return cls(**kw)


def describe(
    levelset: LevelSet,
    *,
    mesh: RadialMesh | None = None,
    n_points: int | None = None,
    smoothing: float | None = None,
    tolerance: float | None = None,
    min_excess: float | None = None,
) -> Descriptors:
    """All descriptors of one grain (one surface extraction shared by all of them); the corner
    keywords are those of :func:`corners`."""
    ls = _check_levelset(levelset)
    mesh = RadialMesh.default(ls.dim) if mesh is None else mesh
    if not isinstance(mesh, RadialMesh) or mesh.dim != ls.dim:
        raise ValueError(f"mesh: {mesh!r}; allowed: a RadialMesh with dim={ls.dim}")
    cs = _settings(ls.dim, n_points, smoothing, tolerance, min_excess)
    surf = surface(ls)
    vol, c, axes, dims = _frame(ls, surf)
    area = float(np.sum(surf.face_measures()))
    ci, r_in = _inscribed(ls, surf)
    cc, r_cir = min_enclosing_ball(surf.vertices)
    cor = (_corners_2d if ls.dim == 2 else _corners_3d)(ls, surf, r_in, cs)
    s = r_in / r_cir
    rr = _roundness_from(cor)
    rmax = float(np.max(np.linalg.norm(surf.vertices - c, axis=1))) * 1.05 + 2 * ls.spacing
    rf = _radii_along(ls, c, mesh.directions() @ axes.T, rmax)
    return Descriptors(
        dim=ls.dim,
        volume=float(vol),
        surface_area=area,
        volume_surface_ratio=float(vol / area),
        equivalent_diameter=_eq_diameter(vol, ls.dim),
        centroid=c,
        principal_axes=axes,
        principal_dimensions=dims,
        aspect_ratio=float(dims[-1] / dims[0]),
        inscribed_radius=float(r_in),
        inscribed_center=np.asarray(ci),
        circumscribed_radius=float(r_cir),
        circumscribed_center=np.asarray(cc),
        sphericity=float(s),
        roundness=rr,
        regularity=0.5 * (float(s) + rr),
        corner_radii=cor.radii,
        corner_weights=cor.weights,
        n_corners=cor.count,
        radius_field=rf,
        mesh=mesh,
    )


def describe_many(levelsets, **kw) -> list[Descriptors]:
    """:func:`describe` for each level set."""
    return [describe(ls, **kw) for ls in levelsets]


SCALARS = (
    "volume",
    "surface_area",
    "volume_surface_ratio",
    "equivalent_diameter",
    "aspect_ratio",
    "inscribed_radius",
    "circumscribed_radius",
    "sphericity",
    "roundness",
    "regularity",
    "min_dimension",
    "n_corners",
)


def descriptor_table(descriptors) -> dict[str, np.ndarray]:
    """Column arrays of the scalar descriptors of a list of Descriptors."""
    ds = list(descriptors)
    return {k: np.array([float(getattr(d, k)) for d in ds]) for k in SCALARS}
