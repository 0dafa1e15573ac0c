"""Grain templates: level set, surface nodes and mass properties (thesis App. B.3-B.4).

A :class:`GrainTemplate` is immutable and shared by every grain cloned from it. It lives in the
BODY frame: the level-set origin is shifted so that the centroid is at 0, the axes are the grid
axes (no rotation to principal axes). Its mass properties (:mod:`rve.geometry.mass`) are per unit
density; its surface nodes come from :mod:`rve.geometry.nodes`. :func:`disc_template` and
:func:`sphere_template` carry the exact mass properties of a disc / sphere.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from .analytic import disc, sphere
from .grid import _positive
from .levelset import LevelSet
from .mass import HEAVISIDE_EPS_CELLS, _inertia_from_second_moments, _mass_properties, _principal
from .nodes import _nodes_2d, _nodes_3d

__all__ = ["DEFAULT_NODE_SPACING_FRACTION", "GrainTemplate", "disc_template", "sphere_template"]

DEFAULT_NODE_SPACING_FRACTION = 0.08
"""Default node spacing as a fraction of the equivalent diameter (thesis B.4: below d/10)."""


def _readonly(a, dtype=np.float64):
    """A read-only C-contiguous copy of a (no copy if a already is one, so that copies of a
    template share their arrays)."""
    if isinstance(a, np.ndarray) and a.dtype == dtype and a.flags.c_contiguous and not a.flags.writeable:
        return a
    a = np.array(a, dtype=dtype, order="C", copy=True)
    a.setflags(write=False)
    return a


def _equivalent_diameter(dim, volume):
    if dim == 2:
        return 2.0 * math.sqrt(volume / math.pi)
    return (6.0 * volume / math.pi) ** (1.0 / 3.0)


@dataclass(frozen=True, eq=False)
class GrainTemplate:
    """An immutable grain shape in its body frame (centroid at 0, grid axes), unit density.

    dim:               2 or 3.
    levelset:          :class:`rve.geometry.LevelSet`, body frame.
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
            raise ValueError(f"GrainTemplate.node_weights: shape {w.shape}; allowed: ({len(nodes)},)")
        ishape = (1, 1) if self.dim == 2 else (3, 3)
        inertia = _readonly(self.inertia)
        if inertia.shape != ishape:
            raise ValueError(f"GrainTemplate.inertia: shape {inertia.shape}; allowed: {ishape}")
        if self.kind not in ("levelset", "disc", "sphere"):
            raise ValueError(f"GrainTemplate.kind: {self.kind!r}; allowed: 'levelset', 'disc', 'sphere'")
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
    def from_levelset(
        cls,
        ls,
        node_spacing=None,
        max_node_spacing_fraction=DEFAULT_NODE_SPACING_FRACTION,
        heaviside_eps_cells=HEAVISIDE_EPS_CELLS,
        name="",
        *,
        smoothing_correction=True,
    ):
        """Template of the grain phi < 0 of ``ls`` (any frame; it is re-centred).

        Mass properties from the smoothed Heaviside sums (Eq. B.3-B.5, half-width
        ``heaviside_eps_cells`` cells), by default Richardson-corrected for the smoothing
        bias (``smoothing_correction``, see :func:`heaviside_weights`; False: the thesis'
        sums literally); the level set is translated so the centroid is at 0.
        Surface nodes (B.4) at spacing ``node_spacing`` (default
        ``max_node_spacing_fraction`` x equivalent diameter; 0.08 keeps below the thesis d/10):
        2D at uniform arc length along the single closed zero contour; 3D a farthest-point
        subset of the marching-cubes vertices (:mod:`rve.geometry.nodes` defines the spacing); both
        projected onto phi = 0 by Newton steps along grad phi.
        """
        if not isinstance(ls, LevelSet):
            raise ValueError(f"ls: {type(ls).__name__}; allowed: an rve.levelset.LevelSet")
        eps = _positive("heaviside_eps_cells", heaviside_eps_cells)
        frac = _positive("max_node_spacing_fraction", max_node_spacing_fraction)
        if not isinstance(name, str):
            raise ValueError(f"name: {name!r}; allowed: a string")
        if not isinstance(smoothing_correction, (bool, np.bool_)):
            raise ValueError(f"smoothing_correction: {smoothing_correction!r}; allowed: True or False")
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
            raise ValueError(
                f"node_spacing: {spacing!r}; allowed: >= 0.05 grid cells ({0.05 * body.spacing:g})"
            )
        nodes, weights = (_nodes_2d if body.dim == 2 else _nodes_3d)(body, spacing)
        radius = float(np.sqrt(np.max(np.einsum("ij,ij->i", nodes, nodes))))
        return cls(
            dim=body.dim,
            levelset=body,
            nodes=nodes,
            node_weights=weights,
            volume=vol,
            inertia=inertia,
            principal_moments=moments,
            principal_axes=axes,
            radius=radius,
            kind=kind,
            disc_radius=disc_radius,
            name=name,
        )

    def with_dtype(self, dtype) -> GrainTemplate:
        """A copy whose level set is stored as ``dtype`` (float32 halves memory)."""
        dt = np.dtype(dtype)
        if dt not in (np.dtype(np.float32), np.dtype(np.float64)):
            raise ValueError(f"dtype: {dtype!r}; allowed: numpy.float32 or numpy.float64")
        return dataclasses.replace(self, levelset=self.levelset.astype(dt))


def _round_template(
    dim, radius, spacing, cells_across, margin, node_spacing, max_node_spacing_fraction, dtype, name
):
    r = _positive("radius", radius)
    ls = (disc if dim == 2 else sphere)(r, spacing, cells_across, margin, dtype=dtype)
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


def disc_template(
    radius,
    spacing=None,
    cells_across=40,
    margin=3,
    *,
    node_spacing=None,
    max_node_spacing_fraction=DEFAULT_NODE_SPACING_FRACTION,
    dtype=np.float64,
    name="disc",
):
    """Exact disc: level set |x| - r (:func:`rve.geometry.disc`), nodes as for any template,
    kind "disc" and the exact area pi r^2 and Izz = pi r^4 / 2."""
    return _round_template(
        2, radius, spacing, cells_across, margin, node_spacing, max_node_spacing_fraction, dtype, name
    )


def sphere_template(
    radius,
    spacing=None,
    cells_across=40,
    margin=3,
    *,
    node_spacing=None,
    max_node_spacing_fraction=DEFAULT_NODE_SPACING_FRACTION,
    dtype=np.float64,
    name="sphere",
):
    """Exact sphere: level set |x| - r, kind "sphere", volume 4/3 pi r^3, inertia 2/5 m r^2."""
    return _round_template(
        3, radius, spacing, cells_across, margin, node_spacing, max_node_spacing_fraction, dtype, name
    )
