"""Moved to :mod:`rve.geometry` (analytic.py, reinit.py, images.py); this path is kept for one release."""

from .geometry.analytic import (
    disc,
    ellipse,
    ellipsoid,
    rounded_polygon,
    rounded_polyhedron,
    sphere,  # noqa: F401
    superellipse,
    superquadric,
)
from .geometry.grid import _grid, _grid_coords  # noqa: F401
from .geometry.images import from_image, from_voxels  # noqa: F401
from .geometry.reinit import reinitialize  # noqa: F401
