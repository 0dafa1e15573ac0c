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
    """Values 0..1 with three times as many in the upper half: two bins of densities 0.5 and 1.5.
    A draw falls in the upper half with probability 3/4 (binomial standard error sqrt(3/16 / N));
    every draw lies in the data range; a constant sample gives the constant."""
    from rve.grains.sampling import _sample_histogram

    v = np.concatenate([np.linspace(0.0, 0.49, 10), np.linspace(0.5, 1.0, 30)])
    x = _sample_histogram(v, N, np.random.default_rng(3), bins=2)
    assert x.shape == (N,) and x.min() >= 0.0 and x.max() <= 1.0
    frac = np.mean(x >= 0.5)
    assert abs(frac - 0.75) < 4 * np.sqrt(0.75 * 0.25 / N)
    # within a bin the draw is uniform: the lower bin's mean is 0.25 (sd of the mean 0.5 / sqrt(12 n))
    lo = x[x < 0.5]
    assert abs(lo.mean() - 0.25) < 4 * 0.5 / np.sqrt(12 * len(lo))
    assert np.array_equal(_sample_histogram(np.full(5, 2.5), 7, np.random.default_rng(0)), np.full(7, 2.5))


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
    np.testing.assert_allclose(
        np.cov(big, rowvar=False), c1, atol=4 * np.abs(c1).max() * np.sqrt(2 / 60000) * 2
    )
