"""gmsh meshes with physical groups: regions, boundary conditions and reactions named by group."""

import gmsh  # noqa: E402  (a dependency: a missing gmsh fails, it is not skipped)
import numpy as np
import pytest

from femdem.groups import physical_groups
from femdem.scene import SceneError, load_scene


def two_layer_msh(path, h=0.25, quads=False):
    """Unit square split at y = 0.5: cell groups lower / upper, facet groups base (y = 0),
    lid (y = 1), wall (x = 0, both layers), free (x = 1, both layers); a point group corner (0, 0)."""
    gmsh.initialize(interruptible=False)
    try:
        gmsh.option.setNumber("General.Terminal", 0)
        g = gmsh.model.geo
        P = [g.addPoint(x, y, 0, h) for x, y in ((0, 0), (1, 0), (1, 0.5), (0, 0.5), (1, 1), (0, 1))]
        base, r1, mid, l1 = (
            g.addLine(P[0], P[1]),
            g.addLine(P[1], P[2]),
            g.addLine(P[2], P[3]),
            g.addLine(P[3], P[0]),
        )
        r2, lid, l2 = g.addLine(P[2], P[4]), g.addLine(P[4], P[5]), g.addLine(P[5], P[3])
        lower = g.addPlaneSurface([g.addCurveLoop([base, r1, mid, l1])])
        upper = g.addPlaneSurface([g.addCurveLoop([-mid, r2, lid, l2])])
        g.synchronize()
        m = gmsh.model
        for dim, tags, name in (
            (2, [lower], "lower"),
            (2, [upper], "upper"),
            (1, [base], "base"),
            (1, [lid], "lid"),
            (1, [l1, l2], "wall"),
            (1, [r1, r2], "free"),
            (0, [P[0]], "corner"),
        ):
            m.setPhysicalName(dim, m.addPhysicalGroup(dim, tags), name)
        if quads:
            gmsh.option.setNumber("Mesh.RecombineAll", 1)
        m.mesh.generate(2)
        gmsh.write(str(path))
    finally:
        gmsh.finalize()


def _scene(path, out, **over):
    sc = {
        "mesh": {"kind": "file", "path": str(path), "dim": 2},
        "materials": {
            "soft": {"model": "linear_elastic", "E": 10.0, "nu": 0.0},
            "stiff": {"model": "linear_elastic", "E": 40.0, "nu": 0.0},
        },
        "regions": [
            {"name": "up", "material": "stiff", "where": {"type": "group", "name": "upper"}},
            {"name": "low", "material": "soft", "where": {"type": "group", "name": "lower"}},
        ],
        "bcs": [
            {"type": "displacement", "where": {"type": "group", "name": "base"}, "value": {"y": 0.0}},
            {
                "type": "displacement",
                "where": {"type": "group", "name": "corner"},
                "nodes": True,
                "value": {"x": 0.0},
            },
            {"type": "pressure", "where": {"type": "group", "name": "lid"}, "value": 2.0},
        ],
        "load": {"steps": 1},
        "output": {"dir": str(out), "reactions": ["base"], "plot": False, "fields": False},
    }
    sc.update(over)
    return sc


def test_physical_names_read_without_gmsh(tmp_path):
    path = tmp_path / "two.msh"
    two_layer_msh(path)
    g = physical_groups(str(path))
    assert {k: v.dim for k, v in g.items()} == {
        "lower": 2,
        "upper": 2,
        "base": 1,
        "lid": 1,
        "wall": 1,
        "free": 1,
        "corner": 0,
    }


@pytest.mark.parametrize("quads", [False, True])
def test_two_layer_column_by_groups(tmp_path, quads):
    """nu = 0, lid pressure p, base on rollers, one pinned corner: sigma_yy = -p in both layers and
    no lateral strain, so the lid settles p (h_soft / E_soft + h_stiff / E_stiff) = 2 (0.05 + 0.0125)
    exactly (P1/Q1 reproduce the piecewise-linear field), and the base carries p x 1."""
    from femdem.solver import FE2Solver

    path = tmp_path / "two.msh"
    two_layer_msh(path, quads=quads)
    s = FE2Solver(load_scene(_scene(path, tmp_path / "out")))
    res = s.run(progress=False)
    assert [r.name for r in s.regions] == ["up", "low"]
    for r in s.regions:  # every cell of a region lies in its layer
        y = s.cell_centroids[r.cells, 1]
        assert (y > 0.5).all() if r.name == "up" else (y < 0.5).all()
    x = s.V.tabulate_dof_coordinates()[:, :2]
    uy = s.u.x.array.reshape(-1, 2)[:, 1]
    top = np.isclose(x[:, 1], 1.0)
    np.testing.assert_allclose(uy[top], -2.0 * (0.5 / 10.0 + 0.5 / 40.0), rtol=1e-9)
    mid = np.isclose(x[:, 1], 0.5)
    np.testing.assert_allclose(uy[mid], -2.0 * 0.5 / 10.0, rtol=1e-9)
    np.testing.assert_allclose(res.reaction("base", "y")[-1], 2.0 * 1.0, rtol=1e-9)


def test_platen_on_a_group_and_group_reaction(tmp_path):
    """A rigid smooth platen on the lid group (u_y = -d): the reaction of the group is the
    column's stiffness times d, d / (h_soft / E_soft + h_stiff / E_stiff) (nu = 0, exact)."""
    from femdem.solver import FE2Solver

    path = tmp_path / "two.msh"
    two_layer_msh(path)
    sc = _scene(path, tmp_path / "out")
    sc["bcs"][2] = {
        "type": "platen",
        "where": {"type": "group", "name": "lid"},
        "component": "y",
        "displacement": -0.01,
    }
    sc["output"]["reactions"] = ["lid", "base"]
    sc["output"]["plot"] = True
    s = FE2Solver(load_scene(sc))
    res = s.run(progress=False)
    k = 1.0 / (0.5 / 10.0 + 0.5 / 40.0)
    np.testing.assert_allclose(res.reaction("lid", "y")[-1], -0.01 * k, rtol=1e-9)
    np.testing.assert_allclose(res.reaction("base", "y")[-1], 0.01 * k, rtol=1e-9)
    np.testing.assert_allclose(res.displacement("lid", "y")[-1], -0.01, rtol=1e-12)
    assert s.scene.output.plot_x == "u_lid_y" and s.scene.output.plot_y == "F_lid_y"


@pytest.mark.parametrize(
    "patch, field, shown",
    [
        (
            ("regions", 0, {"name": "up", "material": "stiff", "where": {"type": "group", "name": "uper"}}),
            "regions[0].where.name = 'uper'",
            "'lower', 'upper'",
        ),
        (
            ("regions", 0, {"name": "up", "material": "stiff", "where": {"type": "group", "name": "lid"}}),
            "regions[0].where.name = 'lid'",
            "'lid' is a 1D group",
        ),
        (
            (
                "bcs",
                0,
                {"type": "displacement", "where": {"type": "group", "name": "lower"}, "value": {"y": 0.0}},
            ),
            "bcs[0].where.name = 'lower'",
            "'base', 'free', 'lid', 'wall'",
        ),
        (
            (
                "bcs",
                0,
                {"type": "displacement", "where": {"type": "group", "name": "corner"}, "value": {"y": 0.0}},
            ),
            "bcs[0].where.name = 'corner'",
            "'corner' is a 0D group",
        ),
    ],
)
def test_bad_group_names_name_field_value_and_groups(tmp_path, patch, field, shown):
    path = tmp_path / "two.msh"
    two_layer_msh(path)
    sc = _scene(path, tmp_path / "out")
    key, k, v = patch
    sc[key][k] = v
    with pytest.raises(SceneError) as err:
        load_scene(sc)
    msg = str(err.value)
    assert msg.startswith(field) and shown in msg and "(the file's groups:" in msg, msg


def test_bad_reaction_group_and_group_without_groups(tmp_path):
    path = tmp_path / "two.msh"
    two_layer_msh(path)
    sc = _scene(path, tmp_path / "out")
    sc["output"]["reactions"] = ["lidd"]
    with pytest.raises(SceneError, match=r"^output\.reactions\[0\] = 'lidd'.*'base', 'lid'"):
        load_scene(sc)
    rect = {
        "mesh": {"kind": "rectangle", "min": [0, 0], "max": [1, 1], "cells": [1, 1]},
        "materials": {"m": {"model": "linear_elastic", "E": 1.0, "nu": 0.0}},
        "bcs": [{"type": "displacement", "where": {"type": "group", "name": "base"}, "value": {"y": 0.0}}],
    }
    with pytest.raises(SceneError, match=r"^bcs\[0\]\.where\.name = 'base'.*has no named physical groups"):
        load_scene(rect)
