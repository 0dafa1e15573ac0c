"""Moved to :mod:`rve.grains` (labels, scan, synthetic) and :mod:`rve.geometry.convex`.

This path is kept for one release.
"""

from .geometry.convex import convex_levelset, convex_sdf  # noqa: F401
from .grains.labels import load_labels, mask_to_levelset, read_labels  # noqa: F401
from .grains.scan import segment_scan, synthetic_scan, touching_cluster  # noqa: F401
from .grains.synthetic import chart_shape, synthetic_parents  # noqa: F401
