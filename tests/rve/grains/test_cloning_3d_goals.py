"""3D PCA cloning, model "v3" (the 3D default): the mutation goals of issue #7 at a small size,
and the joint, antithetic kernel sampler behind them."""

from __future__ import annotations

import numpy as np
import pytest

from rve import grains as G
from rve.grains.sampling import _kernel_bootstrap


def test_kernel_bootstrap_keeps_means_and_covariance_and_pairs_antithetically():
    rng = np.random.default_rng(3)
    x = rng.normal(size=(30, 2)) @ np.array([[1.0, 0.6], [0.0, 0.5]]) + [2.0, -1.0]
    out = _kernel_bootstrap(x, 600, 0.3, np.random.default_rng(4))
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
    same = _kernel_bootstrap(x, 600, 0.3, np.random.default_rng(4))
    assert np.array_equal(out, same)


@pytest.fixture(scope="module")
def small3d():
    parents = G.synthetic_parents(
        20, dim=3, seed=0, cells_across=10, size=1.0, size_cv=0.25, rounding=(0.2, 0.8)
    )
    dna = G.extract_dna(parents, mesh=G.CloningKnobs().mesh_for(3, "pca"))
    cs = G.clone(dna, 40, method="pca", knobs=G.CloningKnobs(cells_across=10), seed=1)
    return dna, cs


def test_v3_is_the_3d_default(small3d):
    _, cs = small3d
    assert cs.knobs.pca_model_for(3) == "v3"


# Bounds from the seed scatter at this size: ``python benchmarks/bench_cloning_seeds.py --dim 3
# --seeds 10 --parents 20 --clones 40 --cells 10 --methods pca`` (parents seeds 0-9, clones seeds
# 1000-1009; this test's pair, 0 / 1, is not among them) gave the signed errors, mean +- std over the
# 10 seeds, in %: aspect ratio mean -0.08 +- 0.30, spread +1.06 +- 1.85; diameter mean -0.01 +- 0.03,
# spread +1.29 +- 1.90; roundness mean +9.31 +- 0.95; V/S mean -0.48 +- 0.77, spread -0.92 +- 3.20;
# sphericity mean +4.94 +- 1.02. Each bound is |mean| + 3 sd with the sd at the upper end of its 95 %
# confidence interval from 10 samples (1.83 x the sample sd): |mean| + 5.49 sd.
BOUNDS = {  # quantity: (mean error, std error) bounds, fractions; None: not asserted
    "aspect_ratio": (0.0175, 0.112),
    "equivalent_diameter": (0.0017, 0.117),
    "roundness": (0.145, None),
    "volume_surface_ratio": (0.047, 0.185),
    "sphericity": (0.105, None),
}


def test_v3_mutation_errors_within_the_seed_scatter(small3d):
    """Issue #7's goals are means within 2 % and spreads within 5 %. v3 imposes the diameter and
    the proportions on each clone, so their mean errors are near zero by construction; the
    roundness is polished towards sampled targets but almost every embryo (99 %) is already
    rounder than its target at the corner smoothing of rve.grains (0.15 r_in), so the
    roundness mean is about 9 % too high and misses the goal (docs/morphology.md); V/S and the
    sphericity are not used by the cloning. The roundness spread is not asserted (its scatter,
    10.6 % over the seeds, is larger than any goal)."""
    dna, cs = small3d
    rep = G.mutation_report(dna, cs)
    for q, (m, sd) in BOUNDS.items():
        row = rep.rows[q]
        assert row["mean_error"] < m, (q, row["mean_error"])
        if sd is not None:
            assert row["std_error"] < sd, (q, row["std_error"])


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
