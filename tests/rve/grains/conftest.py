"""Synthetic parents, their DNA and clones shared by the grain tests (immutable, built once per package)."""

from __future__ import annotations

import pytest

from rve import grains as G


@pytest.fixture(scope="package")
def parents2d():
    return G.synthetic_parents(40, dim=2, seed=7, cells_across=20, rounding=(0.2, 0.8))


@pytest.fixture(scope="package")
def dna2d(parents2d):
    return G.extract_dna(parents2d)


@pytest.fixture(scope="package")
def clones2d(dna2d):
    return {
        m: G.clone(dna2d, 40, method=m, knobs=G.CloningKnobs(cells_across=20), seed=11) for m in G.METHODS
    }


@pytest.fixture(scope="package")
def parents3d():
    return G.synthetic_parents(8, dim=3, seed=2, cells_across=10, rounding=(0.3, 0.8))
