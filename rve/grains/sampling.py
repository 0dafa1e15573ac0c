"""Random draws of the cloning: histogram and smoothed bootstraps, balanced picks, truncated normals.

Every function takes a ``numpy.random.Generator``: the same seed gives the same clones.
"""

from __future__ import annotations

import numpy as np


def _sample_histogram(values: np.ndarray, n: int, rng: np.random.Generator, bins="auto") -> np.ndarray:
    """Acceptance-rejection Monte Carlo from the histogram of values (thesis [76])."""
    v = np.asarray(values, dtype=np.float64)
    lo, hi = float(v.min()), float(v.max())
    if hi - lo <= 1e-12 * max(abs(hi), 1.0):
        return np.full(n, lo)
    dens, edges = np.histogram(v, bins=bins, range=(lo, hi), density=True)
    top = dens.max()
    out = np.empty(0)
    while len(out) < n:
        x = rng.uniform(lo, hi, size=2 * (n - len(out)) + 8)
        u = rng.uniform(0.0, top, size=len(x))
        k = np.clip(np.searchsorted(edges, x, side="right") - 1, 0, len(dens) - 1)
        out = np.concatenate([out, x[u <= dens[k]]])
    return out[:n]


def _sample_smooth_bootstrap(
    values: np.ndarray, n: int, rng: np.random.Generator, clip=True, balanced=False
) -> np.ndarray:
    """Variance-preserving smoothed bootstrap (Silverman bandwidth), clipped to the data range;
    ``balanced``: every value is picked equally often (up to the remainder of n / len)."""
    v = np.asarray(values, dtype=np.float64)
    m, s = v.mean(), v.std()
    if s <= 0 or len(v) < 2:
        return np.full(n, m)
    iqr = np.subtract(*np.percentile(v, [75, 25]))
    h = 0.9 * min(s, iqr / 1.34 if iqr > 0 else s) * len(v) ** (-0.2)
    pick = _balanced_picks(len(v), n, rng) if balanced else rng.integers(0, len(v), n)
    x = v[pick] + h * rng.normal(size=n)
    x = m + (x - m) / np.sqrt(1.0 + (h / s) ** 2)
    return np.clip(x, v.min(), v.max()) if clip else x


def _truncated_normal(shape, trunc: float, rng: np.random.Generator) -> np.ndarray:
    z = rng.normal(size=shape)
    bad = np.abs(z) > trunc
    while bad.any():
        z[bad] = rng.normal(size=int(bad.sum()))
        bad = np.abs(z) > trunc
    return z


def _balanced_picks(n_items: int, n: int, rng: np.random.Generator) -> np.ndarray:
    """n indices into n_items, each used floor(n / n_items) or one more times, in random order (a
    balanced bootstrap: the picked set's means are those of the items up to the remainder)."""
    rounds = -(-n // n_items)
    idx = np.concatenate([rng.permutation(n_items) for _ in range(rounds)])[:n]
    return rng.permutation(idx)


def _kernel_bootstrap(X: np.ndarray, n: int, h: float, rng: np.random.Generator) -> np.ndarray:
    """Variance-preserving smoothed bootstrap of the rows of X (n_items, q), jointly: balanced picks
    shrunk towards the mean by 1 / sqrt(1 + h^2), plus Gaussian kernel noise whose covariance makes
    the clones' covariance the rows' sample covariance (ddof = 1), correlations included. h is the
    kernel width in units of the data's own covariance (h = 0: balanced resampling of the rows).

    The kernel noise is antithetic: the second pick of a row gets the negated noise of the first
    (the third fresh noise, the fourth its negation, ...). Each draw is still a kernel draw around
    its row, and two clones of one row differ (by twice the noise), but the noise adds nothing to
    the means and no row-noise cross term to the covariance: their sampling noise is much lower.
    """
    m = X.mean(axis=0)
    n_items = X.shape[0]
    c1 = np.atleast_2d(np.cov(X, rowvar=False, ddof=1))
    s2 = 1.0 + h * h
    # picks contribute C0 / s2 (C0 = (n-1)/n C1, their population covariance): the noise adds the rest
    cn = c1 * (1.0 - (n_items - 1) / (n_items * s2))
    w, v = np.linalg.eigh(0.5 * (cn + cn.T))
    a = v * np.sqrt(np.clip(w, 0.0, None))[None, :]
    pick = _balanced_picks(n_items, n, rng)
    eps = rng.normal(size=(n, X.shape[1]))
    seen = np.zeros(n_items, dtype=np.int64)
    first = np.empty(n_items, dtype=np.int64)
    for i, p in enumerate(pick):  # antithetic pairs of the picks of one row
        if seen[p] % 2:
            eps[i] = -eps[first[p]]
        else:
            first[p] = i
        seen[p] += 1
    return m + (X[pick] - m) / np.sqrt(s2) + eps @ a.T
