"""Moved to :mod:`rve.grains` (surface, radii, corners, descriptors, ...); kept for one release."""

from .grains.corners import (
    MIN_EXCESS_DEFAULT,
    SMOOTHING_DEFAULT,
    TOLERANCE_DEFAULT,
    Corners,  # noqa: F401
    CornerSettings,
    corners,
    regularity,
    roundness,
)
from .grains.descriptors import SCALARS, Descriptors, describe, describe_many, descriptor_table  # noqa: F401
from .grains.enclosing_ball import min_enclosing_ball  # noqa: F401
from .grains.radial_mesh import RadialMesh  # noqa: F401
from .grains.radii import circumscribed_radius, inscribed_radius, radius_field, sphericity  # noqa: F401
from .grains.surface import (
    Surface,
    aspect_ratio,
    centroid,
    clear_cache,
    equivalent_diameter,  # noqa: F401
    principal_dimensions,
    principal_frame,
    surface,
    surface_area,
    volume,
    volume_surface_ratio,
)
