"""The nonlocal average of the strain increment (femdem/fe/nonlocal_average.py) against analytic
references: the Gaussian weight's integral 2 pi l^2, a constant reproduced everywhere, a linear
field reproduced in the interior, the identity as l -> 0; the scene knob and its bad input."""

import math

import numpy as np
import pytest

from femdem.fe.nonlocal_average import CUTOFF, NonlocalAverage, gaussian_weight
from femdem.scene import load_scene
from femdem.validate import SceneError


def gauss_grid(nx, ny, h):
    """The 2 x 2 Gauss points of an nx x ny grid of h x h squares, their weights (h^2 / 4), ids."""
    g = (0.5 - 0.5 / math.sqrt(3.0), 0.5 + 0.5 / math.sqrt(3.0))
    pts = [((i + a) * h, (j + b) * h) for j in range(ny) for i in range(nx) for b in g for a in g]
    x = np.array(pts)
    return x, np.full(len(x), h * h / 4), np.arange(len(x))


H = 1.0
X, WQ, IDS = gauss_grid(30, 30, H)
L = 1.5 * H  # the internal length: 1.5 cells


def interior(x, length, size=30 * H):
    far = CUTOFF * length
    return np.all((x > far) & (x < size - far), axis=1)


def test_gaussian_weight_integrates_to_2_pi_l2():
    # int_R2 exp(-r^2 / 2 l^2) dA = 2 pi l^2; cut at CUTOFF l it is 2 pi l^2 (1 - exp(-CUTOFF^2 / 2))
    inside = np.flatnonzero(interior(X, L))
    exact = 2 * math.pi * L**2 * (1 - math.exp(-0.5 * CUTOFF**2))
    for i in inside[:: max(1, inside.size // 7)]:
        r = np.linalg.norm(X - X[i], axis=1)
        s = float(np.sum(gaussian_weight(r, L) * WQ))
        # the composite Gauss rule of a smooth integrand over cells 1 / 1.5 of l: far below 1e-4
        assert abs(s - exact) < 1e-4 * exact, (i, s, exact)
    assert gaussian_weight(np.array([CUTOFF * L * 1.0001]), L)[0] == 0.0


def test_rows_sum_to_one_and_a_constant_is_reproduced_everywhere():
    avg = NonlocalAverage(X, WQ, IDS, L)
    rows = np.asarray(avg.W.sum(axis=1)).ravel()
    np.testing.assert_allclose(rows, 1.0, rtol=0, atol=1e-14)
    assert avg.W.min() >= 0.0
    c = np.tile([1e-3, -2e-3, 5e-4], (len(X), 1))
    np.testing.assert_allclose(avg.apply(c), c, rtol=1e-13, atol=0)


def test_a_linear_field_is_reproduced_in_the_interior_not_at_the_boundary():
    avg = NonlocalAverage(X, WQ, IDS, L)
    f = np.stack([0.2 + 3.0 * X[:, 0] - 1.0 * X[:, 1], 2.0 * X[:, 1]], axis=1)
    out = avg.apply(f)
    inside = interior(X, L)
    assert inside.sum() > 50
    # symmetric weight: the first moment vanishes up to the Gauss rule's error (as above, < 1e-4
    # of the weight's integral, times the field's change over l: |grad f| l = 3 x 1.5); a wrong
    # point weight or coordinate would shift the average by a fraction of a cell, |grad f| h ~ 3
    err = np.abs(out[inside] - f[inside]).max()
    assert err < 1e-4 * 3.0 * L, err
    # at a corner the neighbourhood is one-sided: the average is pulled inward by about l
    # (the half-Gaussian's mean offset sqrt(2 / pi) l in each direction), far above that error
    corner = np.argmin(X.sum(axis=1))
    shift = f[corner, 0] - out[corner, 0]
    assert abs(shift) > 0.5 * math.sqrt(2 / math.pi) * L


def test_vanishing_length_is_the_identity():
    avg = NonlocalAverage(X, WQ, IDS, 1e-3 * H)
    assert avg.neighbours == 1.0
    f = np.random.default_rng(1).normal(size=(len(X), 3))
    np.testing.assert_array_equal(avg.apply(f), f)


def test_result_does_not_depend_on_the_order_of_the_points():
    perm = np.random.default_rng(2).permutation(len(X))
    f = np.random.default_rng(3).normal(size=(len(X), 3))
    a = NonlocalAverage(X, WQ, IDS, L).apply(f)
    b = NonlocalAverage(X[perm], WQ[perm], IDS[perm], L).apply(f[perm])
    np.testing.assert_array_equal(b, a[perm])


@pytest.mark.parametrize("bad", [0.0, -1.0, math.nan, math.inf])
def test_bad_length_is_refused(bad):
    with pytest.raises(ValueError, match="nonlocal length"):
        NonlocalAverage(X[:4], WQ[:4], IDS[:4], bad)


def test_duplicate_ids_are_refused():
    with pytest.raises(ValueError, match="not unique"):
        NonlocalAverage(X[:4], WQ[:4], np.array([0, 1, 1, 2]), L)


def _scene(nonlocal_length):
    return {
        "scene": {"name": "nl"},
        "mesh": {"kind": "rectangle", "min": [0, 0], "max": [1, 2], "cells": [2, 4]},
        "materials": {"m": {"model": "linear_elastic", "E": 1.0, "nu": 0.3}},
        "regions": [{"name": "all", "material": "m"}],
        "bcs": [{"type": "platen", "side": "bottom", "displacement": 0.0}],
        "solver": {"nonlocal_length": nonlocal_length},
    }


def test_scene_knob_default_off_and_bad_value_message():
    assert load_scene({**_scene(0.0), "solver": {}}).solver.nonlocal_length == 0.0
    assert load_scene(_scene(0.25)).solver.nonlocal_length == 0.25
    for bad in (-0.1, "big", math.nan):
        with pytest.raises(SceneError) as e:
            load_scene(_scene(bad))
        assert str(e.value).startswith(f"solver.nonlocal_length = {bad!r}; allowed: a finite number >= 0")
