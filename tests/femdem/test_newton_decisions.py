"""The Newton increment's decisions (femdem.newton) as pure functions of the residual history,
against cases derived by hand; no DOLFINx."""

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
        cut_factor=0.5,
        min_load_increment=1e-6,
    )
    base.update(kw)
    return SimpleNamespace(**base)


def test_tolerances_take_the_largest_reference_force():
    # F_ref = max(5, 10, 2) = 10; tol = max(1e-12, 1e-2 * 10) = 0.1; noise_tol = max(0.1, 0.05*10)
    t = newton.tolerances(5.0, 10.0, 2.0, _opts(noise_rtol=0.05))
    assert (t.f_ref, t.tol, t.noise_tol) == (10.0, 0.1, 0.5)
    # noise floor off: the noise tolerance is the tolerance
    t = newton.tolerances(5.0, 10.0, 2.0, _opts())
    assert t.noise_tol == t.tol == 0.1
    # a vanishing reference: the absolute tolerance rules
    assert newton.tolerances(0.0, 0.0, 0.0, _opts(atol=1e-9)).tol == 1e-9
    assert Tolerances(0.0, 1e-9, 1e-9).ratio(3.0) == 0.0


def test_best_residual_and_trailing_growth():
    # r_0 (the predictor) never counts as an iterate; non-finite iterates are skipped
    assert newton.best_residual([0.1, 5.0, 3.0, math.nan, 4.0]) == 3.0
    assert newton.best_residual([0.1]) == math.inf
    assert newton.trailing_growth([5.0, 6.0, 4.0, 4.5, 4.6, 7.0]) == 3
    assert newton.trailing_growth([5.0, 6.0, 4.0]) == 0
    assert newton.trailing_growth([5.0, 5.0]) == 0  # equal is not growth


T = Tolerances(f_ref=100.0, tol=1.0, noise_tol=5.0)


@pytest.mark.parametrize(
    "res, kw, action, words",
    [
        ([100.0, 0.5], {}, "converged", ""),
        ([100.0, 1.0], {}, "converged", ""),  # r <= tol, boundary included
        ([100.0, 20.0], {}, "continue", ""),
        ([100.0, math.inf], {}, "fail", "non-finite"),
        ([100.0, 2e8], {}, "fail", "residual growth"),  # > 1e6 x F_ref
        # three consecutive increases (20 -> 30 -> 40 -> 50) with growth_limit 3
        ([100.0, 20.0, 30.0, 40.0, 50.0], {}, "fail", "grew in 3"),
        ([100.0, 20.0, 30.0, 40.0], {}, "continue", ""),
        # iteration limit: the 3rd iterate with max_iterations = 3
        ([100.0, 50.0, 20.0, 10.0], {"max_iterations": 3}, "fail", "max_iterations = 3"),
        # noise floor on: best 4.0 <= 5.0, then 3.9 > 0.7 x 4.0 = 2.8: stalled -> accepted
        ([100.0, 4.0, 3.9], {"noise_rtol": 0.05}, "noise", "stalled"),
        # contracting fast enough (2.0 <= 0.7 x 4.0): go on
        ([100.0, 4.0, 2.0], {"noise_rtol": 0.05}, "continue", ""),
        # best 6.0 > noise_tol: a stall does not count, and a growth failure stays a failure
        ([100.0, 6.0, 5.9], {"noise_rtol": 0.05}, "continue", ""),
        ([100.0, 6.0, 7.0, 8.0, 9.0], {"noise_rtol": 0.05}, "fail", "grew in 3"),
        # a growth failure cannot reach the noise floor: an increase is a stall first (ratio <= 1)
        ([100.0, 4.5, 4.0, 4.2], {"noise_rtol": 0.05, "growth_limit": 1}, "noise", "stalled"),
        ([100.0, 4.5, 4.0, 4.2], {"growth_limit": 1}, "fail", "grew in 1"),
        # the iteration limit after an iterate inside the noise tolerance: accepted at the noise floor
        ([100.0, 10.0, 4.0, 2.0], {"noise_rtol": 0.05, "max_iterations": 3}, "noise", "max_iterations"),
        ([100.0, 10.0, 4.0, 2.0], {"max_iterations": 3}, "fail", "max_iterations"),
    ],
)
def test_after_iterate(res, kw, action, words):
    d = newton.after_iterate(res, T, _opts(**kw))
    assert d.action == action
    assert words in d.reason


def test_on_failure_uses_the_best_iterate_not_the_last():
    o = _opts(noise_rtol=0.05)
    assert newton.on_failure([100.0, 3.0, 50.0], T, o, "x").action == "noise"
    assert newton.on_failure([100.0, 6.0, 50.0], T, o, "x").action == "fail"
    # no iterate yet (the linear solver failed on the first): nothing to accept
    assert newton.on_failure([1.0], T, o, "x").action == "fail"


def test_load_increment_control():
    o = _opts(growth_factor=2.0, cut_factor=0.25, min_load_increment=1e-3)
    assert newton.first_increment(None, 0.1) == 0.1
    assert newton.first_increment(0.02, 0.1) == 0.02
    assert newton.first_increment(0.5, 0.1) == 0.1
    assert newton.after_attempt(0.02, True, o) == (0.04, False)
    assert newton.after_attempt(0.02, False, o) == (0.005, False)
    assert newton.after_attempt(0.002, False, o) == (0.0005, True)  # below 1e-3: give up
    # substeps: from 0.3 towards 0.5 by 0.15 -> 0.45; by 0.2 (the rest, within round-off) -> 0.5
    assert newton.next_load(0.3, 0.5, 0.15) == pytest.approx(0.45)
    assert newton.next_load(0.3, 0.5, 0.2) == 0.5
    assert newton.next_load(0.5, 0.5, 0.1) is None
    # unloading: the sign of the remaining load
    assert newton.next_load(0.5, 0.0, 0.1) == pytest.approx(0.4)


def test_safeguards_of_one_iterate():
    # the previous iterate is kept from the second iterate on, when a safeguard may shorten it
    on = _opts(line_search=False, max_strain_correction=1e-3)
    assert not newton.keeps_previous(1, on) and newton.keeps_previous(2, on)
    assert newton.keeps_previous(2, _opts(line_search=True, max_strain_correction=0.0))
    assert not newton.keeps_previous(5, _opts(line_search=False, max_strain_correction=0.0))
    # trust region 1e-3: a change of 4e-3 is scaled by 1/4; 1e-3 itself is inside
    assert newton.trust_scale(4e-3, 1e-3) == 0.25
    assert newton.trust_scale(1e-3, 1e-3) is None and newton.trust_scale(0.0, 1e-3) is None
    # line search with 2 halvings at most: halve while r >= r_prev (a NaN or inf included)
    ls = _opts(line_search_max=2)
    assert newton.backtrack(5.0, 4.0, 0, ls) and newton.backtrack(4.0, 4.0, 1, ls)
    assert newton.backtrack(math.nan, 4.0, 0, ls) and newton.backtrack(math.inf, 4.0, 1, ls)
    assert not newton.backtrack(3.9, 4.0, 0, ls)  # lower: accepted
    assert not newton.backtrack(5.0, 4.0, 2, ls)  # no halving left


def test_noise_floor_best_iterate():
    assert newton.is_new_best(2.0, 3.0, _opts(noise_rtol=0.05))
    assert not newton.is_new_best(3.0, 3.0, _opts(noise_rtol=0.05))  # equal: the first one stays
    assert not newton.is_new_best(2.0, 3.0, _opts())  # noise floor off: nothing is kept
    # T.noise_tol = 5: the re-evaluated best iterate is accepted at 5 and below, not above, not NaN
    assert newton.accepts_best(5.0, T) and newton.accepts_best(0.1, T)
    assert not newton.accepts_best(5.0001, T) and not newton.accepts_best(math.nan, T)
