"""Geometric stochastic cloning (rve.grains.cloning, thesis Ch. 4): deterministic, valid grains,
the parents' statistics, knobs."""

from __future__ import annotations

import numpy as np
import pytest

from rve import grains as G


def test_clone_is_deterministic(dna2d):
    kn = G.CloningKnobs(cells_across=16)
    for method in G.METHODS:
        a = G.clone(dna2d, 3, method=method, knobs=kn, seed=42)
        b = G.clone(dna2d, 3, method=method, knobs=kn, seed=42)
        for x, y in zip(a.levelsets, b.levelsets):
            np.testing.assert_array_equal(x.phi, y.phi)
            np.testing.assert_array_equal(x.origin, y.origin)
        c = G.clone(dna2d, 3, method=method, knobs=kn, seed=43)
        assert not all(
            x.shape == y.shape and np.array_equal(x.phi, y.phi) for x, y in zip(a.levelsets, c.levelsets)
        )


def test_clones_are_valid_grains(clones2d):
    for cs in clones2d.values():
        assert len(cs) == 40
        for ls, d in zip(cs.levelsets, cs.descriptors):
            assert np.any(ls.phi < 0)
            np.testing.assert_allclose(d.centroid, 0.0, atol=1e-6)  # centred at the centroid
            assert 0 < d.roundness <= 1 and 0 < d.aspect_ratio <= 1


def test_clone_statistics_follow_the_parents(dna2d, clones2d):
    """Loose but meaningful at 40 parents / 40 clones (sampling alone gives a few per cent)."""
    rep = G.mutation_report(dna2d, clones2d["pca"])
    r = rep.rows
    assert r["aspect_ratio"]["mean_error"] < 0.08
    assert r["roundness"]["mean_error"] < 0.08
    assert r["equivalent_diameter"]["mean_error"] < 0.08
    assert r["volume_surface_ratio"]["mean_error"] < 0.10
    assert max(v["std_error"] for v in r.values()) < 0.35
    assert all(v["ks_pvalue"] > 0.01 for v in r.values())
    # the thesis method: embryos are rough, polishing reaches the sorted targets from below
    th = clones2d["thesis"]
    final = np.array([d.roundness for d in th.descriptors])
    reached = th.embryo_roundness < th.target_roundness
    assert np.all(final[reached] >= th.target_roundness[reached] - 1e-12)
    rep_t = G.mutation_report(dna2d, th)
    assert rep_t.rows["aspect_ratio"]["mean_error"] < 0.1


def test_clone_3d_smoke(parents3d):
    kn = G.CloningKnobs(cells_across=10, mesh=G.RadialMesh(3, 16, 8))
    for method in G.METHODS:
        cs = G.clone(parents3d, 2, method=method, knobs=kn, seed=1)
        assert len(cs) == 2 and cs.mesh.name == "sphere-16x(8+poles)"
        for ls, d in zip(cs.levelsets, cs.descriptors):
            assert ls.dim == 3 and np.any(ls.phi < 0)
            assert 0 < d.aspect_ratio <= 1 and 0 < d.roundness <= 1


def test_output_grid_and_dtype_knobs(dna2d):
    kn = G.CloningKnobs(cells_across=16, output_cells=30, dtype="float32")
    cs = G.clone(dna2d, 2, method="pca", knobs=kn, seed=3)
    for ls, d in zip(cs.levelsets, cs.descriptors):
        assert ls.phi.dtype == np.float32
        ext = d.principal_dimensions[-1]
        assert ext / ls.spacing == pytest.approx(30, rel=0.1)


def test_cloning_bad_inputs(dna2d, parents2d):
    for kw, name in [
        (dict(cells_across=3), "cells_across"),
        (dict(mesh="16x8"), "mesh"),
        (dict(truncation=0.0), "truncation"),
        (dict(output_cells=2), "output_cells"),
        (dict(roundness_points=4), "roundness_points"),
        (dict(attack=1.5), "attack"),
        (dict(polish_iterations=0), "polish_iterations"),
        (dict(interpolation="spline"), "interpolation"),
        (dict(pca_variance=0.0), "pca_variance"),
        (dict(pca_bandwidth=-1.0), "pca_bandwidth"),
        (dict(pca_model="v4"), "pca_model"),
        (dict(pca_variance=1.5), "pca_variance"),
        (dict(dtype="float16"), "dtype"),
    ]:
        with pytest.raises(ValueError, match=name):
            G.CloningKnobs(**kw)
    with pytest.raises(ValueError, match="method"):
        G.clone(dna2d, 2, method="genetic")
    with pytest.raises(ValueError, match="n"):
        G.clone(dna2d, 0)
    with pytest.raises(ValueError, match="source"):
        G.clone([], 2)
    with pytest.raises(ValueError, match="mesh"):
        G.clone(parents2d[:3], 1, knobs=G.CloningKnobs(mesh=G.RadialMesh.thesis()))
    with pytest.raises(ValueError, match="parents"):
        G.extract_dna([parents2d[0], "grain"])
    with pytest.raises(ValueError, match="values"):
        G.radial_levelset(np.ones(5), G.RadialMesh(2, 64))


def test_knobs_dict_round_trip():
    k = G.CloningKnobs(
        cells_across=30,
        mesh=G.RadialMesh(3, 32, 16),
        truncation=2.0,
        attack=0.3,
        pca_model="v2",
        pca_variance=0.9,
    )
    assert G.CloningKnobs.from_dict(k.to_dict()) == k
