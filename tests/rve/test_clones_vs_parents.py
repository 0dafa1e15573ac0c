"""examples/clones_vs_parents.py at the smoke size (2D, seed 0): the chain parents -> PCA clones ->
two RVEs -> consolidation -> drained biaxial shear runs, and both RVEs pass their peak (the
friction angle falls by more than a degree from its maximum before the end; at seeds 0-3 7 of the
8 RVEs do, seed 0 both). The smoke size reaches no critical state and is far too small to compare
the two friction angles (seed scatter of the difference: 4 degrees over 4 seeds); the comparison
is the full-size run of the example's docstring."""

from __future__ import annotations

import os
import sys

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__)))),
                                "examples"))
import clones_vs_parents as E  # noqa: E402


def test_smoke_rves_of_parents_and_clones_pass_their_peak():
    cfg = E.setup(smoke=True, dim=2, seeds=(0,))
    r = E.one_seed(cfg, 0)
    for kind in ("parents", "clones"):
        s = r[kind]
        assert s["peak_reached"], kind
        assert np.isfinite(s["phi_peak"]) and np.isfinite(s["phi_cs"])
        assert s["phi_cs"] < s["phi_peak"]
    assert r["report"].n_parents == cfg["n_parents"] and r["report"].n_clones == cfg["n_clones"]
