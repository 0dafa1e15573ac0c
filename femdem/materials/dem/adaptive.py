"""The adaptive predictor (``adaptive_strain`` > 0): advance a point by its committed tangent.

A point whose strain since its last DEM run (its pending strain plus the increment, max
|component|) stays below ``strain_bound``, and whose mobilized friction angle is below
``friction_ratio`` x the largest it has reached (or below 1 degree), is advanced without DEM:
sigma = sigma_c + D_c de. The strain stays pending on the point (:class:`.point.PointRecord`) and
is applied to its cell at the next DEM run, so the RVE never loses strain; the error of the linear
prediction is bounded by the change of the tangent over ``strain_bound`` (docs/tradeoffs.md
measures it).
"""

from __future__ import annotations

import numpy as np

__all__ = ["AdaptivePredictor"]


class AdaptivePredictor:
    """Decides which points the committed tangent advances, and predicts their stress."""

    def __init__(self, strain_bound: float, friction_ratio: float):
        self.strain_bound = float(strain_bound)
        self.friction_ratio = float(friction_ratio)

    def far_from_failure(self, point) -> bool:
        phi = point.committed.diagnostics["friction_angle"]
        return phi < self.friction_ratio * point.peak_phi or phi < 1.0

    def applies(self, point, total) -> bool:
        """Whether ``point`` with strain ``total`` since its last DEM run is advanced by its tangent."""
        b = self.strain_bound
        return b > 0 and np.max(np.abs(total)) < b and self.far_from_failure(point)

    @staticmethod
    def predict(point, total):
        """(stress, tangent) of the linear prediction from the point's committed response."""
        rc = point.committed
        return rc.stress + rc.tangent @ total, rc.tangent
