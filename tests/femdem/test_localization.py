"""Localization measures (femdem.localization) on synthetic fields with a known band."""

import math

import numpy as np
import pytest

from femdem.localization import localization_index, shear_band, shear_strain


def _grid(nx=40, ny=80, lx=0.05, ly=0.1):
    xs = (np.arange(nx) + 0.5) * lx / nx
    ys = (np.arange(ny) + 0.5) * ly / ny
    X, Y = np.meshgrid(xs, ys)
    return np.column_stack([X.ravel(), Y.ravel()])


def _band_field(x, angle_deg, width=0.004, shear=2e-2, dilation=5e-3, background=(4e-4, -1e-3, 0.0)):
    """A band through the specimen's centre at angle_deg to x: inside, the strain of a
    displacement jump a (x) n (shear along the band plus opening along its normal); outside, a
    small uniform strain."""
    t = np.array([math.cos(math.radians(angle_deg)), math.sin(math.radians(angle_deg))])
    n = np.array([-t[1], t[0]])
    a = shear * t + dilation * n
    E = 0.5 * (np.outer(a, n) + np.outer(n, a))
    e = np.tile(np.asarray(background, float), (len(x), 1))
    dist = np.abs((x - x.mean(axis=0)) @ n)
    inside = dist < width / 2
    e[inside] = [E[0, 0], E[1, 1], 2 * E[0, 1]]
    return e, inside


@pytest.mark.parametrize("angle", [60.0, 52.0, -57.0, 35.0])
def test_band_angles_recover_the_band(angle):
    x = _grid()
    e, inside = _band_field(x, angle)
    b = shear_band(x, e)
    assert b["n_cells"] == inside.sum()
    assert abs(b["angle"] - angle) < 1.0
    # a displacement jump stretches nothing along the band: the zero-extension direction is exact
    assert abs(b["kinematic_angle"] - angle) < 1e-8
    assert b["elongation"] > 5.0
    assert b["localization_index"] > 10.0


def test_kinematic_angle_is_the_root_near_the_band_not_its_conjugate():
    # pure shear along the band with no dilation: roots are the band and its normal direction
    x = _grid()
    e, _ = _band_field(x, 58.0, dilation=0.0)
    b = shear_band(x, e)
    assert abs(b["kinematic_angle"] - 58.0) < 1e-8


def test_uniform_field_has_no_band_and_index_one():
    x = _grid(10, 20)
    e = np.tile([1e-3, -2e-3, 4e-4], (len(x), 1))
    assert localization_index(e) == 1.0
    b = shear_band(x, e)
    assert b["n_cells"] == 0 and math.isnan(b["angle"]) and math.isnan(b["kinematic_angle"])


def test_a_blob_is_not_elongated():
    x = _grid()
    e = np.tile([4e-4, -1e-3, 0.0], (len(x), 1))
    blob = np.linalg.norm(x - x.mean(axis=0), axis=1) < 0.01
    e[blob, 2] = 3e-2
    assert shear_band(x, e)["elongation"] < 1.3


def test_shear_strain_is_the_radius_of_mohrs_circle():
    e = np.array([[1e-3, -1e-3, 0.0], [0.0, 0.0, 2e-3], [5e-4, 5e-4, 0.0]])
    assert np.allclose(shear_strain(e), [1e-3, 1e-3, 0.0])


def test_bad_input_is_named():
    x = _grid(4, 4)
    e = np.zeros((len(x), 3))
    with pytest.raises(ValueError, match="threshold"):
        shear_band(x, e, threshold=0.5)
    with pytest.raises(ValueError, match="centroids"):
        shear_band(x[:3], e)
    with pytest.raises(ValueError, match="strain_voigt"):
        shear_band(x, np.zeros((len(x), 4)))
    bad = e.copy()
    bad[0, 0] = np.nan
    with pytest.raises(ValueError, match="NaN"):
        localization_index(bad)


def test_height_profile_of_a_field_linear_in_height():
    """gamma = y on a 2 x 8 grid of centroids y = 0.5 .. 7.5: four slices of height 7 / 4 hold
    y in [0.5, 2.25], [2.25, 4.0], [4.0, 5.75], [5.75, 7.5], so (by hand) the means of y over
    {0.5, 1.5}, {2.5, 3.5}, {4.5, 5.5}, {6.5, 7.5}: 1, 3, 5, 7."""
    from femdem.io.localization import height_profile

    ys = np.arange(8) + 0.5
    x = np.array([[cx, y] for y in ys for cx in (0.25, 0.75)])
    assert height_profile(x, x[:, 1], slices=4) == pytest.approx([1.0, 3.0, 5.0, 7.0])
    with pytest.raises(ValueError, match="slices"):
        height_profile(x, x[:, 1], slices=0)
