"""The template bank of a scene (rve.scene.builder) from every 2D grain source, and a 3D polyhedron."""

import numpy as np
import pytest

from rve.scene import load_rve_scene

from scene_tables import _ellipse


def test_template_bank_from_every_2d_source(tmp_path):
    from rve import geometry
    from rve.scene.builder import build_bank

    yy, xx = np.mgrid[0:40, 0:40]
    np.save(tmp_path / "grain.npy", ((xx - 20) / 14.0) ** 2 + ((yy - 20) / 9.0) ** 2 <= 1)
    from rve import grains

    lib = grains.save_library(
        tmp_path / "lib.npz",
        [geometry.ellipse(1.0, 0.7, cells_across=16), geometry.superellipse(1.0, 0.8, 4.0, cells_across=16)],
    )
    kw = {"cells_across": 16}
    sc = load_rve_scene(
        {
            "grains": {
                "templates": [
                    {"shape": "disc"},
                    {"shape": "disc", "levelset": True, **kw},
                    _ellipse(**kw),
                    {"shape": "polygon", "sides": 5, "corner_radius": 0.1, **kw},
                    {"shape": "polygon", "vertices": [[0, 0], [2, 0], [1.5, 1], [0.2, 0.8]], **kw},
                    {"shape": "superellipse", "a": 1, "b": 0.6, "n": 3, **kw},
                    {"shape": "image", "file": "grain.npy", "smooth": 1.0},
                    {"shape": "library", "file": str(lib)},
                ]
            }
        },
        base_dir=tmp_path,
    )
    assert len(sc.templates) == 9 and sc.law.law == "volumetric"
    bank = build_bank(sc)
    assert bank.n_templates == 9
    assert bank.is_disc.tolist() == [True] + [False] * 8
    assert np.all(bank.node_count[1:] > 10)
    # the image grain keeps the mask's aspect ratio (9/14) up to the smoothing
    d = bank.templates[6].levelset
    ext = np.ptp(np.argwhere(d.phi < 0), axis=0)
    assert ext.min() / ext.max() == pytest.approx(9 / 14, abs=0.08)


def test_three_d_polyhedron_template():
    from rve.scene.builder import build_bank

    cube = [[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)]
    sc = load_rve_scene(
        {
            "rve": {"dim": 3},
            "grains": {
                "templates": [
                    {"shape": "polyhedron", "vertices": cube, "corner_radius": 0.2, "cells_across": 12}
                ]
            },
        }
    )
    bank = build_bank(sc)
    assert bank.n_templates == 1 and not bank.is_disc[0]
    assert bank.volume[0] == pytest.approx(
        8 + 6 * 4 * 0.2 + 3 * np.pi * 0.2**2 * 2 + 4 / 3 * np.pi * 0.2**3, rel=0.03
    )


def test_levelset_dtype_float32_stores_the_float64_grids_rounded():
    """build_bank(levelset_dtype=float32) (the benchmarks' float32 grids): the same template
    with its level set rounded to float32 (GrainTemplate.with_dtype); nodes and mass unchanged."""
    from rve.scene.builder import build_bank

    sc = load_rve_scene({"grains": {"templates": [_ellipse(cells_across=12)]}})
    b64, b32 = build_bank(sc), build_bank(sc, levelset_dtype=np.float32)
    assert b64.phi_flat.dtype == np.float64 and b32.phi_flat.dtype == np.float32
    assert np.array_equal(b32.phi_flat, b64.phi_flat.astype(np.float32))
    for k in ("node_flat", "node_weight_flat", "volume", "inertia", "radius"):
        assert np.array_equal(getattr(b32, k), getattr(b64, k)), k
