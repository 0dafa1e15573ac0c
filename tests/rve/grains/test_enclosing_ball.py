"""The minimal enclosing ball (rve.grains.enclosing_ball) of point sets whose ball is known."""

from __future__ import annotations

import numpy as np
import pytest

from rve import grains as G


def test_min_enclosing_ball_exact():
    rng = np.random.default_rng(3)
    for dim in (2, 3):
        p = rng.normal(size=(200, dim))
        c, r = G.min_enclosing_ball(p)
        assert np.all(np.linalg.norm(p - c, axis=1) <= r * (1 + 1e-9))
        # optimality: no other centre does better (convex problem; local search from c)
        from scipy.optimize import minimize

        res = minimize(
            lambda x, p=p: np.max(np.linalg.norm(p - x, axis=1)),
            c + 0.05,
            method="Nelder-Mead",
            options=dict(xatol=1e-10, fatol=1e-12, maxiter=5000),
        )
        assert r <= res.fun + 1e-7
    # points on a circle: the circle itself
    t = rng.uniform(0, 2 * np.pi, 50)
    c, r = G.min_enclosing_ball(np.column_stack([np.cos(t), np.sin(t)]) + [2.0, 1.0])
    assert r == pytest.approx(1.0, abs=1e-3)
