"""Argument checks and uniform grids shared by the level-set constructors of :mod:`rve.geometry`.

The spacing ``g`` of a grid is either given or ``(largest bounding-box side) / cells_across``; the
grid then reaches at least ``margin`` cells beyond the surface on every side (surface nodes and
the smoothed Heaviside of Eq. B.3 need valid values around the surface), and a grid point sits on
the centre of the bounding box.
"""

from __future__ import annotations

import math
import numbers

import numpy as np

from .levelset import LevelSet


def _positive(name, value):
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise ValueError(f"{name}: {value!r}; allowed: a finite number > 0")
    v = float(value)
    if not (v > 0.0 and math.isfinite(v)):
        raise ValueError(f"{name}: {value!r}; allowed: a finite number > 0")
    return v


def _nonnegative(name, value):
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise ValueError(f"{name}: {value!r}; allowed: a finite number >= 0")
    v = float(value)
    if not (v >= 0.0 and math.isfinite(v)):
        raise ValueError(f"{name}: {value!r}; allowed: a finite number >= 0")
    return v


def _int_at_least(name, value, lo):
    if isinstance(value, bool) or not isinstance(value, numbers.Integral) or value < lo:
        raise ValueError(f"{name}: {value!r}; allowed: an integer >= {lo}")
    return int(value)


def _check_dtype(dtype):
    dt = np.dtype(dtype)
    if dt not in (np.dtype(np.float64), np.dtype(np.float32)):
        raise ValueError(f"dtype: {dtype!r}; allowed: numpy.float64 or numpy.float32")
    return dt


def _grid(lo, hi, spacing, cells_across, margin):
    """Grid (origin, shape, spacing) covering the box [lo, hi] plus ``margin`` cells each side.

    spacing None -> (largest side) / cells_across. A grid point sits at the box centre.
    """
    lo = np.asarray(lo, dtype=np.float64)
    hi = np.asarray(hi, dtype=np.float64)
    margin = _int_at_least("margin", margin, 1)
    if spacing is None:
        cells_across = _int_at_least("cells_across", cells_across, 4)
        g = float(np.max(hi - lo)) / cells_across
    else:
        g = _positive("spacing", spacing)
    centre = 0.5 * (lo + hi)
    half = 0.5 * (hi - lo)
    n = 2 * np.ceil(half / g - 1e-9 + margin).astype(np.int64) + 1
    if int(np.prod(n)) > 400_000_000:
        raise ValueError(
            f"spacing: {g!r} gives a grid of {tuple(int(v) for v in n)} points; "
            "allowed: at most 4e8 points (use a coarser spacing or fewer cells_across)"
        )
    origin = centre - 0.5 * (n - 1) * g
    return origin, tuple(int(v) for v in n), g


def _grid_coords(origin, shape, g):
    """Coordinates (n_points, dim) of all grid points, C order."""
    axes = [origin[a] + g * np.arange(n) for a, n in enumerate(shape)]
    mesh = np.meshgrid(*axes, indexing="ij")
    return np.stack([m.ravel() for m in mesh], axis=1)


def _finish(phi, origin, g, dtype):
    return LevelSet(np.ascontiguousarray(phi, dtype=_check_dtype(dtype)), origin, g)
