"""The directions on which a grain's radius field is sampled (thesis Sec. 4.2, Fig. 4.6-4.7)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["RadialMesh"]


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
    def thesis(cls) -> RadialMesh:
        """The thesis' 3D mesh, 16 x (8 + poles) (Fig. 4.6)."""
        return cls(3, 16, 8)

    @classmethod
    def default(cls, dim: int) -> RadialMesh:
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
