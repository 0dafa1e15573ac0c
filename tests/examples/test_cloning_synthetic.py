"""examples/cloning_synthetic.py at its smoke size: both cloning methods on 40 synthetic parents."""


def test_pca_clones_keep_the_aspect_ratio_of_40_parents(example):
    res = example("cloning_synthetic").out
    assert res["aspect_ratio_mean_error_pca"] < 0.08
    assert res["pca"]["report"].n_clones == 40
