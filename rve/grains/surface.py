"""A grain's surface from its level set, and what follows from it alone: volume, area, principal frame.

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
"""

from __future__ import annotations

import weakref
from dataclasses import dataclass

import numpy as np

from ..geometry.levelset import LevelSet

__all__ = [
    "Surface",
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
]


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


_SURFACE_CACHE: weakref.WeakKeyDictionary[LevelSet, Surface] = weakref.WeakKeyDictionary()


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
        ixy = (
            np.sum(
                (p[:, 0] * q[:, 1] + 2 * p[:, 0] * p[:, 1] + 2 * q[:, 0] * q[:, 1] + q[:, 0] * p[:, 1]) * cr
            )
            / 24.0
        )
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
