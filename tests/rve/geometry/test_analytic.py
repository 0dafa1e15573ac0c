"""Analytic level sets (rve.geometry.analytic, grid): exact distances against closed forms (App. B.1)."""

import numpy as np
import pytest

from rve import geometry
from rve.geometry import LevelSet

from distance_references import box_sdf, grid_points, polygon_reference_sdf, rotation


def test_grid_margin_and_spacing():
    ls = geometry.disc(0.5, cells_across=40, margin=3)
    assert ls.spacing == pytest.approx(1.0 / 40)
    pts = ls.grid_points()
    for axis in pts:  # the grid reaches margin cells beyond the disc and is centred on it
        assert axis[0] <= -0.5 - 3 * ls.spacing + 1e-12
        assert axis[-1] >= 0.5 + 3 * ls.spacing - 1e-12
        assert axis[0] == pytest.approx(-axis[-1])
    ls2 = geometry.ellipse(2.0, 1.0, spacing=0.1, margin=5)
    assert ls2.spacing == 0.1
    assert ls2.grid_points()[1][-1] >= 1.0 + 5 * 0.1 - 1e-12


def test_disc_and_sphere_are_exact_distances():
    ls = geometry.disc(1.3, cells_across=30)
    x = grid_points(ls)
    np.testing.assert_allclose(ls.phi.ravel(), np.linalg.norm(x, axis=1) - 1.3, atol=1e-12)
    ls3 = geometry.sphere(0.7, cells_across=20)
    x3 = grid_points(ls3)
    np.testing.assert_allclose(ls3.phi.ravel(), np.linalg.norm(x3, axis=1) - 0.7, atol=1e-12)
    assert ls.phi.dtype == np.float64


def test_rounded_polygon_square_is_exact():
    """Square [-1, 1]^2 given by vertices, rounded by r: the rounded-box distance."""
    r = 0.25
    verts = [[-1, -1], [1, -1], [1, 1], [-1, 1]]
    ls = geometry.rounded_polygon(verts, r, cells_across=30)
    x = grid_points(ls)
    np.testing.assert_allclose(ls.phi.ravel(), box_sdf(x, np.array([1.0, 1.0]), r), atol=1e-12)
    # clockwise order gives the same level set
    ls_cw = geometry.rounded_polygon(verts[::-1], r, cells_across=30)
    np.testing.assert_allclose(ls_cw.phi, ls.phi, atol=1e-12)


@pytest.mark.parametrize(
    "polygon, r",
    [((6, 1.0), 0.1), ([[0, 0], [2, 0], [2, 1], [1, 0.4], [0, 1]], 0.0)],
    ids=["regular-hexagon-rounded", "nonconvex-sharp"],
)
def test_polygon_distance_against_dense_boundary_samples(polygon, r):
    ls = geometry.rounded_polygon(polygon, r, cells_across=25)
    if isinstance(polygon, tuple):
        t = 2 * np.pi * np.arange(6) / 6
        verts = np.stack([np.cos(t), np.sin(t)], 1)
    else:
        verts = np.asarray(polygon, dtype=float)
    x = grid_points(ls)
    ref = polygon_reference_sdf(verts, x) - r
    assert np.max(np.abs(ls.phi.ravel() - ref)) < 2e-3  # sample spacing <= 1e-3


def test_rounded_polyhedron_rotated_box_is_exact():
    """Convex hull of a rotated box's corners, rounded by r: rounded-box distance (faces,
    edges and corners of the exact polytope distance)."""
    half = np.array([1.0, 0.6, 0.4])
    r = 0.15
    q = rotation((0.3, -0.5, 0.8))
    corners = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)])
    ls = geometry.rounded_polyhedron((corners * half) @ q.T, r, cells_across=16)
    x = grid_points(ls)
    np.testing.assert_allclose(ls.phi.ravel(), box_sdf(x @ q, half, r), atol=1e-12)


@pytest.mark.parametrize(
    "call, word",
    [
        (lambda: geometry.disc(-1.0), "radius"),
        (lambda: geometry.disc(1.0, cells_across=2), "cells_across"),
        (lambda: geometry.disc(1.0, margin=0), "margin"),
        (lambda: geometry.sphere(1.0, spacing=0.0), "spacing"),
        (lambda: geometry.ellipse(1.0, float("nan")), "b"),
        (lambda: geometry.superellipse(1.0, 1.0, 0.5), "n"),
        (lambda: geometry.superquadric(1, 1, 1, 2.5, 1), "e1"),
        (lambda: geometry.rounded_polygon([[0, 0], [1, 0]], 0.1), "polygon"),
        (lambda: geometry.rounded_polygon([[0, 0], [1, 1], [1, 0], [0, 1]], 0.1), "polygon"),
        (lambda: geometry.rounded_polygon((2, 1.0), 0.1), "n_sides"),
        (lambda: geometry.rounded_polygon((5, 1.0), -0.1), "corner_radius"),
        (lambda: geometry.rounded_polyhedron(np.zeros((5, 3)), 0.1), "vertices"),
        (lambda: geometry.disc(1.0, dtype=np.int32), "dtype"),
        (lambda: geometry.from_image(np.zeros((5, 5, 5), bool)), "mask"),
        (lambda: geometry.from_image(np.zeros((5, 5), bool)), "mask"),
        (lambda: geometry.from_voxels(np.ones((4, 4, 4)), smooth=-1.0), "smooth"),
        (lambda: geometry.from_voxels(np.ones((4, 4, 4)), compensate_shrinkage=1), "compensate"),
        (lambda: geometry.reinitialize(np.zeros((4, 4))), "levelset"),
        (lambda: geometry.reinitialize(LevelSet(np.ones((4, 4)), (0, 0), 1.0)), "levelset"),
        (lambda: geometry.reinitialize(geometry.disc(1.0, cells_across=8), order=2), "order"),
    ],
)
def test_bad_inputs_name_the_parameter(call, word):
    with pytest.raises(ValueError, match=word):
        call()


def test_float32_knob():
    ls = geometry.ellipsoid(1.0, 0.8, 0.6, cells_across=12, dtype=np.float32)
    assert ls.phi.dtype == np.float32
    ls64 = geometry.ellipsoid(1.0, 0.8, 0.6, cells_across=12)
    np.testing.assert_allclose(ls.phi, ls64.phi, atol=1e-6)
