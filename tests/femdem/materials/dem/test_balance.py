"""The assignment of RVEs to ranks (femdem/materials/dem/balance.py): a pure function of costs,
checked against the brute-force optimum (every assignment enumerated) on small cases."""

import itertools

import numpy as np
import pytest

from femdem.materials.dem.balance import GRAHAM_BOUND, _lpt, assign, imbalance, rank_loads


def brute_force(costs, home, n_ranks, movable):
    """The smallest largest load over every assignment of the movable points (pinned at home)."""
    idx = np.flatnonzero(movable)
    best = np.inf
    for choice in itertools.product(range(n_ranks), repeat=idx.size):
        host = np.array(home)
        host[idx] = choice
        best = min(best, rank_loads(costs, host, n_ranks).max())
    return best


def test_loads_and_imbalance_by_hand():
    assert rank_loads([3, 1, 2], [0, 1, 0], 3).tolist() == [5.0, 1.0, 0.0]
    assert imbalance([6.0, 2.0]) == pytest.approx(1.5)
    assert imbalance([0.0, 0.0]) == 1.0


def test_swaps_find_the_optimum_where_lpt_does_not():
    # LPT: 3 | 3, 2 | 2, 2 -> {3,2,2} = 7 vs {3,2} = 5; the optimum is 6 (3+3 | 2+2+2)
    costs = np.array([3.0, 3.0, 2.0, 2.0, 2.0])
    home = np.zeros(5, dtype=int)
    movable = np.ones(5, bool)
    capable = np.ones(2, bool)
    _, lpt_loads = _lpt(costs, home, 2, movable, capable)
    assert lpt_loads.max() == 7.0
    host = assign(costs, home, 2)
    assert rank_loads(costs, host, 2).max() == 6.0 == brute_force(costs, home, 2, movable)


@pytest.mark.parametrize("n_ranks", [2, 3])
def test_within_graham_bound_of_the_brute_force_optimum(n_ranks):
    rng = np.random.default_rng(13)
    for _ in range(60):
        n = int(rng.integers(1, 8 if n_ranks == 2 else 7))
        costs = rng.integers(0, 400, size=n).astype(float)
        home = rng.integers(0, n_ranks, size=n)
        movable = rng.random(n) > 0.2
        host = assign(costs, home, n_ranks, movable=movable)
        assert np.all(host[~movable] == home[~movable])  # pinned points stay at home
        got = rank_loads(costs, host, n_ranks).max()
        opt = brute_force(costs, home, n_ranks, movable)
        # no assignment beats the optimum; LPT's bound holds with pinned points taken as
        # preloads only when none is pinned, so the bound is asserted for those cases
        assert got >= opt
        if movable.all():
            assert got <= GRAHAM_BOUND(n_ranks) * opt + 1e-9


def test_deterministic_and_keeps_a_balanced_assignment():
    costs = np.array([5.0, 5.0, 5.0, 5.0])
    home = np.array([0, 0, 1, 1])
    # already balanced: nothing moves
    assert assign(costs, home, 2).tolist() == home.tolist()
    # out of balance: the same answer every time, and a rank that can host no foreign point
    # gets none
    costs = np.array([9.0, 1.0, 1.0, 1.0, 8.0])
    home = np.array([0, 0, 0, 0, 0])
    a = assign(costs, home, 3, capable=np.array([True, True, False]))
    assert a.tolist() == assign(costs, home, 3, capable=np.array([True, True, False])).tolist()
    assert not np.any(a == 2)
    assert rank_loads(costs, a, 3).max() == 10.0  # {9, 1} | {8, 1, 1}


@pytest.mark.parametrize("tangent_update", ["none", "broyden"])
def test_a_moved_rve_continues_bit_for_bit(tangent_update):
    """What a move sends (DEMModel._pack) loaded into another rank's empty record (_new_record,
    _unpack) continues as the RVE that stayed: the same stress and tangent, bit for bit."""
    from femdem.materials import create, validate
    from femdem.materials.base import PointContext

    params = {
        "n_grains": 16,
        "d_min": 0.8,
        "d_max": 1.2,
        "kn": 1e6,
        "kt": 1e6,
        "mu": 0.5,
        "pressure": 1e4,
        "density": 1000.0,
        "steps_per_increment": 20,
        "tangent_update": tangent_update,
    }
    m = create("dem", 2, 2, validate("dem", params, "materials.sand"), PointContext.empty())
    de = np.array([[-2e-4, 1e-4, 5e-5], [1e-4, -3e-4, 0.0]])
    for _ in range(2):
        m.update(de)
        m.commit()
    moved = m._new_record()
    m._unpack(moved, m._pack(m.points[0]))
    stayed = m.points[0]
    for k in range(2):  # two Newton iterates of the next step, then a rollback and one more
        d = de[0] * (1.0 + 0.3 * k)
        sa, ta = m._compute_jobs([(stayed, d)])[0]
        sb, tb = m._compute_jobs([(moved, d)])[0]
        np.testing.assert_array_equal(sa, sb)
        np.testing.assert_array_equal(ta, tb)
    stayed.rollback()
    moved.rollback()
    sa, ta = m._compute_jobs([(stayed, 0.5 * de[0])])[0]
    sb, tb = m._compute_jobs([(moved, 0.5 * de[0])])[0]
    np.testing.assert_array_equal(sa, sb)
    np.testing.assert_array_equal(ta, tb)
    assert moved.last_cost == stayed.last_cost > 0
