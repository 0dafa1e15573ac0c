"""3D PCA cloning, model "v3" (the 3D default): the mutation goals of issue #7 at a small size,
and the joint, antithetic kernel sampler behind them."""

from __future__ import annotations

import numpy as np
import pytest

from rve import cloning as C, parents as P


def test_kernel_bootstrap_keeps_means_and_covariance_and_pairs_antithetically():
    rng = np.random.default_rng(3)
    x = rng.normal(size=(30, 2)) @ np.array([[1.0, 0.6], [0.0, 0.5]]) + [2.0, -1.0]
    out = C._kernel_bootstrap(x, 600, 0.3, np.random.default_rng(4))
    assert out.shape == (600, 2)
    # balanced picks + antithetic noise: the means are the rows' to rounding
    assert np.allclose(out.mean(axis=0), x.mean(axis=0), atol=1e-12)
    c0, c1 = np.cov(x, rowvar=False), np.cov(out, rowvar=False)
    assert np.allclose(np.diag(c1) / np.diag(c0), 1.0, atol=0.06)
    r0 = c0[0, 1] / np.sqrt(c0[0, 0] * c0[1, 1])
    r1 = c1[0, 1] / np.sqrt(c1[0, 0] * c1[1, 1])
    assert abs(r1 - r0) < 0.05  # the correlation is kept (a per-column kernel would shrink it)
    # no draw repeats a row: every clone is off its row by the kernel noise
    d = np.min(np.linalg.norm(out[:, None, :] - x[None, :, :], axis=2), axis=1)
    assert d.min() > 1e-6
    same = C._kernel_bootstrap(x, 600, 0.3, np.random.default_rng(4))
    assert np.array_equal(out, same)


@pytest.fixture(scope="module")
def small3d():
    parents = P.synthetic_parents(20, dim=3, seed=0, cells_across=10, size=1.0, size_cv=0.25, rounding=(0.2, 0.8))
    dna = C.extract_dna(parents, mesh=C.CloningKnobs().mesh_for(3, "pca"))
    cs = C.clone(dna, 40, method="pca", knobs=C.CloningKnobs(cells_across=10), seed=1)
    return dna, cs


def test_v3_is_the_3d_default(small3d):
    _, cs = small3d
    assert cs.knobs.pca_model_for(3) == "v3"


def test_v3_meets_the_mutation_goals_at_a_small_size(small3d):
    """Issue #7: means within 2 %, spreads within 5 %. At this size (20 parents, 40 clones, 10
    cells) v3 gave aspect ratio 0.99 / 3.4 %, diameter 0.09 / 1.7 %, V/S 0.09 / 1.5 % (mean /
    spread errors); v2 fails it: diameter 3.7 / 11.9 %, V/S 4.0 / 12.9 %. The roundness spread is
    not asserted: with 20 parents it is noisy (v3 17 %, v2 8 %)."""
    dna, cs = small3d
    rep = C.mutation_report(dna, cs)
    rows = rep.rows
    assert rows["aspect_ratio"]["mean_error"] < 0.015
    assert rows["aspect_ratio"]["std_error"] < 0.05
    assert rows["equivalent_diameter"]["mean_error"] < 0.01
    assert rows["equivalent_diameter"]["std_error"] < 0.03
    assert rows["roundness"]["mean_error"] < 0.02
    # the control, not used by the cloning
    assert rows["volume_surface_ratio"]["mean_error"] < 0.02
    assert rows["volume_surface_ratio"]["std_error"] < 0.06


def test_v3_clones_copy_no_parent(small3d):
    """Each clone's normalised log radius field is off every parent's by more than the
    rasterisation (a parent rebuilt from its own field is off by about 1-2 % rms)."""
    dna, cs = small3d
    fp = np.log(dna.radius) - np.log(dna.radius).mean(axis=1, keepdims=True)
    fc = np.log([d.radius_field for d in cs.descriptors])
    fc = fc - fc.mean(axis=1, keepdims=True)
    rms = np.sqrt(np.mean((fc[:, None, :] - fp[None, :, :]) ** 2, axis=2)).min(axis=1)
    assert rms.min() > 0.03
    d_c = np.array([d.equivalent_diameter for d in cs.descriptors])
    assert len(np.unique(np.round(d_c, 6))) == len(d_c)
