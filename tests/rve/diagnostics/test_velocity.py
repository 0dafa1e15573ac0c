"""The fluctuating velocity field (rve.diagnostics.velocity) of a field with a known fluctuation."""

import numpy as np

from rve import diagnostics as D


def test_fluctuating_velocity_recovers_the_fluctuation():
    rng = np.random.default_rng(0)
    x = rng.uniform(0, 10, (400, 2))
    fl = 0.01 * rng.normal(size=(400, 2))
    fl -= fl.mean(axis=0)
    v = x @ np.array([[0.1, 0.0], [0.0, -0.2]]).T + fl
    got, mean = D.fluctuating_velocity(x, v, mode="affine")
    assert np.allclose(got, fl, atol=3e-3)
    got, _ = D.fluctuating_velocity(x, v, mode="strips", bins=10)
    assert np.sqrt(np.mean((got - fl) ** 2)) < 0.2 * np.sqrt(np.mean(fl**2)) + 0.005
