"""The remaining numba kernels against their naive twins (tests/naive.py) on random small inputs.

Broad phase (cell list + Verlet list) against all pairs and all images; the level-set lookup and
gradient against the multilinear interpolant written as a sum over cell corners; the contact
stress sum, the Verlet-list validity test, the step's matrix exponentials, the rotation matrices
of grain orientations, the surface-node sampling and the minimal enclosing ball against their
definitions. Seeded numpy draws: the same cases every run.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.linalg import expm as scipy_expm

from rve.engine.integrate import affine_maps, expm, quat_to_matrix, rotations_2d
from rve.engine.neighbors import build_verlet
from rve.engine.step import branch_force_sum, must_rebuild
from rve.geometry import LevelSet
from rve.geometry.nodes import _farthest_points
from rve.grains import min_enclosing_ball

import naive

SEEDS = range(6)


def random_cell(rng, dim):
    """A sheared, stretched cell matrix (columns the cell vectors) a few diameters wide."""
    h = np.diag(rng.uniform(3.0, 5.0, dim))
    h += np.triu(rng.uniform(-0.8, 0.8, (dim, dim)), 1)
    return h


@pytest.mark.parametrize("dim", [2, 3])
@pytest.mark.parametrize("periodic", ["all", "none", "mixed"])
@pytest.mark.parametrize("seed", SEEDS)
def test_verlet_list_is_every_pair_within_the_cutoff(dim, periodic, seed):
    """The same set of (i, j, S) as all pairs x all images, each once, in (i, then j) order per grain;
    polydisperse radii, a skew cell; walled axes (S = 0) with positions measured from the box corner."""
    rng = np.random.default_rng(100 * dim + seed)
    n = int(rng.integers(2, 40))
    h = random_cell(rng, dim)
    per = {"all": [True] * dim, "none": [False] * dim, "mixed": [True] + [False] * (dim - 1)}[periodic]
    if not all(per):
        h = np.diag(np.diag(h))  # a walled box is axis-aligned
    pos = rng.uniform(0, 1, (n, dim)) @ h.T
    radius = rng.uniform(0.2, 0.6, n)
    skin = float(rng.uniform(0.0, 0.3))
    cutoff = 2 * radius.max() + skin
    # the draw keeps every periodic width above the cutoff (diagonal >= 3 > 2 * 0.6 + 0.3)
    assert all(np.diag(h)[a] > cutoff for a in range(dim) if per[a])
    pi, pj, ps = build_verlet(pos, radius, h, per, skin)
    got = [(int(i), int(j), tuple(int(x) for x in s)) for i, j, s in zip(pi, pj, ps)]
    ref = naive.verlet_pairs(pos, radius, h, per, skin)
    assert len(got) == len(set(got))  # no pair twice
    assert set(got) == ref
    assert list(pi) == sorted(pi) and np.all(pi < pj)


@pytest.mark.parametrize("dim", [2, 3])
@pytest.mark.parametrize("dtype", [np.float64, np.float32])
def test_levelset_lookup_and_gradient_are_the_multilinear_interpolant(dim, dtype):
    """Random grids and points inside, on the far faces and outside: value and gradient equal the
    corner-sum interpolant (to round-off in the grid's precision); outside, (OUTSIDE, 0)."""
    rng = np.random.default_rng(7 + dim)
    for _ in range(5):
        shape = tuple(int(k) for k in rng.integers(2, 7, dim))
        phi = rng.normal(size=shape).astype(dtype)
        origin, g = rng.normal(size=dim), float(rng.uniform(0.1, 2.0))
        ls = LevelSet(phi, origin, g)
        ext = (np.array(shape) - 1) * g
        pts = origin + rng.uniform(-0.2, 1.2, (60, dim)) * ext
        pts[:5] = origin + ext * rng.integers(0, 2, (5, dim))  # grid corners, the far faces included
        val, grad = ls.evaluate(pts)
        for p, v, gr in zip(pts, val, grad):
            rv, rg = naive.multilinear(phi.astype(np.float64), origin, g, p)
            if v == 1.0e30:
                assert rv == 1.0e30 and np.all(gr == 0.0) and np.all(rg == 0.0)
                continue
            # the kernel differences float32 grid values in float32: a few of its epsilons
            eps = 4 * float(np.finfo(dtype).eps) * float(np.abs(phi).max())
            assert v == pytest.approx(rv, rel=1e-12, abs=eps)
            np.testing.assert_allclose(gr, rg, rtol=1e-12, atol=eps / g)
        assert np.any(val == 1.0e30) and np.any(val < 1.0e30)  # both inside and outside were drawn


@pytest.mark.parametrize("dim", [2, 3])
def test_branch_force_sum_is_the_sum_of_outer_products(dim):
    rng = np.random.default_rng(11 * dim)
    for _ in range(5):
        n, m = 12, 30
        pos = rng.normal(size=(n, dim))
        pi, pj = rng.integers(0, n, m), rng.integers(0, n, m)
        ps = np.zeros((m, 3), np.int8)
        ps[:, :dim] = rng.integers(-1, 2, (m, dim))
        h = random_cell(rng, dim)
        f = rng.normal(size=(m, dim))
        nc = rng.integers(-1, 3, m)  # pairs out of contact (nc <= 0) do not count
        got = branch_force_sum(pos, pi, pj, ps, h, f, nc)
        np.testing.assert_allclose(
            got, naive.branch_force_sum(pos, pi, pj, ps, h, f, nc), rtol=1e-13, atol=1e-13
        )


@pytest.mark.parametrize("dim", [2, 3])
def test_rebuild_criterion_is_the_definition(dim):
    """Random displacements and cell deformations around the threshold: the same verdict."""
    rng = np.random.default_rng(3 + dim)
    verdicts = set()
    for _ in range(200):
        n = 10
        h0 = random_cell(rng, dim)
        x0 = rng.uniform(0, 1, (n, dim)) @ h0.T
        F = np.eye(dim) + rng.normal(scale=10 ** rng.uniform(-4, -1.5), size=(dim, dim))
        x = x0 @ F.T + rng.normal(scale=10 ** rng.uniform(-3, -1), size=(n, dim))
        h = F @ h0
        skin, cutoff = 0.1, 1.2
        got = bool(must_rebuild(x, x0, h, np.linalg.inv(h0), skin, cutoff))
        assert got == naive.must_rebuild(x, x0, h, h0, skin, cutoff)
        verdicts.add(got)
    assert verdicts == {True, False}  # both sides of the threshold were drawn


@pytest.mark.parametrize("dim", [2, 3])
def test_step_maps_are_matrix_exponentials(dim):
    """F = exp(L dt), R = exp(W dt) against scipy's expm, |L dt| from 1e-6 to 3 (squarings taken)."""
    rng = np.random.default_rng(5 + dim)
    for scale in (1e-6, 1e-3, 0.1, 1.0, 3.0):
        L = rng.normal(scale=scale, size=(dim, dim))
        out = np.empty((dim, dim))
        expm(L, out)
        np.testing.assert_allclose(out, scipy_expm(L), rtol=1e-12, atol=1e-14)
        F, R = np.empty((dim, dim)), np.empty((dim, dim))
        affine_maps(L, 0.5, F, R)
        np.testing.assert_allclose(F, scipy_expm(0.5 * L), rtol=1e-12, atol=1e-14)
        np.testing.assert_allclose(R, scipy_expm(0.25 * (L - L.T)), rtol=1e-12, atol=1e-14)
        np.testing.assert_allclose(R @ R.T, np.eye(dim), atol=1e-13)


def test_orientation_rotations():
    rng = np.random.default_rng(9)
    ang = rng.uniform(-10, 10, (20, 1))
    rot = np.empty((20, 2, 2))
    rotations_2d(ang, rot)
    for a, r in zip(ang[:, 0], rot):
        np.testing.assert_allclose(r, naive.rotation_2d(a), atol=1e-15)
    q = rng.normal(size=(20, 4))
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    for qq, r in zip(q, quat_to_matrix(q)):
        np.testing.assert_allclose(r, naive.rotation_of_quaternion(qq), atol=1e-14)


@pytest.mark.parametrize("dim", [2, 3])
def test_farthest_point_sampling_is_the_greedy_definition(dim):
    rng = np.random.default_rng(21 + dim)
    for _ in range(8):
        m = int(rng.integers(5, 80))
        cand = rng.normal(size=(m, dim))
        n_vert = int(rng.integers(1, m + 1))
        first = int(rng.integers(0, n_vert))
        radius = float(rng.uniform(0.05, 1.5))
        out = np.empty(m + 1, np.int64)
        count = _farthest_points(cand, n_vert, first, radius, out)
        assert list(out[:count]) == naive.farthest_points(cand, n_vert, first, radius)


@pytest.mark.parametrize("dim", [2, 3])
def test_min_enclosing_ball_is_the_brute_force_ball(dim):
    """Welzl's ball against the smallest of all balls through 2 .. dim+1 of the points that hold them all."""
    rng = np.random.default_rng(31 + dim)
    for _ in range(6):
        p = rng.normal(size=(int(rng.integers(2, 11 if dim == 3 else 15)), dim)) * rng.uniform(0.5, 2, dim)
        c, r = min_enclosing_ball(p)
        rc, rr = naive.min_ball_brute(p)
        assert r == pytest.approx(rr, rel=1e-9)
        np.testing.assert_allclose(c, rc, atol=1e-8 * rr)
