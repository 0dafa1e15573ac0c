"""Re-initialization (rve.geometry.reinit): implicit functions turned into signed distances."""

import numpy as np
import pytest

from rve import geometry
from rve.geometry import LevelSet

from distance_references import ellipse_sdf, grad_norm_on_grid, grid_points


@pytest.mark.parametrize("dim", [2, 3])
def test_reinitialize_implicit_circle_sphere(dim):
    """phi0 = |x|^2 - r^2 (far from a distance): the result is |x| - r at every grid point."""
    r = 1.0
    ref = geometry.disc(r, cells_across=40) if dim == 2 else geometry.sphere(r, cells_across=20)
    x = grid_points(ref)
    phi0 = (np.einsum("ij,ij->i", x, x) - r * r).reshape(ref.shape)
    ls = geometry.reinitialize(LevelSet(phi0, ref.origin, ref.spacing))
    err = np.abs(ls.phi - ref.phi) / ref.spacing
    assert err.max() < 1e-6  # measured 5e-12 cells
    lin = geometry.reinitialize(LevelSet(phi0, ref.origin, ref.spacing), order=1)
    assert np.abs(lin.phi - ref.phi).max() / ref.spacing < 0.05  # measured 0.012 / 0.019
    off = np.abs(phi0) > 1e-9
    assert np.all(np.sign(ls.phi[off]) == np.sign(phi0[off]))


def test_reinitialized_ellipse_matches_exact_distance():
    """Ellipse 2:1 at 40 cells across the long axis vs the exact ellipse distance."""
    ls = geometry.ellipse(2.0, 1.0, cells_across=40)
    x = grid_points(ls)
    keep = np.linalg.norm(x, axis=1) > 0.05  # the reference's Newton is singular at 0
    ref = ellipse_sdf(x[keep], 2.0, 1.0)
    err = np.abs(ls.phi.ravel()[keep] - ref) / ls.spacing
    assert err.max() < 1e-3  # measured 1.3e-5 cells


@pytest.mark.parametrize(
    "make, tol",
    [
        (lambda: geometry.ellipse(2.0, 1.0, cells_across=40), 0.02),
        (lambda: geometry.superellipse(2.0, 1.0, 4.0, cells_across=40), 0.05),
        (lambda: geometry.ellipsoid(1.0, 0.75, 0.5, cells_across=24), 0.05),
        (lambda: geometry.superquadric(1.0, 0.8, 0.6, 0.6, 0.8, cells_across=24), 0.06),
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
    ls = geometry.ellipse(1.0, 0.5, cells_across=20)
    scaled = LevelSet(3.0 * ls.phi, ls.origin, ls.spacing)  # |grad| = 3
    back = geometry.reinitialize(scaled, dtype=np.float32)
    assert back.phi.dtype == np.float32
    assert back.shape == ls.shape and back.spacing == ls.spacing
    np.testing.assert_array_equal(back.origin, ls.origin)
    # a distance field re-initialized again moves by < 0.01 cells (measured 0.0034: the
    # spline of the kinked distance near the 2.5-cell tips)
    assert np.max(np.abs(back.phi - ls.phi)) < 0.01 * ls.spacing
