"""All morphological descriptors of a grain at once (thesis Ch. 3, Eq. 3.1-3.2, and Sec. 4.2).

:func:`describe` extracts the surface once and measures every descriptor on it: volume, area,
principal dimensions, aspect ratio, sphericity, roundness, regularity and the radius field
(definitions in :mod:`rve.grains.surface`, :mod:`rve.grains.radii`, :mod:`rve.grains.corners`).
"""

from __future__ import annotations

from dataclasses import dataclass, field, fields

import numpy as np

from ..geometry.levelset import LevelSet
from .corners import _corners_2d, _corners_3d, _roundness_from, _settings
from .enclosing_ball import min_enclosing_ball
from .radial_mesh import RadialMesh
from .radii import _inscribed, _radii_along
from .surface import _check_levelset, _eq_diameter, _frame, surface

__all__ = ["Descriptors", "describe", "describe_many", "SCALARS", "descriptor_table"]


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
    def from_dict(cls, d: dict) -> Descriptors:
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
