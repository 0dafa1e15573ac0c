"""The cloning's random draws (rve.grains.sampling)."""

from __future__ import annotations

import numpy as np
import pytest

from rve.grains.sampling import _balanced_picks


def test_balanced_picks_use_every_parent_equally():
    rng = np.random.default_rng(0)
    idx = _balanced_picks(7, 23, rng)
    counts = np.bincount(idx, minlength=7)
    assert idx.shape == (23,) and counts.min() == 3 and counts.max() == 4


# The draws below are statistical: each bound is a number of standard errors derived on paper for
# the sample size used (4 standard errors: a seeded draw outside it is a 1-in-16000 event of a
# correct sampler), not fitted to the draw.
N = 40000


def test_balanced_picks_are_shuffled_rounds():
    idx = _balanced_picks(5, 12, np.random.default_rng(1))
    assert sorted(np.bincount(idx, minlength=5)) == [2, 2, 2, 3, 3]
    assert not np.all(np.diff(idx) >= 0)  # in random order, not sorted
    assert np.array_equal(np.sort(_balanced_picks(4, 8, np.random.default_rng(2))), [0, 0, 1, 1, 2, 2, 3, 3])


def test_histogram_sampling_follows_the_histogram():
    """Values on [2, 3] with three times as many in the upper half (the lower ten at 2.0 and 2.1):
    two bins of densities 0.5 and 1.5. A draw falls in the upper half with probability 3/4
    (binomial standard error sqrt(3/16 / N)) and is uniform within its bin (the lower bin's mean is
    2.25, sd of the mean 0.5 / sqrt(12 n), wherever its values sit); every draw lies in the data
    range; a constant sample gives the constant, a sample symmetric about 0 does not."""
    from rve.grains.sampling import _sample_histogram

    v = np.concatenate([[2.0], np.full(9, 2.1), np.linspace(2.5, 3.0, 30)])
    x = _sample_histogram(v, N, np.random.default_rng(3), bins=2)
    assert x.shape == (N,) and x.min() >= 2.0 and x.max() <= 3.0
    frac = np.mean(x >= 2.5)
    assert abs(frac - 0.75) < 4 * np.sqrt(0.75 * 0.25 / N)
    lo = x[x < 2.5]
    assert abs(lo.mean() - 2.25) < 4 * 0.5 / np.sqrt(12 * len(lo))
    assert np.array_equal(_sample_histogram(np.full(5, 2.5), 7, np.random.default_rng(0)), np.full(7, 2.5))
    sym = _sample_histogram(np.linspace(-1.0, 1.0, 21), 200, np.random.default_rng(4))  # default bins
    assert sym.min() >= -1.0 and sym.max() <= 1.0 and sym.std() > 0.4  # uniform on [-1, 1]: sd 0.577


def test_smooth_bootstrap_keeps_mean_and_variance():
    """Kernel noise of width h added to a resampled value and shrunk by 1 / sqrt(1 + h^2 / s^2):
    E[x] = m and Var[x] = (s^2 + h^2) / (1 + h^2 / s^2) = s^2 exactly (on paper), so the unclipped
    draw's mean and variance are the data's within their standard errors (s / sqrt(N); the
    variance's, for data of kurtosis near 3, s^2 sqrt(2 / N)); clipped, it stays in the data range."""
    from rve.grains.sampling import _sample_smooth_bootstrap

    v = np.random.default_rng(5).gamma(3.0, 1.0, 60)
    m, s = v.mean(), v.std()
    x = _sample_smooth_bootstrap(v, N, np.random.default_rng(6), clip=False)
    assert abs(x.mean() - m) < 4 * s / np.sqrt(N)
    assert abs(x.var() / s**2 - 1) < 4 * np.sqrt(2 / N) * 1.5  # 1.5: the gamma(3) kurtosis (5) over 3
    # the kernel adds noise: draws are not the data values
    assert len(np.intersect1d(x, v)) == 0
    xc = _sample_smooth_bootstrap(v, N, np.random.default_rng(6))
    assert xc.min() >= v.min() and xc.max() <= v.max()
    assert np.array_equal(np.clip(x, v.min(), v.max()), xc)
    # balanced: each value picked N / 60 times, so the mean before the kernel is m exactly and the
    # draw's mean is off only by the kernel noise (sd h / sqrt(N), h < s)
    xb = _sample_smooth_bootstrap(v, N, np.random.default_rng(7), clip=False, balanced=True)
    assert abs(xb.mean() - m) < 4 * s / np.sqrt(N) / 2
    assert np.array_equal(
        _sample_smooth_bootstrap(np.full(4, 1.5), 3, np.random.default_rng(0)), np.full(3, 1.5)
    )


def test_smooth_bootstrap_bandwidth_is_silvermans():
    """200 zeros and 200 ones: s = 0.5, IQR = 1 (IQR / 1.34 > s), so Silverman's h = 0.9 x 0.5 x
    400^(-1/5) = 0.1358, and a draw is m + (v_pick + h z - m) / sqrt(1 + h^2 / s^2): normal around
    the shrunk values 0.5 +- 0.5 / sqrt(1 + (h / s)^2), 3.7 h apart from the midpoint, with standard
    deviation h / sqrt(1 + (h / s)^2). The spread recovered from the draw is h within its standard
    error (1 / sqrt(2 N) relative; the draws past the midpoint, 1e-4 of them, change it by 0.2 %)."""
    from rve.grains.sampling import _sample_smooth_bootstrap

    h = 0.9 * 0.5 * 400 ** (-0.2)
    shrink = 1 / np.sqrt(1 + (h / 0.5) ** 2)
    v = np.repeat([0.0, 1.0], 200)
    x = _sample_smooth_bootstrap(v, N, np.random.default_rng(8), clip=False, balanced=True)
    centre = np.where(x > 0.5, 0.5 + 0.5 * shrink, 0.5 - 0.5 * shrink)
    noise = (x - centre) / shrink
    assert abs(noise.std() / h - 1) < 4 / np.sqrt(2 * N) + 0.002


def test_smooth_bootstrap_third_moment_and_small_samples():
    """The draw's third central moment is the data's over (1 + h^2 / s^2)^(3/2) (the kernel noise
    is symmetric and independent of the pick), h Silverman's 0.9 min(s, IQR / 1.34) n^(-1/5); a
    mirrored draw would flip its sign. Standard error of the sample third moment: sqrt(E[d^6] / N).
    Two values are enough for a spread (only one value gives the mean)."""
    from rve.grains.sampling import _sample_smooth_bootstrap

    v = np.random.default_rng(5).gamma(3.0, 1.0, 60)
    m, s = v.mean(), v.std()
    iqr = np.subtract(*np.percentile(v, [75, 25]))
    h = 0.9 * min(s, iqr / 1.34) * 60 ** (-0.2)
    x = _sample_smooth_bootstrap(v, N, np.random.default_rng(13), clip=False)
    mu3 = np.mean((v - m) ** 3) / (1 + (h / s) ** 2) ** 1.5
    d = x - m
    assert abs(np.mean(d**3) - mu3) < 4 * np.sqrt(np.mean(d**6) / N)
    assert mu3 > 8 * np.sqrt(np.mean(d**6) / N)  # the test tells a mirrored draw
    two = _sample_smooth_bootstrap(np.array([0.0, 1.0]), 50, np.random.default_rng(0), clip=False)
    assert two.std() > 0.3  # s = 0.5 kept
    assert np.array_equal(
        _sample_smooth_bootstrap(np.array([2.0]), 3, np.random.default_rng(0)), np.full(3, 2.0)
    )


def test_smooth_bootstrap_bandwidth_from_the_iqr():
    """100 zeros, 200 halves, 100 ones: s = sqrt(0.125) = 0.354; numpy's linear percentiles of the
    400 sorted values give 0.375 and 0.625 (positions 99.75 and 299.25), IQR = 0.25, and IQR / 1.34
    = 0.187 < s, so h = 0.9 x 0.187 x 400^(-1/5) = 0.0507. The three shrunk values (spacing 0.5 /
    sqrt(1 + (h / s)^2)) stand ten h apart, so each draw's noise is its distance to the nearest: its
    standard deviation is h within 1 / sqrt(2 N) relative. With IQR = 0 (most values equal) the
    kernel falls back to s and still spreads the draws."""
    from rve.grains.sampling import _sample_smooth_bootstrap

    v = np.repeat([0.0, 0.5, 1.0], [100, 200, 100])
    s = np.sqrt(0.125)
    assert np.percentile(v, [25, 75]).tolist() == [0.375, 0.625]
    h = 0.9 * (0.25 / 1.34) * 400 ** (-0.2)
    shrink = 1 / np.sqrt(1 + (h / s) ** 2)
    x = _sample_smooth_bootstrap(v, N, np.random.default_rng(14), clip=False, balanced=True)
    centres = 0.5 + np.array([-0.5, 0.0, 0.5]) * shrink
    near = centres[np.argmin(np.abs(x[:, None] - centres[None, :]), axis=1)]
    assert abs(((x - near) / shrink).std() / h - 1) < 4 / np.sqrt(2 * N)
    flat = np.concatenate([np.zeros(90), np.linspace(1.0, 2.0, 10)])  # IQR 0, s > 0
    y = _sample_smooth_bootstrap(flat, 1000, np.random.default_rng(15), clip=False)
    assert np.mean(np.isin(y, flat)) == 0.0 and np.std(y[np.abs(y) < 0.5]) > 0.01


def test_truncated_normal_moments():
    """|z| <= 1 always, mean 0, and the variance of a unit normal truncated at 1:
    1 - 2 phi(1) / (2 Phi(1) - 1) = 0.29113 (phi(1) = 0.24197, 2 Phi(1) - 1 = 0.68269)."""
    from math import erf, exp, pi, sqrt

    from rve.grains.sampling import _truncated_normal

    z = _truncated_normal((N // 2, 2), 1.0, np.random.default_rng(9))
    assert z.shape == (N // 2, 2) and np.abs(z).max() <= 1.0
    var = 1 - 2 * exp(-0.5) / sqrt(2 * pi) / erf(1 / sqrt(2))
    assert var == pytest.approx(0.29113, abs=1e-5)
    # the variance of z^2 for |z| <= 1 is below E[z^4] <= var: a standard error under sqrt(var / N)
    assert abs(z.var() - var) < 4 * np.sqrt(var / N)
    assert abs(z.mean()) < 4 * np.sqrt(var / N)


def test_kernel_bootstrap_antithetic_pairs_and_zero_width():
    """The second pick of a row gets the negated noise of the first: the two clones of a row are
    symmetric about the row's shrunk value m + (x - m) / sqrt(1 + h^2). With h = 0 nothing is shrunk
    and the noise only restores the ddof = 1 covariance: C1 (1 - (n - 1) / n) = C1 / n."""
    from rve.grains.sampling import _kernel_bootstrap

    rng = np.random.default_rng(10)
    X = rng.normal(size=(6, 2)) @ np.array([[1.0, 0.4], [0.0, 0.7]])
    h = 0.5
    out = _kernel_bootstrap(X, 12, h, np.random.default_rng(11))
    shrunk = X.mean(axis=0) + (X - X.mean(axis=0)) / np.sqrt(1 + h * h)
    # each row is picked twice (12 = 2 x 6): find the two clones of each by their symmetric pair
    noise_sum = np.zeros(6)
    for r in range(6):
        d = out - shrunk[r]
        pairs = [(i, j) for i in range(12) for j in range(i + 1, 12) if np.allclose(d[i], -d[j], atol=1e-12)]
        assert len(pairs) == 1, r
        noise_sum[r] = np.abs(d[pairs[0][0]]).sum()
    assert np.all(noise_sum > 1e-6)  # the pair differs: it is not the row itself
    # h = 0: the noise covariance is C1 / n, so the clones' covariance is C1 in expectation
    big = _kernel_bootstrap(X, 60000, 0.0, np.random.default_rng(12))
    c1 = np.cov(X, rowvar=False, ddof=1)
    # balanced picks of 60000 = 10000 x 6 rows carry the rows' population covariance C1 (n - 1) / n
    # exactly, the antithetic noise adds no cross term and C1 / n with its own sampling error
    # (C1 / n) sqrt(2 / 60000)
    tol = 4 * np.abs(c1).max() / 6 * np.sqrt(2 / 60000) * 2
    np.testing.assert_allclose(np.cov(big, rowvar=False, ddof=0), c1, atol=tol)
