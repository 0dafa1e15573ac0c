"""The parents' morphological DNA (thesis Sec. 4.2): descriptors and normalised radius fields.

Per parent: aspect ratio S/L, minimum principal dimension S, roundness (Cho et al., see
:mod:`rve.grains.corners`) and the radius field R(Phi, Theta) (2D: R(theta)) on a
:class:`~rve.grains.RadialMesh` in the parent's principal frame (longest axis at
Phi = 0, Theta = pi/2, shortest at the poles). The radius field is *normalised* by the parent's
own equivalent ellipsoid, the ellipsoid of semi-axes L/2, I/2, S/2 in the same frame:
``rho_p(m) = R_p(m) / E_p(m)``; the per-mesh-point distribution of rho is the dimensionless
"spherical radius distribution" f(R) of Fig. 4.6.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..geometry.levelset import LevelSet
from .descriptors import Descriptors, describe
from .radial_mesh import RadialMesh

__all__ = ["MorphologicalDNA", "extract_dna"]


def _ellipsoid_radius(dirs: np.ndarray, semi: np.ndarray) -> np.ndarray:
    """Radius of the ellipsoid with semi-axes ``semi`` (.., dim) along unit dirs (M, dim)."""
    semi = np.asarray(semi, dtype=np.float64)
    return 1.0 / np.sqrt(np.sum((dirs / semi[..., None, :]) ** 2, axis=-1))


@dataclass(frozen=True, eq=False)
class MorphologicalDNA:
    """The parents' morphological DNA (thesis Sec. 4.2), n parents, M mesh points.

    aspect_ratio, min_dimension, roundness, volume_surface_ratio, equivalent_diameter: (n,).
    principal_dimensions: (n, dim), descending.
    radius: (n, M) radius fields in the principal frames; normalised: (n, M) R / E, E the radius
    of each parent's equivalent ellipsoid (semi-axes = principal dimensions / 2).
    """

    dim: int
    mesh: RadialMesh
    aspect_ratio: np.ndarray
    min_dimension: np.ndarray
    principal_dimensions: np.ndarray
    roundness: np.ndarray
    volume_surface_ratio: np.ndarray
    equivalent_diameter: np.ndarray
    radius: np.ndarray
    normalised: np.ndarray
    descriptors: tuple = field(default=(), repr=False)

    @property
    def n(self) -> int:
        return int(len(self.aspect_ratio))

    def normalised_mean(self) -> np.ndarray:
        return self.normalised.mean(axis=0)

    def normalised_std(self) -> np.ndarray:
        """Per mesh point standard deviation of R / E (ddof=1 when n > 1)."""
        return self.normalised.std(axis=0, ddof=1 if self.n > 1 else 0)


def _as_descriptors(items, mesh, n_points, name, smoothing=None) -> list[Descriptors]:
    items = list(items)
    if not items:
        raise ValueError(f"{name}: empty; allowed: a non-empty list of LevelSet or Descriptors")
    out = []
    for i, it in enumerate(items):
        if isinstance(it, Descriptors):
            if mesh is not None and it.mesh != mesh:
                raise ValueError(f"{name}[{i}]: descriptors on mesh {it.mesh.name}; allowed: {mesh.name}")
            out.append(it)
        elif isinstance(it, LevelSet):
            out.append(describe(it, mesh=mesh, n_points=n_points, smoothing=smoothing))
        else:
            raise ValueError(f"{name}[{i}]: {type(it).__name__}; allowed: LevelSet or Descriptors")
    dims = {d.dim for d in out}
    if len(dims) != 1:
        raise ValueError(f"{name}: mixes dimensions {sorted(dims)}; allowed: all 2D or all 3D")
    return out


def extract_dna(
    parents, *, mesh: RadialMesh | None = None, n_points: int | None = None, smoothing: float | None = None
) -> MorphologicalDNA:
    """The morphological DNA of parents (list of LevelSet, or of Descriptors on ``mesh``);
    ``n_points`` and ``smoothing`` are the corner settings of :func:`rve.grains.corners`."""
    items = list(parents) if not isinstance(parents, (LevelSet, Descriptors)) else [parents]
    if not items:
        raise ValueError("parents: empty; allowed: a non-empty list of LevelSet or Descriptors")
    first = items[0]
    dim = first.dim
    if mesh is None:
        mesh = first.mesh if isinstance(first, Descriptors) else RadialMesh.default(dim)
    if not isinstance(mesh, RadialMesh) or mesh.dim != dim:
        raise ValueError(f"mesh: {mesh!r}; allowed: a RadialMesh with dim={dim}")
    ds = _as_descriptors(items, mesh, n_points, "parents", smoothing)
    dims = np.array([d.principal_dimensions for d in ds])
    radius = np.array([d.radius_field for d in ds])
    if np.any(radius <= 0):
        bad = int(np.flatnonzero(np.any(radius <= 0, axis=1))[0])
        raise ValueError(
            f"parents[{bad}]: its centroid is outside the grain (radius 0); allowed: star-shaped grains"
        )
    ell = _ellipsoid_radius(mesh.directions(), 0.5 * dims)
    return MorphologicalDNA(
        dim=dim,
        mesh=mesh,
        aspect_ratio=np.array([d.aspect_ratio for d in ds]),
        min_dimension=dims[:, -1].copy(),
        principal_dimensions=dims,
        roundness=np.array([d.roundness for d in ds]),
        volume_surface_ratio=np.array([d.volume_surface_ratio for d in ds]),
        equivalent_diameter=np.array([d.equivalent_diameter for d in ds]),
        radius=radius,
        normalised=radius / ell,
        descriptors=tuple(ds),
    )
