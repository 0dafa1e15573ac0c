"""The mutation report (rve.grains.report) against hand-computed errors, and radius-field spectra."""

from __future__ import annotations

import numpy as np
import pytest

from rve import grains as G


def test_mutation_report_against_hand_computed_errors():
    """Three parent and four clone ellipses of known semi-axes: aspect ratio b / a and equivalent
    diameter 2 sqrt(a b) are analytic, and the report's errors are recomputed here from them by
    hand (mean, ddof=1 std, linear-interpolated percentiles for C_u and C_c, the two-sample KS
    distance); the measured level sets carry a discretization error of ~0.1 %."""
    from rve import geometry

    par = [(1.0, 0.5), (2.0, 1.6), (3.0, 3.0)]
    clo = [(1.5, 0.9), (2.5, 1.5), (2.0, 2.0), (3.5, 2.1)]

    def levelsets(ab):
        return [geometry.ellipse(a, b, spacing=b / 60) for a, b in ab]

    rep = G.mutation_report(levelsets(par), levelsets(clo))

    def stats(ab):
        ab = np.array(ab)
        return {"aspect_ratio": ab[:, 1] / ab[:, 0], "equivalent_diameter": 2 * np.sqrt(ab[:, 0] * ab[:, 1])}

    sp, sc = stats(par), stats(clo)
    for q in ("aspect_ratio", "equivalent_diameter"):
        pm, cm = sp[q].mean(), sc[q].mean()
        ps, cs = sp[q].std(ddof=1), sc[q].std(ddof=1)
        row = rep.rows[q]
        assert row["mean_error"] == pytest.approx(abs(cm - pm) / pm, abs=3e-3), q
        assert row["std_error"] == pytest.approx(abs(cs - ps) / ps, abs=1e-2), q
    # KS distance of the diameters: the largest gap between the two empirical CDFs
    grid = np.sort(np.concatenate([sp["equivalent_diameter"], sc["equivalent_diameter"]]))
    cdf = [
        np.searchsorted(np.sort(x), grid, side="right") / len(x)
        for x in (sp["equivalent_diameter"], sc["equivalent_diameter"])
    ]
    assert rep.rows["equivalent_diameter"]["ks"] == pytest.approx(np.max(np.abs(cdf[0] - cdf[1])), abs=1e-12)

    def gradation(d):
        d = np.sort(d)

        def pct(p):  # linear interpolation between order statistics (numpy's default)
            x = (len(d) - 1) * p / 100
            i = int(np.floor(x))
            return d[i] + (x - i) * (d[min(i + 1, len(d) - 1)] - d[i])

        d10, d30, d60 = pct(10), pct(30), pct(60)
        return d60 / d10, d30**2 / (d10 * d60)

    (cu_p, cc_p), (cu_c, cc_c) = gradation(sp["equivalent_diameter"]), gradation(sc["equivalent_diameter"])
    assert rep.gradation["cu_error"] == pytest.approx(abs(cu_c - cu_p) / cu_p, abs=5e-3)
    assert rep.gradation["cc_error"] == pytest.approx(abs(cc_c - cc_p) / cc_p, abs=5e-3)
    assert rep.n_parents == 3 and rep.n_clones == 4 and "aspect_ratio" in rep.table()


def test_radius_spectrum_of_an_ellipse():
    """r(theta) = R / mean R - 1 of an ellipse of small eccentricity is eps cos(2 theta) to first
    order, eps = (a - b) / (a + b): its power sits in mode 2, eps^2 / 2, and the odd modes vanish."""
    from rve import geometry

    a, b = 1.0, 0.9
    d = G.describe(geometry.ellipse(a, b, spacing=0.01))
    p = G.radius_spectrum([d], degrees=4)
    eps = (a - b) / (a + b)
    assert p[1] == pytest.approx(eps**2 / 2, rel=0.03)
    assert p[0] < 1e-3 * p[1] and p[2] < 1e-3 * p[1]
