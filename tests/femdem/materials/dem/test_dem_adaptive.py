"""The adaptive predictor of the dem material (femdem/materials/dem/adaptive.py): its rule, as
the Param docs state it, on hand-made points."""

from types import SimpleNamespace

import numpy as np
import pytest

from femdem.materials.dem.adaptive import AdaptivePredictor


def _point(phi, peak, tangent=None, stress=(0.0, 0.0, 0.0)):
    committed = SimpleNamespace(
        diagnostics={"friction_angle": phi},
        stress=np.array(stress),
        tangent=np.eye(3) if tangent is None else tangent,
    )
    return SimpleNamespace(committed=committed, peak_phi=peak)


@pytest.mark.parametrize(
    ("total", "phi", "peak", "expected"),
    [
        (5e-5, 10.0, 30.0, True),  # small strain, 10 < 0.6 x 30
        (5e-5, 20.0, 30.0, False),  # 20 >= 18: too close to its peak
        (5e-5, 0.5, 0.6, True),  # below 1 degree counts as far from failure
        (2e-4, 10.0, 30.0, False),  # strain above the bound
        (-1.5e-4, 10.0, 30.0, False),  # the bound is on |component|
    ],
)
def test_which_points_the_tangent_advances(total, phi, peak, expected):
    ap = AdaptivePredictor(strain_bound=1e-4, friction_ratio=0.6)
    assert ap.applies(_point(phi, peak), np.array([0.0, total, 0.0])) == expected


def test_off_when_the_bound_is_zero():
    ap = AdaptivePredictor(strain_bound=0.0, friction_ratio=0.6)
    assert not ap.applies(_point(0.0, 30.0), np.array([1e-12, 0, 0]))


def test_prediction_is_committed_stress_plus_tangent_times_strain():
    D = np.array([[2.0, 1.0, 0.0], [1.0, 2.0, 0.0], [0.0, 0.0, 0.5]])
    pt = _point(1.0, 30.0, tangent=D, stress=(-1.0, -1.0, 0.0))
    s, t = AdaptivePredictor(1e-4, 0.6).predict(pt, np.array([1e-5, -2e-5, 4e-5]))
    np.testing.assert_allclose(s, [-1.0 + 2e-5 - 2e-5, -1.0 + 1e-5 - 4e-5, 2e-5], rtol=1e-12)
    assert t is D
