"""Method "pca" of the cloning (rve.grains.pca): the linear model, its defaults and the proportion map."""

from __future__ import annotations

import numpy as np
import pytest

from rve import grains as G
from rve.grains.dna import _ellipsoid_radius
from rve.grains.pca import _pca, _stretched_field


def test_pca_targets_are_met(clones2d):
    cs = clones2d["pca"]
    final = np.array([d.roundness for d in cs.descriptors])
    reach = cs.embryo_roundness < cs.target_roundness
    assert np.median(np.abs(final[reach] - cs.target_roundness[reach])) < 0.02


@pytest.mark.parametrize("size", ["separate", "joint"])
def test_pca_model_reconstructs_the_parents(dna2d, size):
    """mean + Z basis + residual is every parent's log radius field exactly; with "separate" the
    first score is the parent's mean log radius (its size) and the shape components are
    orthogonal to it."""
    mu, basis, Z, resid = _pca(dna2d, 0.9, size)
    f = np.log(dna2d.radius)
    assert np.allclose(mu + Z @ basis + resid, f, atol=1e-10)
    if size == "separate":
        s = f.mean(axis=1)
        assert np.allclose(Z[:, 0], s - s.mean())
        assert np.allclose(basis[0], 1.0) and np.allclose(basis[1:].sum(axis=1), 0.0, atol=1e-10)


def test_pca_model_defaults_by_dimension():
    k = G.CloningKnobs()
    assert k.pca_model_for(2) == "v1" and k.pca_model_for(3) == "v3"
    assert k.pca_variance_for("v1") == 0.95 and k.pca_variance_for("v2") == 0.8
    assert k.pca_variance_for("v3") == 0.8
    assert G.CloningKnobs(pca_model="v1").pca_model_for(3) == "v1"
    assert G.CloningKnobs(pca_variance=0.9).pca_variance_for("v2") == 0.9


@pytest.mark.parametrize("model", ["v2", "v3"])
def test_pca_v2_v3_clones_2d_are_valid(dna2d, model):
    cs = G.clone(dna2d, 6, method="pca", knobs=G.CloningKnobs(cells_across=20, pca_model=model), seed=4)
    assert len(cs) == 6
    for d in cs.descriptors:
        assert np.isfinite(d.aspect_ratio) and 0 < d.roundness <= 1


def test_stretched_field_maps_an_ellipsoid_to_an_ellipsoid():
    """The proportion correction of PCA clones: x -> T x of a star-shaped radius field."""
    mesh = G.RadialMesh(3, 48, 24)
    d = mesh.directions()
    semi = np.array([1.0, 0.7, 0.5])
    c = np.array([1.2, 1.0, 1 / 1.2])
    got = _stretched_field(_ellipsoid_radius(d, semi), mesh, np.diag(c), "cubic")
    want = _ellipsoid_radius(d, semi * c)
    assert np.max(np.abs(got / want - 1)) < 0.01
    assert np.allclose(_stretched_field(want, mesh, np.eye(3), "linear"), want)
