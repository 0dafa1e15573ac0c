"""The neighbour-list rebuild (issue 14, P1): the one-pass Verlet build and the compiled remap of
history and outputs (rve.engine.rebuild).

References: the two-pass build (count, then fill) for the list; a Python dictionary keyed by
(i, j, S + W_j - W_i) for what follows each pair through a wrap; for a whole run, the same
simulation with the rebuild's outputs thrown away (a fresh evaluation after every rebuild).
"""

import numpy as np
import pytest

from rve.engine import ContactLaw, PeriodicCell, Simulation, State, disc_bank, rebuild
from rve.engine import neighbors as nbr
from rve.engine.records import History, PairOut


def _packing(rng, dim, n):
    h = np.eye(dim) * (4.0 if dim == 2 else 3.0) + rng.normal(scale=0.3, size=(dim, dim))
    pos = rng.uniform(0, 1, (n, dim)) @ h.T
    radius = rng.uniform(0.2, 0.35, n)
    return pos, radius, h


@pytest.mark.parametrize("dim", [2, 3])
@pytest.mark.parametrize("cap", [1, 10_000])
def test_one_pass_build_is_the_two_pass_build(dim, cap):
    rng = np.random.default_rng([dim, cap])
    pos, radius, h = _packing(rng, dim, 60 if dim == 2 else 80)
    for periodic in ([True] * dim, [True] + [False] * (dim - 1)):
        two = nbr.build_verlet(pos, radius, h, periodic, 0.1)
        one = nbr.build_verlet(pos, radius, h, periodic, 0.1, capacity=cap)
        assert two[0].size > 20
        for a, b in zip(one, two):
            assert a.dtype == b.dtype and np.array_equal(a, b)


@pytest.mark.parametrize("dim", [2, 3])
def test_remap_follows_the_pairs_through_a_wrap(dim):
    rng = np.random.default_rng(dim + 10)
    n = 50
    pos, radius, h = _packing(rng, dim, n)
    per = [True] * dim
    opi, opj, ops = nbr.build_verlet(pos, radius, h, per, 0.2)
    P = opi.size
    cap = 2
    rdim = 1 if dim == 2 else 3
    old_h = History(rng.integers(0, 3, P), rng.integers(0, 9, (P, cap)), rng.normal(size=(P, cap, dim)))
    fields = dict(f=(dim,), ti=(rdim,), tj=(rdim,), cp=(dim,), nrm=(dim,), kn=(), kt=(), en=(), dmax=())
    old_o = {k: rng.normal(size=(P, *s)) for k, s in fields.items()}
    for k in ("nc", "nsl", "nchk"):
        old_o[k] = rng.integers(0, 2, P)
    # grains move a little, then are wrapped into the cell by whole cell vectors (as
    # Simulation._wrap does)
    pos2 = pos + rng.normal(scale=0.01, size=pos.shape)
    s = pos @ np.linalg.inv(h).T
    edge = s[:, 0] > 0.9  # grains near the face x = 1 cross it
    pos2[edge] += 0.15 * h[:, 0]
    W = np.zeros((n, 3), np.int64)
    W[:, :dim] = np.floor(pos2 @ np.linalg.inv(h).T).astype(np.int64)
    assert W.any()
    pos2 = pos2 - W[:, :dim] @ h.T
    pi, pj, ps = nbr.build_verlet(pos2, radius, h, per, 0.2)
    Q = pi.size
    new_h = History(np.zeros(Q, np.int64), np.zeros((Q, cap), np.int64), np.zeros((Q, cap, dim)))
    new_o = {k: np.zeros((Q, *v.shape[1:]), v.dtype) for k, v in old_o.items()}
    lost = rebuild.remap(opi, opj, ops, W, pi, pj, ps, old_h, new_h, PairOut(**old_o), PairOut(**new_o), h, n)
    # the reference: a dictionary of the old pairs by (i, j, S') with S' = S + W_j - W_i
    index = {}
    for p in range(P):
        s = tuple(int(v) for v in ops[p].astype(np.int64) + W[opj[p]] - W[opi[p]])
        index[(int(opi[p]), int(opj[p]), s)] = p
    hits = 0
    seen = set()
    for q in range(Q):
        p = index.get((int(pi[q]), int(pj[q]), tuple(int(v) for v in ps[q])))
        if p is None:
            assert new_h.n[q] == 0 and new_o["nc"][q] == 0 and not new_o["f"][q].any()
            continue
        hits += 1
        seen.add(p)
        assert new_h.n[q] == old_h.n[p]
        assert np.array_equal(new_h.key[q], old_h.key[p]) and np.array_equal(new_h.ft[q], old_h.ft[p])
        for k in old_o:
            if k == "cp":
                np.testing.assert_allclose(new_o[k][q], old_o[k][p] - h @ W[pi[q], :dim], atol=1e-12)
            else:
                assert np.array_equal(new_o[k][q], old_o[k][p]), k
    assert hits > P // 2
    assert lost == sum(1 for p in range(P) if old_o["nc"][p] > 0 and p not in seen)


def _sim(dim, seed):
    rng = np.random.default_rng(seed)
    k = 5 if dim == 2 else 4
    pos = np.indices((k,) * dim).reshape(dim, -1).T + 0.5 + rng.normal(scale=0.03, size=(k**dim, dim))
    law = ContactLaw("linear", kn=1e5, kt=6e4, mu=0.4, restitution=0.6)
    st = State.create(pos, law=law)
    st.vel[:] = rng.normal(scale=0.5, size=st.vel.shape)
    L = np.zeros((dim, dim))
    L[0, 1] = 0.5
    L[dim - 1, dim - 1] = -0.1
    cell = PeriodicCell(np.eye(dim) * k, L=L)
    r = rng.uniform(0.5, 0.56, k**dim)
    return Simulation(disc_bank(r, dim), st, law, cell=cell, dt=2e-4, skin=0.02, max_overlap=1.0)


@pytest.mark.parametrize("dim", [2, 3])
def test_a_rebuild_carries_history_and_outputs(dim):
    """Between steps of a sheared periodic cell, a rebuild carries every contact of the last
    evaluation (same pair of grains: force, normal, history) to the new list; the run's
    rebuilds happen by themselves too. (A reader after a rebuild still gets a fresh evaluation:
    Simulation._forces_evaluated is reset.)"""
    sim = _sim(dim, 4)
    sim.step(3)
    r0 = sim.n_rebuilds
    for _ in range(400):
        pi, pj, _ = sim._pairs
        o = sim._pout
        h = sim._hist[0]
        m = o["nc"] > 0
        before = {
            (int(i), int(j)): (f, nr, ft)
            for i, j, f, nr, ft in zip(pi[m], pj[m], o["f"][m], o["nrm"][m], h["ft"][m])
        }
        sim._rebuild()
        pi, pj, _ = sim._pairs
        o = sim._pout
        h = sim._hist[0]
        m = o["nc"] > 0
        after = {
            (int(i), int(j)): (f, nr, ft)
            for i, j, f, nr, ft in zip(pi[m], pj[m], o["f"][m], o["nrm"][m], h["ft"][m])
        }
        assert after.keys() == before.keys() and len(after) > 0
        for k in after:
            for a, b in zip(after[k], before[k]):
                assert np.array_equal(a, b)
        assert not sim._forces_evaluated
        sim.step(1)
        if sim.n_rebuilds > r0 + 3:
            break
    assert sim.n_rebuilds > r0 + 3  # the steps rebuilt by themselves too
