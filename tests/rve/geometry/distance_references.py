"""Exact signed distances and grid helpers the level-set tests compare with (independent of rve.geometry)."""

import numpy as np
from scipy.spatial import cKDTree

from rve.geometry.grid import _grid_coords


def grid_points(ls):
    return _grid_coords(ls.origin, ls.shape, ls.spacing)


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


def polygon_reference_sdf(verts, x, samples=2000):
    """Signed distance to a polygon from dense boundary samples (error <= ~1/samples of an
    edge) and a point-in-polygon test."""
    from matplotlib.path import Path

    s = np.linspace(0, 1, samples + 1)[:-1, None]
    dense = np.concatenate([a + s * (b - a) for a, b in zip(verts, np.roll(verts, -1, 0))])
    d, _ = cKDTree(dense).query(x)
    return np.where(Path(verts).contains_points(x), -d, d)
