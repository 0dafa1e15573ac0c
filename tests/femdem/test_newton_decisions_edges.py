"""femdem.newton's decisions at the edges of their conditions (the boundary values included or
not, each reference force, the first iterate's growth, the load factor's round-off), worked out by
hand; complements tests/femdem/test_newton_decisions.py (found by mutation testing, docs/testing.md)."""

import math
from types import SimpleNamespace

import pytest

from femdem import newton
from femdem.newton import Tolerances


def _opts(**kw):
    base = dict(
        atol=1e-12,
        rtol=1e-2,
        noise_rtol=0.0,
        divergence_factor=1e6,
        stagnation_ratio=0.7,
        growth_limit=3,
        max_iterations=15,
        growth_factor=2.0,
        cut_factor=0.25,
        min_load_increment=1e-3,
    )
    base.update(kw)
    return SimpleNamespace(**base)


T = Tolerances(f_ref=100.0, tol=1.0, noise_tol=5.0)


def test_each_reference_force_can_be_the_largest():
    assert newton.tolerances(10.0, 1.0, 2.0, _opts()).f_ref == 10.0
    assert newton.tolerances(1.0, 10.0, 2.0, _opts()).f_ref == 10.0
    assert newton.tolerances(1.0, 2.0, 10.0, _opts()).f_ref == 10.0


def test_ratio():
    assert Tolerances(0.5, 1e-3, 1e-3).ratio(0.25) == 0.5
    assert Tolerances(4.0, 1e-3, 1e-3).ratio(1.0) == 0.25


def test_trailing_growth_counts_the_first_iterate():
    assert newton.trailing_growth([1.0, 2.0]) == 1
    assert newton.trailing_growth([1.0, 2.0, 3.0]) == 2


def test_give_up_only_below_the_minimum_increment():
    o = _opts()
    assert newton.after_attempt(0.004, False, o) == (0.001, False)  # exactly the minimum: go on


def test_after_iterate_edges():
    o = _opts(noise_rtol=0.05)
    # the iteration count is the number of iterates: 2 of 3 allowed
    assert newton.after_iterate([100.0, 50.0, 20.0], T, _opts(max_iterations=3)).action == "continue"
    # a non-finite iterate after one inside the noise tolerance: accepted at the noise floor
    d = newton.after_iterate([100.0, 4.0, math.inf], T, o)
    assert d.action == "noise" and d.reason == "non-finite residual"
    # divergence is measured against divergence_factor x F_ref (1e8 here), not / F_ref
    assert newton.after_iterate([100.0, 20.0, 2e5], T, _opts()).action == "continue"
    d = newton.after_iterate([100.0, 20.0, 2e8], T, _opts())
    assert d.action == "fail" and "F_ref = 1.000e+08" in d.reason
    # the noise tolerance is inclusive; the stagnation ratio is a strict bound (3.5 = 0.7 x 5 is progress)
    assert newton.after_iterate([100.0, 5.0, 4.9], T, o).action == "noise"
    assert newton.after_iterate([100.0, 5.0, 3.5], T, o).action == "continue"
    assert newton.on_failure([100.0, 5.0, 50.0], T, o, "x").action == "noise"
    # the stall test's noise bound is inclusive too: best iterate exactly 5 = noise_tol, then a rise
    d = newton.after_iterate([100.0, 5.0, 6.0], T, o)
    assert d.action == "noise" and d.reason.startswith("stalled")
    # divergence after an iterate inside the noise tolerance: accepted at the noise floor (the best
    # iterate, 4), as every failure is; without that iterate it fails
    d = newton.after_iterate([100.0, 4.0, 2e8], T, o)
    assert d.action == "noise" and d.reason.startswith("residual growth")
    assert newton.after_iterate([100.0, 20.0, 2e8], T, o).action == "fail"
    # the divergence bound itself is exclusive: |R| = divergence_factor x F_ref exactly continues
    assert newton.after_iterate([100.0, 20.0, 1e8], T, _opts()).action == "continue"


def test_next_load_round_off_and_the_last_substep():
    # the rest is below the substep: the target is reached, not overshot
    assert newton.next_load(0.3, 0.5, 0.3) == 0.5
    # a rest a hair above the substep (round-off, within 1e-12 of it) is the last substep
    sub = 0.2 * (1 - 1e-13)
    assert newton.next_load(0.3, 0.5, sub) == 0.5
    # done: within 1e-14 of the target, relative to max(1, |target|)
    assert newton.next_load(1000.0 - 5e-12, 1000.0, 0.1) is None
    assert newton.next_load(0.5 - 1.5e-14, 0.5, 0.1) == 0.5
    assert newton.next_load(0.5 - 1.5e-14, 0.5, 1e-15) == pytest.approx(0.5 - 1.4e-14, abs=1e-16)
