"""Level sets: signed-distance grids and their (bi/tri)linear interpolation (thesis Eq. B.1-B.2).

Convention (the thesis'): phi < 0 inside the grain, phi > 0 outside, |grad phi| ~ 1.
A grid value ``phi[i, j(, k)]`` sits at ``origin + spacing * (i, j(, k))`` in the grain's body
frame. Outside the grid the interpolants return ``OUTSIDE`` (a large positive value) and a zero
gradient, so points there never register contact.

Kernels first (numba, arrays and scalars only), the validated public API after them. The
kernels read a grid raveled in C order at an offset, so that the same code serves one level set
(``LevelSet.evaluate``) and the flat template bank of the contact kernels
(:class:`rve.geometry.TemplateBank`). Construction from analytic shapes and images lives in
:mod:`rve.geometry.analytic` and :mod:`rve.geometry.images`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numba as nb
import numpy as np

OUTSIDE = 1.0e30


@nb.njit(cache=True, inline="always")
def _bank_interp2(phi_flat, off, nx, ny, ox, oy, g, px, py):
    """phi, dphi/dx, dphi/dy of the 2D template stored at phi_flat[off:off + nx*ny] (C order,
    index i*ny + j) at body-frame point (px, py): bilinear interpolation, Eq. B.1-B.2.

    Outside the grid (OUTSIDE, 0, 0).
    """
    x = (px - ox) / g
    y = (py - oy) / g
    ig = 1.0 / g  # hoisted out of the caller's loop once inlined
    if not (x >= 0.0 and y >= 0.0 and x <= nx - 1 and y <= ny - 1):
        return OUTSIDE, 0.0, 0.0
    i = min(int(x), nx - 2)
    j = min(int(y), ny - 2)
    x -= i
    y -= j
    b0 = off + i * ny + j
    p00 = phi_flat[b0]
    p01 = phi_flat[b0 + 1]
    p10 = phi_flat[b0 + ny]
    p11 = phi_flat[b0 + ny + 1]
    a = p00 + (p10 - p00) * x
    b = p01 + (p11 - p01) * x
    val = a + (b - a) * y
    gx = ((p10 - p00) * (1.0 - y) + (p11 - p01) * y) * ig
    gy = (b - a) * ig
    return val, gx, gy


@nb.njit(cache=True, inline="always")
def _bank_interp3(phi_flat, off, nx, ny, nz, ox, oy, oz, g, px, py, pz):
    """phi and grad phi of the 3D template at phi_flat[off:] (index (i*ny + j)*nz + k) at
    (px, py, pz): trilinear interpolation, Eq. B.1-B.2; outside the grid (OUTSIDE, 0, 0, 0)."""
    x = (px - ox) / g
    y = (py - oy) / g
    z = (pz - oz) / g
    ig = 1.0 / g
    if not (x >= 0.0 and y >= 0.0 and z >= 0.0 and x <= nx - 1 and y <= ny - 1 and z <= nz - 1):
        return OUTSIDE, 0.0, 0.0, 0.0
    i = min(int(x), nx - 2)
    j = min(int(y), ny - 2)
    k = min(int(z), nz - 2)
    x -= i
    y -= j
    z -= k
    sx = ny * nz
    b0 = off + (i * ny + j) * nz + k
    c000 = phi_flat[b0]
    c001 = phi_flat[b0 + 1]
    c010 = phi_flat[b0 + nz]
    c011 = phi_flat[b0 + nz + 1]
    c100 = phi_flat[b0 + sx]
    c101 = phi_flat[b0 + sx + 1]
    c110 = phi_flat[b0 + sx + nz]
    c111 = phi_flat[b0 + sx + nz + 1]
    c00 = c000 + (c100 - c000) * x
    c10 = c010 + (c110 - c010) * x
    c01 = c001 + (c101 - c001) * x
    c11 = c011 + (c111 - c011) * x
    c0 = c00 + (c10 - c00) * y
    c1 = c01 + (c11 - c01) * y
    val = c0 + (c1 - c0) * z
    dx00 = c100 - c000
    dx10 = c110 - c010
    dx01 = c101 - c001
    dx11 = c111 - c011
    dx0 = dx00 + (dx10 - dx00) * y
    dx1 = dx01 + (dx11 - dx01) * y
    gx = (dx0 + (dx1 - dx0) * z) * ig
    gy = ((c10 - c00) * (1.0 - z) + (c11 - c01) * z) * ig
    gz = (c1 - c0) * ig
    return val, gx, gy, gz


@nb.njit(cache=True)
def _bank_eval2(phi_flat, off, nx, ny, ox, oy, g, pts, out_val, out_grad):
    for n in range(pts.shape[0]):
        v, gx, gy = _bank_interp2(phi_flat, off, nx, ny, ox, oy, g, pts[n, 0], pts[n, 1])
        out_val[n] = v
        out_grad[n, 0] = gx
        out_grad[n, 1] = gy


@nb.njit(cache=True)
def _bank_eval3(phi_flat, off, nx, ny, nz, ox, oy, oz, g, pts, out_val, out_grad):
    for n in range(pts.shape[0]):
        v, gx, gy, gz = _bank_interp3(
            phi_flat, off, nx, ny, nz, ox, oy, oz, g, pts[n, 0], pts[n, 1], pts[n, 2]
        )
        out_val[n] = v
        out_grad[n, 0] = gx
        out_grad[n, 1] = gy
        out_grad[n, 2] = gz


@dataclass(frozen=True, eq=False)
class LevelSet:
    """A signed-distance grid in a grain's frame.

    phi:     (nx, ny) or (nx, ny, nz) float64/float32, negative inside.
    origin:  (dim,) coordinates of grid point 0.
    spacing: grid spacing g (> 0).
    """

    phi: np.ndarray
    origin: np.ndarray
    spacing: float

    def __post_init__(self):
        phi = np.ascontiguousarray(self.phi)
        if phi.ndim not in (2, 3):
            raise ValueError(f"LevelSet.phi: ndim={phi.ndim}; allowed: 2 (2D) or 3 (3D)")
        if min(phi.shape) < 2:
            raise ValueError(f"LevelSet.phi: shape {phi.shape}; needs at least 2 points per axis")
        if phi.dtype not in (np.float32, np.float64):
            phi = phi.astype(np.float64)
        if not np.all(np.isfinite(phi)):
            raise ValueError("LevelSet.phi: contains NaN or inf; allowed: finite values")
        origin = np.asarray(self.origin, dtype=np.float64).reshape(-1)
        if origin.shape != (phi.ndim,):
            raise ValueError(f"LevelSet.origin: shape {origin.shape}; allowed: ({phi.ndim},)")
        g = float(self.spacing)
        if not (g > 0.0 and np.isfinite(g)):
            raise ValueError(f"LevelSet.spacing: {self.spacing!r}; allowed: a finite value > 0")
        phi.setflags(write=False)
        origin.setflags(write=False)
        object.__setattr__(self, "phi", phi)
        object.__setattr__(self, "origin", origin)
        object.__setattr__(self, "spacing", g)

    @property
    def dim(self) -> int:
        return self.phi.ndim

    @property
    def shape(self) -> tuple:
        return self.phi.shape

    def grid_points(self) -> list[np.ndarray]:
        """1D coordinate arrays of the grid along each axis."""
        return [self.origin[a] + self.spacing * np.arange(n) for a, n in enumerate(self.phi.shape)]

    def evaluate(self, points) -> tuple[np.ndarray, np.ndarray]:
        """phi and grad phi at points (n, dim) by (bi/tri)linear interpolation (Eq. B.1-B.2)."""
        pts = np.ascontiguousarray(points, dtype=np.float64).reshape(-1, self.dim)
        val = np.empty(pts.shape[0])
        grad = np.empty((pts.shape[0], self.dim))
        o = self.origin
        flat = self.phi.reshape(-1)  # C-contiguous: a view; the same kernels as the template bank
        if self.dim == 2:
            nx, ny = self.phi.shape
            _bank_eval2(flat, 0, nx, ny, o[0], o[1], self.spacing, pts, val, grad)
        else:
            nx, ny, nz = self.phi.shape
            _bank_eval3(flat, 0, nx, ny, nz, o[0], o[1], o[2], self.spacing, pts, val, grad)
        return val, grad

    def astype(self, dtype) -> LevelSet:
        """The same level set stored in another precision (float32 halves memory)."""
        return LevelSet(self.phi.astype(dtype), self.origin, self.spacing)

    def translated(self, shift) -> LevelSet:
        """The same grid with its origin moved by shift (used to put the centroid at 0)."""
        return LevelSet(self.phi, self.origin + np.asarray(shift, dtype=np.float64), self.spacing)
