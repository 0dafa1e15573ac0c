"""The fluctuating velocity field of a packing: Reynolds decomposition with space averaging (Fig. 2.15)."""

from __future__ import annotations

import numpy as np

__all__ = ["fluctuating_velocity"]


def fluctuating_velocity(pos, vel, mode="strips", bins=8, weights=None):
    """Reynolds decomposition with space averaging (Fig. 2.15): vel = mean + fluctuation.

    mode "strips": the mean of each velocity component is averaged over ``bins`` strips along its
    own direction (u_x over strips of x, u_y over strips of y), i.e. the mean field
    u_x(x), u_y(y) of a biaxial test, interpolated linearly between strip centres;
    "grid": the mean of both components over a bins x bins grid (piecewise constant);
    "affine": the least-squares affine field a + G x.
    weights: per-grain weights (e.g. areas) for the averages. Returns (fluctuation, mean).
    """
    pos = np.asarray(pos, float)
    vel = np.asarray(vel, float)
    n, dim = pos.shape
    w = np.ones(n) if weights is None else np.asarray(weights, float)
    mean = np.zeros_like(vel)
    if mode == "affine":
        X = np.hstack([np.ones((n, 1)), pos]) * np.sqrt(w)[:, None]
        coef, *_ = np.linalg.lstsq(X, vel * np.sqrt(w)[:, None], rcond=None)
        mean = np.hstack([np.ones((n, 1)), pos]) @ coef
    elif mode == "strips":
        for a in range(dim):
            x = pos[:, a]
            edges = np.linspace(x.min(), x.max() + 1e-12, bins + 1)
            k = np.clip(np.searchsorted(edges, x, side="right") - 1, 0, bins - 1)
            sw = np.bincount(k, weights=w, minlength=bins)
            sv = np.bincount(k, weights=w * vel[:, a], minlength=bins)
            cx = np.bincount(k, weights=w * x, minlength=bins)
            ok = sw > 0
            centres, means = cx[ok] / sw[ok], sv[ok] / sw[ok]
            mean[:, a] = _interp_linear(x, centres, means)
    elif mode == "grid":
        lo, hi = pos.min(axis=0), pos.max(axis=0) + 1e-12
        k = np.clip(((pos - lo) / (hi - lo) * bins).astype(int), 0, bins - 1)
        key = k[:, 0] * bins + k[:, 1]
        sw = np.bincount(key, weights=w, minlength=bins * bins)
        for a in range(dim):
            sv = np.bincount(key, weights=w * vel[:, a], minlength=bins * bins)
            mean[:, a] = (sv / np.maximum(sw, 1e-300))[key]
    else:
        raise ValueError(f"fluctuating_velocity.mode: {mode!r}; allowed: 'strips', 'grid', 'affine'")
    return vel - mean, mean


def _interp_linear(x, xp, fp):
    """Piecewise-linear interpolation, extrapolated linearly beyond the end points."""
    y = np.interp(x, xp, fp)
    if xp.shape[0] >= 2:
        lo, hi = x < xp[0], x > xp[-1]
        y[lo] = fp[0] + (x[lo] - xp[0]) * (fp[1] - fp[0]) / (xp[1] - xp[0])
        y[hi] = fp[-1] + (x[hi] - xp[-1]) * (fp[-1] - fp[-2]) / (xp[-1] - xp[-2])
    return y
