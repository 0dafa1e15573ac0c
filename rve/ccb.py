"""Moved to :mod:`rve.diagnostics.ccb`; this path is kept for one release."""

from .diagnostics.ccb import (
    CCB,
    DEFAULT_PERIODIC_WINDOW,
    build,
    from_cell,
    link_vectors,  # noqa: F401
    outer_face,
    polygon_area,
    strain_increment,
)
