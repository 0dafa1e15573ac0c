"""Which clones go into a packing (rve.grains.selection)."""

from __future__ import annotations

import numpy as np
import pytest

from rve.grains import CloningKnobs, clone, select_clones, synthetic_parents


def test_select_clones_filters_and_reports():
    parents = synthetic_parents(6, dim=2, seed=3, cells_across=16)
    cs = clone(parents, 8, method="pca", knobs=CloningKnobs(cells_across=16), seed=0)
    el = cs.elongation
    lim = float(np.median(el))
    sel = select_clones(cs, max_elongation=lim)
    assert len(sel) == int(np.sum(el <= lim)) and np.all(sel.elongation <= lim)
    assert sel.levelsets[0] is cs.levelsets[int(np.argmax(el <= lim))]
    two = select_clones(cs, count=2)
    assert len(two) == 2 and two.polish_rounds.shape == (2,)
    with pytest.raises(ValueError, match="max_elongation"):
        select_clones(cs, max_elongation=0.5)
    with pytest.raises(ValueError, match="count"):
        select_clones(cs, max_elongation=float(el.min()), count=len(cs))
