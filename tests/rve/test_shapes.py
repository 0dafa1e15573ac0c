"""Level-set construction (rve.shapes): exact distances, re-initialization, images (App. B.1)."""

import numpy as np
import pytest
from scipy.spatial import cKDTree
from skimage import measure

from rve import shapes
from rve.levelset import LevelSet


def grid_points(ls):
    return shapes._grid_coords(ls.origin, ls.shape, ls.spacing)


def grad_norm_on_grid(ls):
    """|grad phi| by central differences at the grid points."""
    gr = np.gradient(np.asarray(ls.phi, dtype=np.float64), ls.spacing)
    return np.sqrt(sum(q * q for q in gr))


def rotation(angle_xyz):
    ax, ay, az = angle_xyz
    rx = np.array([[1, 0, 0], [0, np.cos(ax), -np.sin(ax)], [0, np.sin(ax), np.cos(ax)]])
    ry = np.array([[np.cos(ay), 0, np.sin(ay)], [0, 1, 0], [-np.sin(ay), 0, np.cos(ay)]])
    rz = np.array([[np.cos(az), -np.sin(az), 0], [np.sin(az), np.cos(az), 0], [0, 0, 1]])
    return rz @ ry @ rx


def box_sdf(q, half, r):
    """Exact signed distance of a rounded box (box half-sides ``half`` Minkowski-summed with a
    ball of radius r) at points q given in the box frame."""
    d = np.abs(q) - half
    outside = np.linalg.norm(np.maximum(d, 0.0), axis=1)
    inside = np.minimum(d.max(axis=1), 0.0)
    return outside + inside - r


def ellipse_sdf(p, a, b):
    """Exact signed distance to the ellipse (x/a)^2 + (y/b)^2 = 1 (Newton on the angle)."""
    t = np.linspace(0.0, 2.0 * np.pi, 4096, endpoint=False)
    _, k = cKDTree(np.stack([a * np.cos(t), b * np.sin(t)], 1)).query(p)
    th = t[k]
    x, y = p[:, 0], p[:, 1]
    for _ in range(30):
        s, c = np.sin(th), np.cos(th)
        f = (a * a - b * b) * s * c - x * a * s + y * b * c
        df = (a * a - b * b) * (c * c - s * s) - x * a * c - y * b * s
        th = th - f / np.where(np.abs(df) > 1e-300, df, 1e-300)
    d = np.hypot(x - a * np.cos(th), y - b * np.sin(th))
    return np.where((x / a) ** 2 + (y / b) ** 2 < 1.0, -d, d)


# ------------------------------------------------------------------------------------------
# grid and exact shapes
# ------------------------------------------------------------------------------------------


def test_grid_margin_and_spacing():
    ls = shapes.disc(0.5, cells_across=40, margin=3)
    assert ls.spacing == pytest.approx(1.0 / 40)
    pts = ls.grid_points()
    for axis in pts:  # the grid reaches margin cells beyond the disc and is centred on it
        assert axis[0] <= -0.5 - 3 * ls.spacing + 1e-12
        assert axis[-1] >= 0.5 + 3 * ls.spacing - 1e-12
        assert axis[0] == pytest.approx(-axis[-1])
    ls2 = shapes.ellipse(2.0, 1.0, spacing=0.1, margin=5)
    assert ls2.spacing == 0.1
    assert ls2.grid_points()[1][-1] >= 1.0 + 5 * 0.1 - 1e-12


def test_disc_and_sphere_are_exact_distances():
    ls = shapes.disc(1.3, cells_across=30)
    x = grid_points(ls)
    np.testing.assert_allclose(ls.phi.ravel(), np.linalg.norm(x, axis=1) - 1.3, atol=1e-12)
    ls3 = shapes.sphere(0.7, cells_across=20)
    x3 = grid_points(ls3)
    np.testing.assert_allclose(ls3.phi.ravel(), np.linalg.norm(x3, axis=1) - 0.7, atol=1e-12)
    assert ls.phi.dtype == np.float64


def test_rounded_polygon_square_is_exact():
    """Square [-1, 1]^2 given by vertices, rounded by r: the rounded-box distance."""
    r = 0.25
    verts = [[-1, -1], [1, -1], [1, 1], [-1, 1]]
    ls = shapes.rounded_polygon(verts, r, cells_across=30)
    x = grid_points(ls)
    np.testing.assert_allclose(ls.phi.ravel(), box_sdf(x, np.array([1.0, 1.0]), r), atol=1e-12)
    # clockwise order gives the same level set
    ls_cw = shapes.rounded_polygon(verts[::-1], r, cells_across=30)
    np.testing.assert_allclose(ls_cw.phi, ls.phi, atol=1e-12)


def polygon_reference_sdf(verts, x, samples=2000):
    """Signed distance to a polygon from dense boundary samples (error <= ~1/samples of an
    edge) and a point-in-polygon test."""
    from matplotlib.path import Path

    s = np.linspace(0, 1, samples + 1)[:-1, None]
    dense = np.concatenate([a + s * (b - a) for a, b in zip(verts, np.roll(verts, -1, 0))])
    d, _ = cKDTree(dense).query(x)
    return np.where(Path(verts).contains_points(x), -d, d)


@pytest.mark.parametrize(
    "polygon, r",
    [((6, 1.0), 0.1), ([[0, 0], [2, 0], [2, 1], [1, 0.4], [0, 1]], 0.0)],
    ids=["regular-hexagon-rounded", "nonconvex-sharp"],
)
def test_polygon_distance_against_dense_boundary_samples(polygon, r):
    ls = shapes.rounded_polygon(polygon, r, cells_across=25)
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
    ls = shapes.rounded_polyhedron((corners * half) @ q.T, r, cells_across=16)
    x = grid_points(ls)
    np.testing.assert_allclose(ls.phi.ravel(), box_sdf(x @ q, half, r), atol=1e-12)


# ------------------------------------------------------------------------------------------
# re-initialization
# ------------------------------------------------------------------------------------------


@pytest.mark.parametrize("dim", [2, 3])
def test_reinitialize_implicit_circle_sphere(dim):
    """phi0 = |x|^2 - r^2 (far from a distance): the result is |x| - r at every grid point."""
    r = 1.0
    ref = shapes.disc(r, cells_across=40) if dim == 2 else shapes.sphere(r, cells_across=20)
    x = grid_points(ref)
    phi0 = (np.einsum("ij,ij->i", x, x) - r * r).reshape(ref.shape)
    ls = shapes.reinitialize(LevelSet(phi0, ref.origin, ref.spacing))
    err = np.abs(ls.phi - ref.phi) / ref.spacing
    assert err.max() < 1e-6  # measured 5e-12 cells
    lin = shapes.reinitialize(LevelSet(phi0, ref.origin, ref.spacing), order=1)
    assert np.abs(lin.phi - ref.phi).max() / ref.spacing < 0.05  # measured 0.012 / 0.019
    off = np.abs(phi0) > 1e-9
    assert np.all(np.sign(ls.phi[off]) == np.sign(phi0[off]))


def test_reinitialized_ellipse_matches_exact_distance():
    """Ellipse 2:1 at 40 cells across the long axis vs the exact ellipse distance."""
    ls = shapes.ellipse(2.0, 1.0, cells_across=40)
    x = grid_points(ls)
    keep = np.linalg.norm(x, axis=1) > 0.05  # the reference's Newton is singular at 0
    ref = ellipse_sdf(x[keep], 2.0, 1.0)
    err = np.abs(ls.phi.ravel()[keep] - ref) / ls.spacing
    assert err.max() < 1e-3  # measured 1.3e-5 cells


@pytest.mark.parametrize(
    "make, tol",
    [
        (lambda: shapes.ellipse(2.0, 1.0, cells_across=40), 0.02),
        (lambda: shapes.superellipse(2.0, 1.0, 4.0, cells_across=40), 0.05),
        (lambda: shapes.ellipsoid(1.0, 0.75, 0.5, cells_across=24), 0.05),
        (lambda: shapes.superquadric(1.0, 0.8, 0.6, 0.6, 0.8, cells_across=24), 0.06),
    ],
    ids=["ellipse", "superellipse", "ellipsoid", "superquadric"],
)
def test_reinitialized_shapes_have_unit_gradient_near_surface(make, tol):
    """| |grad phi| - 1 | (central differences) within 2 cells of the surface. The tolerance
    is what central differences of an exact distance allow at these curvatures (ellipse tip
    radius 5 cells, ellipsoid tip radius 3 cells); measured 0.009, 0.025, 0.040, 0.049."""
    ls = make()
    gm = grad_norm_on_grid(ls)
    band = np.abs(ls.phi) < 2.0 * ls.spacing
    assert band.sum() > 50
    assert np.max(np.abs(gm[band] - 1.0)) < tol


def test_reinitialize_keeps_grid_and_sign_and_dtype():
    ls = shapes.ellipse(1.0, 0.5, cells_across=20)
    scaled = LevelSet(3.0 * ls.phi, ls.origin, ls.spacing)  # |grad| = 3
    back = shapes.reinitialize(scaled, dtype=np.float32)
    assert back.phi.dtype == np.float32
    assert back.shape == ls.shape and back.spacing == ls.spacing
    np.testing.assert_array_equal(back.origin, ls.origin)
    # a distance field re-initialized again moves by < 0.01 cells (measured 0.0034: the
    # spline of the kinked distance near the 2.5-cell tips)
    assert np.max(np.abs(back.phi - ls.phi)) < 0.01 * ls.spacing


# ------------------------------------------------------------------------------------------
# images
# ------------------------------------------------------------------------------------------


def disc_mask(n, centre, radius):
    i, j = np.meshgrid(np.arange(n), np.arange(n), indexing="ij")
    return (i - centre[0]) ** 2 + (j - centre[1]) ** 2 <= radius**2


@pytest.mark.parametrize("smooth", [0.0, 1.0, 1.5])
def test_image_of_disc_radius_within_half_voxel(smooth):
    R, c, h = 15.3, np.array([19.7, 20.2]), 0.1
    mask = disc_mask(40, c, R)
    ls = shapes.from_image(mask, spacing=h, origin=(0.0, 0.0), smooth=smooth)
    pts = ls.origin + ls.spacing * measure.find_contours(ls.phi, 0.0)[0]
    r = np.linalg.norm(pts - h * c, axis=1) / h
    assert np.max(np.abs(r - R)) <= 0.5  # measured 0.499 (the pixel staircase)
    assert abs(np.mean(r) - R) < 0.1
    # half-voxel correction: neighbours across a face straddle 0 at -1/2, +1/2 voxels
    raw = shapes.from_image(mask, spacing=h, smooth=0.0)
    m = np.pad(mask, 3)
    face = m[:-1, :] & ~m[1:, :]
    np.testing.assert_allclose(raw.phi[:-1, :][face], -0.5 * h)
    np.testing.assert_allclose(raw.phi[1:, :][face], 0.5 * h)


def ellipsoid_voxels(n, centre, axes):
    i, j, k = np.meshgrid(np.arange(n), np.arange(n), np.arange(n), indexing="ij")
    c, a = centre, axes
    return ((i - c[0]) / a[0]) ** 2 + ((j - c[1]) / a[1]) ** 2 + ((k - c[2]) / a[2]) ** 2 <= 1


def test_image_and_voxels_unit_gradient_when_smoothed():
    mask = disc_mask(40, (19.7, 20.2), 15.3)
    ls = shapes.from_image(mask)  # default: smooth 1.5 voxels, compensated
    band = np.abs(ls.phi) < 2.0
    assert np.max(np.abs(grad_norm_on_grid(ls)[band] - 1.0)) < 0.05  # measured 0.023
    raw = shapes.from_image(mask, smooth=0.0)  # the staircase is not a unit-gradient field
    assert np.max(np.abs(grad_norm_on_grid(raw)[band] - 1.0)) > 0.1
    c, R = np.array([11.5, 12.2, 11.9]), 8.2
    vox = ellipsoid_voxels(24, c, (R, R, R))
    ls3 = shapes.from_voxels(vox, spacing=0.5)
    band3 = np.abs(ls3.phi) < 2.0 * 0.5
    assert np.max(np.abs(grad_norm_on_grid(ls3)[band3] - 1.0)) < 0.05  # measured 0.023
    v, _, _, _ = measure.marching_cubes(ls3.phi, 0.0)
    r = np.linalg.norm(v - 3 - c, axis=1)  # index frame: padded by margin 3
    assert np.max(np.abs(r - R)) <= 0.5


def test_smoothing_keeps_the_volume_of_small_voxel_grains():
    """A voxel ellipsoid 10-18 voxels across: the compensated smoothing keeps its volume (by
    the Heaviside sum of Eq. B.4) within 1.5 % of the voxel count; plain Gaussian smoothing
    shrinks it by sigma^2 x mean curvature (measured -19 % at sigma 1.5)."""
    from rve.template import _mass_properties

    vox = ellipsoid_voxels(24, (11.5, 12.2, 11.9), (9.0, 6.0, 5.0))
    n_vox = float(vox.sum())
    vol = _mass_properties(shapes.from_voxels(vox), 1.5)[0]
    assert abs(vol / n_vox - 1) < 0.015  # measured -0.3 %
    vol_raw = _mass_properties(shapes.from_voxels(vox, smooth=0.0), 1.5)[0]
    assert abs(vol_raw / n_vox - 1) < 0.01
    shrunk = _mass_properties(shapes.from_voxels(vox, compensate_shrinkage=False), 1.5)[0]
    assert shrunk / n_vox - 1 < -0.1


# ------------------------------------------------------------------------------------------
# validation
# ------------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    "call, word",
    [
        (lambda: shapes.disc(-1.0), "radius"),
        (lambda: shapes.disc(1.0, cells_across=2), "cells_across"),
        (lambda: shapes.disc(1.0, margin=0), "margin"),
        (lambda: shapes.sphere(1.0, spacing=0.0), "spacing"),
        (lambda: shapes.ellipse(1.0, float("nan")), "b"),
        (lambda: shapes.superellipse(1.0, 1.0, 0.5), "n"),
        (lambda: shapes.superquadric(1, 1, 1, 2.5, 1), "e1"),
        (lambda: shapes.rounded_polygon([[0, 0], [1, 0]], 0.1), "polygon"),
        (lambda: shapes.rounded_polygon([[0, 0], [1, 1], [1, 0], [0, 1]], 0.1), "polygon"),
        (lambda: shapes.rounded_polygon((2, 1.0), 0.1), "n_sides"),
        (lambda: shapes.rounded_polygon((5, 1.0), -0.1), "corner_radius"),
        (lambda: shapes.rounded_polyhedron(np.zeros((5, 3)), 0.1), "vertices"),
        (lambda: shapes.disc(1.0, dtype=np.int32), "dtype"),
        (lambda: shapes.from_image(np.zeros((5, 5, 5), bool)), "mask"),
        (lambda: shapes.from_image(np.zeros((5, 5), bool)), "mask"),
        (lambda: shapes.from_voxels(np.ones((4, 4, 4)), smooth=-1.0), "smooth"),
        (lambda: shapes.from_voxels(np.ones((4, 4, 4)), compensate_shrinkage=1), "compensate"),
        (lambda: shapes.reinitialize(np.zeros((4, 4))), "levelset"),
        (lambda: shapes.reinitialize(LevelSet(np.ones((4, 4)), (0, 0), 1.0)), "levelset"),
        (lambda: shapes.reinitialize(shapes.disc(1.0, cells_across=8), order=2), "order"),
    ],
)
def test_bad_inputs_name_the_parameter(call, word):
    with pytest.raises(ValueError, match=word):
        call()


def test_float32_knob():
    ls = shapes.ellipsoid(1.0, 0.8, 0.6, cells_across=12, dtype=np.float32)
    assert ls.phi.dtype == np.float32
    ls64 = shapes.ellipsoid(1.0, 0.8, 0.6, cells_across=12)
    np.testing.assert_allclose(ls.phi, ls64.phi, atol=1e-6)
