"""Level sets of shapes with known descriptors, built here with numpy (independent of rve.geometry)."""

from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree

from rve.geometry import LevelSet


def _grid(dim, half, g):
    n = int(np.ceil(2 * half / g)) + 1
    ax = -half + g * np.arange(n)
    return np.stack(np.meshgrid(*([ax] * dim), indexing="ij"), axis=-1), np.full(dim, -half)


def ball(radius, g, dim=2, center=None):
    x, o = _grid(dim, radius + 4 * g, g)
    c = np.zeros(dim) if center is None else np.asarray(center)
    return LevelSet(np.linalg.norm(x - c, axis=-1) - radius, o, g)


def rounded_box(half, r, g):
    """Exact SDF of a box of half-sizes ``half`` with every edge/corner rounded by r."""
    half = np.asarray(half, dtype=float)
    x, o = _grid(len(half), half.max() + 4 * g, g)
    q = np.abs(x) - (half - r)
    phi = np.linalg.norm(np.maximum(q, 0), axis=-1) + np.minimum(q.max(-1), 0) - r
    return LevelSet(phi, o, g)


def ellipse(a, b, g, angle=0.0):
    """Signed distance to an ellipse (dense boundary samples), rotated by ``angle``."""
    x, o = _grid(2, a + 4 * g, g)
    t = np.linspace(0, 2 * np.pi, 20000, endpoint=False)
    rot = np.array([[np.cos(angle), -np.sin(angle)], [np.sin(angle), np.cos(angle)]])
    bd = np.column_stack([a * np.cos(t), b * np.sin(t)]) @ rot.T
    d, _ = cKDTree(bd).query(x.reshape(-1, 2))
    xl = x.reshape(-1, 2) @ rot  # body frame
    s = np.sign((xl[:, 0] / a) ** 2 + (xl[:, 1] / b) ** 2 - 1)
    return LevelSet((s * d).reshape(x.shape[:-1]), o, g)


def ellipsoid_implicit(a, b, c, g):
    """Not a distance, but its zero set is the exact ellipsoid (the descriptors use the zero set
    and curvature from the normalised Hessian)."""
    x, o = _grid(3, a + 4 * g, g)
    phi = (np.sqrt((x[..., 0] / a) ** 2 + (x[..., 1] / b) ** 2 + (x[..., 2] / c) ** 2) - 1.0) * c
    return LevelSet(phi, o, g)
