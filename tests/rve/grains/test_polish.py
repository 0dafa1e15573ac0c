"""Roundness matching by polishing (rve.grains.polish)."""

from __future__ import annotations

import numpy as np
import pytest

from rve import grains as G


def test_polish_raises_roundness_to_target():
    mesh = G.RadialMesh(2, 64)
    r = 1.0 + 0.08 * np.random.default_rng(1).normal(size=mesh.size)
    ls = G.radial_levelset(r, mesh, cells_across=20)
    r0 = G.roundness(ls)
    target = min(1.0, r0 + 0.2)
    out = G.polish(ls, target, preserve_volume=True, refine=True)
    assert out.rounds >= 1
    assert out.roundness == pytest.approx(target, abs=0.05)
    assert G.volume(out.levelset) == pytest.approx(G.volume(ls), rel=0.01)
    plain = G.polish(ls, target)
    assert plain.roundness >= target
