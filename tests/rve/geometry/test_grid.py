"""rve.geometry.grid: the uniform grids of the level-set constructors, against grids worked out by
hand (spacing = largest side / cells_across, margin cells beyond the box, a point on the centre)."""

import numpy as np
import pytest

from rve.geometry.grid import _check_dtype, _grid, _grid_coords, _int_at_least, _nonnegative, _positive


def test_spacing_from_cells_across_and_margin_beyond_the_box():
    # box [-1, 1] x [-0.5, 0.5], 4 cells across the largest side: g = 2 / 4 = 0.5;
    # half sides 1 and 0.5 -> ceil(1 / 0.5 + 2) = 4 and ceil(0.5 / 0.5 + 2) = 3 cells each side
    origin, shape, g = _grid([-1.0, -0.5], [1.0, 0.5], None, 4, 2)
    assert g == 0.5
    assert shape == (9, 7)
    assert np.allclose(origin, [-2.0, -1.5])  # 4 and 3 cells of 0.5 left of the centre


def test_a_grid_point_sits_on_the_box_centre_and_the_box_is_covered():
    lo, hi = np.array([0.3, -2.0, 1.0]), np.array([1.1, 0.7, 1.25])
    origin, shape, g = _grid(lo, hi, 0.07, None, 1)
    x = _grid_coords(origin, shape, g)
    centre = 0.5 * (lo + hi)
    assert np.min(np.linalg.norm(x - centre, axis=1)) < 1e-12
    first, last = x[0], x[-1]
    assert np.all(first <= lo - g + 1e-12) and np.all(last >= hi + g - 1e-12)  # >= 1 margin cell
    assert all(n % 2 == 1 for n in shape)  # symmetric about the centre point


def test_grid_coords_are_in_c_order():
    x = _grid_coords(np.array([0.0, 10.0]), (2, 3), 0.5)
    assert x.tolist() == [[0, 10], [0, 10.5], [0, 11], [0.5, 10], [0.5, 10.5], [0.5, 11]]


def test_a_grid_too_large_is_refused_naming_spacing():
    with pytest.raises(ValueError, match=r"spacing: .* at most 4e8 points"):
        _grid([0, 0, 0], [1, 1, 1], 1e-3, None, 1)


@pytest.mark.parametrize(
    "call, message",
    [
        (lambda: _positive("a", 0.0), r"a: 0\.0; allowed: a finite number > 0"),
        (lambda: _positive("a", float("inf")), "a finite number > 0"),
        (lambda: _positive("a", True), "a finite number > 0"),
        (lambda: _nonnegative("b", -1e-9), r"b: -1e-09; allowed: a finite number >= 0"),
        (lambda: _int_at_least("n", 3, 4), r"n: 3; allowed: an integer >= 4"),
        (lambda: _int_at_least("n", 4.0, 4), "an integer >= 4"),
        (lambda: _check_dtype(np.int32), "numpy.float64 or numpy.float32"),
        (lambda: _grid([0, 0], [1, 1], None, 3, 1), r"cells_across: 3; allowed: an integer >= 4"),
        (lambda: _grid([0, 0], [1, 1], 0.1, None, 0), r"margin: 0; allowed: an integer >= 1"),
    ],
)
def test_bad_arguments_name_themselves(call, message):
    with pytest.raises(ValueError, match=message):
        call()


def test_good_arguments_pass_through():
    assert _positive("a", 2) == 2.0 and _nonnegative("b", 0) == 0.0 and _int_at_least("n", 5, 4) == 5
    assert _check_dtype("float32") == np.dtype(np.float32)
