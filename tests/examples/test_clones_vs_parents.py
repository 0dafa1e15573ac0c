"""examples/clones_vs_parents.py at the smoke size (2D, seed 1): the chain parents -> PCA clones ->
two RVEs -> consolidation -> drained biaxial shear runs, and both RVEs pass their peak (the
friction angle falls by more than a degree from its maximum before the end; at seeds 0-3 7 of the
8 RVEs do after the RVE-response fix of issue 12, seed 1 both; seed 0's clone RVE peaks at 41.1
degrees and is still within a degree of it at the end). The smoke size reaches no critical state and is far too small to compare
the two friction angles (seed scatter of the difference: 4 degrees over 4 seeds); the comparison
is the full-size run of the example's docstring."""

import numpy as np


def test_smoke_rves_of_parents_and_clones_pass_their_peak(example):
    ex = example("clones_vs_parents")
    cfg, r = ex.config, ex.out["seeds"][0]
    assert r["seed"] == 1
    for kind in ("parents", "clones"):
        s = r[kind]
        assert s["peak_reached"], kind
        assert np.isfinite(s["phi_peak"]) and np.isfinite(s["phi_cs"])
        assert s["phi_cs"] < s["phi_peak"]
    assert r["report"].n_parents == cfg["n_parents"] and r["report"].n_clones == cfg["n_clones"]
