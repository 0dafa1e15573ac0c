"""examples/cloning_synthetic.py at its smoke size: both cloning methods on 40 synthetic parents."""

from example_runs import number_scatter

#: a value outside mean +- K sd of the measured seed scatter (tests/examples/seed_scatter.json,
#: ``python tools/seed_scatter.py --seeds 0-7 --examples cloning_synthetic --json ...``) is a
#: 1-in-2000 draw of a normal scatter: a changed response, not a seed
K = 3.5


def test_pca_clones_keep_the_aspect_ratio_of_40_parents(example):
    """The relative error of the PCA clones' mean aspect ratio (40 parents, 40 clones, seed 0)
    within the scatter of the parents' seeds (was: below 8 %, picked)."""
    res = example("cloning_synthetic").out
    n, m, sd = number_scatter("cloning_synthetic")
    assert n == 8
    assert m - K * sd < res["aspect_ratio_mean_error_pca"] < m + K * sd, (
        res["aspect_ratio_mean_error_pca"],
        m,
        sd,
    )
    assert res["pca"]["report"].n_clones == 40
