"""Grain templates (rve.geometry.template): exact discs, read-only arrays, float32, bad inputs."""

import math

import numpy as np
import pytest

from rve import geometry
from rve.geometry import (
    GrainTemplate,
    LevelSet,
    disc_template,
    pack_templates,
    sphere_template,
)
from rve.geometry.grid import _grid_coords


def test_disc_template_exact():
    r = 0.8
    t = disc_template(r, cells_across=30)
    assert t.kind == "disc" and t.disc_radius == r and t.dim == 2
    assert t.volume == pytest.approx(math.pi * r * r, rel=1e-15)
    assert t.inertia[0, 0] == pytest.approx(math.pi * r**4 / 2, rel=1e-15)
    assert t.node_weights.sum() == pytest.approx(2 * math.pi * r, rel=1e-2)
    phi, _ = t.levelset.evaluate(t.nodes)
    assert np.max(np.abs(phi)) < 1e-3 * t.levelset.spacing
    np.testing.assert_allclose(np.linalg.norm(t.nodes, axis=1), r, atol=0.02 * t.levelset.spacing)


def test_template_arrays_readonly_and_float32(ellipse_t):
    for arr in (ellipse_t.nodes, ellipse_t.node_weights, ellipse_t.inertia, ellipse_t.levelset.phi):
        with pytest.raises(ValueError):
            arr[...] = 0
    assert ellipse_t.nodes.flags.c_contiguous and ellipse_t.nodes.dtype == np.float64
    t32 = ellipse_t.with_dtype(np.float32)
    assert t32.levelset.phi.dtype == np.float32
    assert t32.volume == ellipse_t.volume and t32.nodes is ellipse_t.nodes
    assert ellipse_t.levelset.phi.dtype == np.float64


def two_discs():
    ls = geometry.disc(1.0, cells_across=20)
    x = _grid_coords(ls.origin, ls.shape, ls.spacing)
    d = np.minimum(np.linalg.norm(x - [0.5, 0], axis=1), np.linalg.norm(x + [0.5, 0], axis=1))
    return LevelSet((d - 0.3).reshape(ls.shape), ls.origin, ls.spacing)


@pytest.mark.parametrize(
    "call, word",
    [
        (lambda: GrainTemplate.from_levelset(two_discs()), "separate"),
        (lambda: GrainTemplate.from_levelset(geometry.disc(1.0, cells_across=10, margin=1)), "border"),
        (lambda: GrainTemplate.from_levelset(np.zeros((3, 3))), "ls"),
        (
            lambda: GrainTemplate.from_levelset(geometry.disc(1.0, cells_across=10), node_spacing=-1.0),
            "node_spacing",
        ),
        (
            lambda: GrainTemplate.from_levelset(geometry.disc(1.0, cells_across=10), heaviside_eps_cells=0.0),
            "heaviside_eps_cells",
        ),
        (lambda: disc_template(0.0), "radius"),
        (lambda: pack_templates([]), "templates"),
        (
            lambda: pack_templates(
                [disc_template(1.0, cells_across=10), sphere_template(1.0, cells_across=8)]
            ),
            "dims",
        ),
        (lambda: disc_template(1.0, cells_across=10).with_dtype(np.int64), "dtype"),
    ],
)
def test_bad_inputs_name_the_parameter(call, word):
    with pytest.raises(ValueError, match=word):
        call()
