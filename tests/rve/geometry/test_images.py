"""Binary images and voxel volumes -> level sets (rve.geometry.images): half-voxel-corrected distances."""

import numpy as np
import pytest
from skimage import measure

from rve import geometry

from distance_references import grad_norm_on_grid


def disc_mask(n, centre, radius):
    i, j = np.meshgrid(np.arange(n), np.arange(n), indexing="ij")
    return (i - centre[0]) ** 2 + (j - centre[1]) ** 2 <= radius**2


@pytest.mark.parametrize("smooth", [0.0, 1.0, 1.5])
def test_image_of_disc_radius_within_half_voxel(smooth):
    R, c, h = 15.3, np.array([19.7, 20.2]), 0.1
    mask = disc_mask(40, c, R)
    ls = geometry.from_image(mask, spacing=h, origin=(0.0, 0.0), smooth=smooth)
    pts = ls.origin + ls.spacing * measure.find_contours(ls.phi, 0.0)[0]
    r = np.linalg.norm(pts - h * c, axis=1) / h
    assert np.max(np.abs(r - R)) <= 0.5  # measured 0.499 (the pixel staircase)
    assert abs(np.mean(r) - R) < 0.1
    # half-voxel correction: neighbours across a face straddle 0 at -1/2, +1/2 voxels
    raw = geometry.from_image(mask, spacing=h, smooth=0.0)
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
    ls = geometry.from_image(mask)  # default: smooth 1.5 voxels, compensated
    band = np.abs(ls.phi) < 2.0
    assert np.max(np.abs(grad_norm_on_grid(ls)[band] - 1.0)) < 0.05  # measured 0.023
    raw = geometry.from_image(mask, smooth=0.0)  # the staircase is not a unit-gradient field
    assert np.max(np.abs(grad_norm_on_grid(raw)[band] - 1.0)) > 0.1
    c, R = np.array([11.5, 12.2, 11.9]), 8.2
    vox = ellipsoid_voxels(24, c, (R, R, R))
    ls3 = geometry.from_voxels(vox, spacing=0.5)
    band3 = np.abs(ls3.phi) < 2.0 * 0.5
    assert np.max(np.abs(grad_norm_on_grid(ls3)[band3] - 1.0)) < 0.05  # measured 0.023
    v, _, _, _ = measure.marching_cubes(ls3.phi, 0.0)
    r = np.linalg.norm(v - 3 - c, axis=1)  # index frame: padded by margin 3
    assert np.max(np.abs(r - R)) <= 0.5


def test_smoothing_keeps_the_volume_of_small_voxel_grains():
    """A voxel ellipsoid 10-18 voxels across: the compensated smoothing keeps its volume (by
    the Heaviside sum of Eq. B.4) within 1.5 % of the voxel count; plain Gaussian smoothing
    shrinks it by sigma^2 x mean curvature (measured -19 % at sigma 1.5)."""
    from rve.geometry.mass import _mass_properties

    vox = ellipsoid_voxels(24, (11.5, 12.2, 11.9), (9.0, 6.0, 5.0))
    n_vox = float(vox.sum())
    vol = _mass_properties(geometry.from_voxels(vox), 1.5)[0]
    assert abs(vol / n_vox - 1) < 0.015  # measured -0.3 %
    vol_raw = _mass_properties(geometry.from_voxels(vox, smooth=0.0), 1.5)[0]
    assert abs(vol_raw / n_vox - 1) < 0.01
    shrunk = _mass_properties(geometry.from_voxels(vox, compensate_shrinkage=False), 1.5)[0]
    assert shrunk / n_vox - 1 < -0.1
