"""examples/image_pipeline.py at the smoke size: a synthetic scan of 8 touching grains (blur 1 px,
noise 0.15) -> Otsu threshold -> watershed -> labels -> level sets -> descriptors -> clones.

Asserted against the known grains (their exact level sets, same descriptor definitions), with
tolerances in pixels of the scan (g) over each grain's inscribed radius r_in:

* all 8 grains recovered, each true grain matched by exactly one label;
* equivalent diameter within 1.5 px of boundary shift, |dD/D| <= 1.5 g / r_in;
* sphericity and aspect ratio within 4 px, |dS| <= 4 S g / r_in (the staircase and the noise move
  each radius by about a pixel, the watershed line at a contact by up to about two more);
* the mean roundness within 3 px of corner radius, 3 g / mean r_in (a single grain can gain or lose
  a marginal corner, which moves its roundness by more; the mean is what cloning uses).

These bounds hold on the 10 seeds of ``benchmarks/bench_image_pipeline.py --smoke --seeds 10``
wherever no two grains merged (worst grain: D 0.98, S 3.36, AR 1.53 px); in 2 of the 10 seeds two
grains touching along a face merge into one label (docs/morphology.md).
"""

import numpy as np
import pytest


def test_all_grains_recovered_one_to_one(example):
    result = example("image_pipeline").out
    assert result["n_scanned"] == 8
    assert result["n_recovered"] == 8
    assert sorted(result["matched"]) == list(range(8))


def test_descriptors_match_the_true_grains(example):
    result = example("image_pipeline").out
    h = result["pixel"]
    for got, true in result["pairs"]:
        k = h / got.inscribed_radius
        assert got.equivalent_diameter == pytest.approx(true.equivalent_diameter, rel=1.5 * k)
        assert got.sphericity == pytest.approx(true.sphericity, abs=4 * true.sphericity * k)
        assert got.aspect_ratio == pytest.approx(true.aspect_ratio, abs=4 * true.aspect_ratio * k)
    true_r, got_r = result["mean_roundness"]
    assert got_r == pytest.approx(true_r, abs=3 * h / (result["mean_r_in_px"] * h))


def test_clones_from_the_recovered_grains(example):
    result = example("image_pipeline").out
    cs = result["clones"]
    assert len(cs) == 16 and all(ls.dim == 2 for ls in cs.levelsets)
    rep = result["report"]
    assert rep.n_parents == 8 and rep.n_clones == 16
    # the PCA clones keep the recovered grains' size: at 8 parents the mean diameter's sampling
    # error is about std / sqrt(8) = 7 % of the mean (the parents' spread is 20 %)
    d = rep.rows["equivalent_diameter"]
    sampling = d["parent_std"] / d["parent_mean"] / np.sqrt(8)
    assert d["clone_mean"] == pytest.approx(d["parent_mean"], rel=2 * sampling)
