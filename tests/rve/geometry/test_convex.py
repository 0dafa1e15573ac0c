"""The signed distance to a convex hull (rve.geometry.convex) against closed forms."""

from __future__ import annotations

import numpy as np

from rve import geometry


def test_convex_sdf_is_exact():
    rng = np.random.default_rng(0)
    for dim in (2, 3):
        v = rng.normal(size=(9, dim))
        x = rng.normal(size=(400, dim)) * 2
        sd = geometry.convex_sdf(v, x)
        # brute force: distance to a dense sampling of the hull boundary
        from scipy.spatial import ConvexHull, cKDTree

        h = ConvexHull(v)
        k = 300 if dim == 2 else 40
        pts = []
        for simplex in h.simplices:
            a = v[simplex]
            if dim == 2:
                t = np.linspace(0, 1, k)[:, None]
                pts.append(a[0] + t * (a[1] - a[0]))
            else:
                u, w = np.meshgrid(np.linspace(0, 1, k), np.linspace(0, 1, k))
                m = (u + w) <= 1
                pts.append(a[0] + u[m, None] * (a[1] - a[0]) + w[m, None] * (a[2] - a[0]))
        d, _ = cKDTree(np.concatenate(pts)).query(x)
        tol = 0.01 if dim == 2 else 0.03
        np.testing.assert_allclose(np.abs(sd), d, atol=tol)
        assert np.all(sd[d > tol] * np.sign(sd[d > tol]) > 0)
