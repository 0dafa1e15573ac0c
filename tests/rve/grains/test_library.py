"""Clone libraries (rve.grains.library): round trip, format and version checks, bad inputs."""

from __future__ import annotations

import os

import numpy as np
import pytest

from rve import grains as G


def test_library_round_trip(tmp_path, clones2d, parents3d):
    cs = clones2d["pca"]
    path = G.save_clones(tmp_path / "lib2d.npz", cs)
    lib = G.load_library(path)
    assert lib.version == G.VERSION and len(lib) == len(cs)
    assert lib.meta["method"] == "pca" and lib.meta["seed"] == 11
    assert G.CloningKnobs.from_dict(lib.meta["knobs"]) == cs.knobs
    for a, b in zip(cs.levelsets, lib.levelsets):
        np.testing.assert_array_equal(a.phi, b.phi)
        np.testing.assert_array_equal(a.origin, b.origin)
        assert a.spacing == b.spacing
    for a, b in zip(cs.descriptors, lib.descriptors):
        assert a.roundness == b.roundness and a.n_corners == b.n_corners and a.mesh == b.mesh
        np.testing.assert_array_equal(a.corner_radii, b.corner_radii)
        np.testing.assert_array_equal(a.radius_field, b.radius_field)
    levelsets, descriptors = lib
    assert len(levelsets) == len(descriptors)
    # 3D, float32, no descriptors
    p3 = G.save_library(tmp_path / "lib3d.npz", parents3d[:2], None, {"note": "synthetic"}, dtype="float32")
    lib3 = G.load_library(p3)
    assert lib3.descriptors is None and lib3.meta == {"note": "synthetic"}
    assert lib3.levelsets[0].phi.dtype == np.float32 and lib3.levelsets[0].dim == 3
    np.testing.assert_allclose(lib3.levelsets[1].phi, parents3d[1].phi, rtol=1e-6, atol=1e-7)
    assert not [f for f in os.listdir(tmp_path) if f.endswith(".tmp")]


def test_library_version_and_format_checked(tmp_path, parents2d):
    import json

    path = G.save_library(tmp_path / "lib.npz", parents2d[:2])

    def rewrite(**changes):
        with np.load(path) as z:
            d = {k: z[k] for k in z.files}
        head = json.loads(bytes(d["meta"]).decode())
        head.update(changes)
        d["meta"] = np.frombuffer(json.dumps(head).encode(), dtype=np.uint8)
        np.savez(path, **d)

    lib = G.load_library(path)
    assert len(lib.templates) == 2 and lib.templates[0].n_nodes > 0 and lib.templates[0].volume > 0
    rewrite(version=G.VERSION + 1)
    with pytest.raises(ValueError, match="version"):
        G.load_library(path)
    rewrite(format="something-else")
    with pytest.raises(ValueError, match="format"):
        G.load_library(path)
    with pytest.raises(ValueError, match="path"):
        G.load_library(tmp_path / "missing.npz")


def test_library_bad_inputs(tmp_path, parents2d, parents3d):
    with pytest.raises(ValueError, match="levelsets"):
        G.save_library(tmp_path / "a.npz", [])
    with pytest.raises(ValueError, match="levelsets"):
        G.save_library(tmp_path / "a.npz", [parents2d[0], parents3d[0]])
    with pytest.raises(ValueError, match="descriptors"):
        G.save_library(tmp_path / "a.npz", parents2d[:2], [G.describe(parents2d[0])])
    with pytest.raises(ValueError, match="dtype"):
        G.save_library(tmp_path / "a.npz", parents2d[:2], dtype="int8")
    with pytest.raises(ValueError, match="meta"):
        G.save_library(tmp_path / "a.npz", parents2d[:2], meta={"x": object()})
    assert not os.path.exists(tmp_path / "a.npz")
