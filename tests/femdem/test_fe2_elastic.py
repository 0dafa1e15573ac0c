"""Elastic boundary-value problems with analytic answers."""

import meshio
import numpy as np
import pytest

from femdem.scene import load_scene
from femdem.solver import FE2Solver, run_scene


def _quarter_annulus_msh(path, a, b, nr, nt):
    r = np.linspace(a, b, nr + 1)
    t = np.linspace(0.0, np.pi / 2, nt + 1)
    R, T = np.meshgrid(r, t, indexing="ij")
    pts = np.column_stack([(R * np.cos(T)).ravel(), (R * np.sin(T)).ravel(), np.zeros(R.size)])
    idx = np.arange(R.size).reshape(nr + 1, nt + 1)
    quads = np.column_stack(
        [idx[:-1, :-1].ravel(), idx[1:, :-1].ravel(), idx[1:, 1:].ravel(), idx[:-1, 1:].ravel()]
    )
    meshio.write(str(path), meshio.Mesh(pts, [("quad", quads)]), file_format="gmsh22", binary=False)


def test_lame_thick_cylinder_gmsh_p2(tmp_path):
    """Plane-strain thick cylinder under inner pressure (Lame), quarter model, gmsh file mesh.

    u_r(r) = (1 + nu)/E ((1 - 2 nu) A r + B / r), A = p a^2/(b^2 - a^2), B = A b^2.
    The bottom (y = 0) reaction balances the pressure on the inner arc: F_y = -p a (exact).
    """
    a, b, p, E, nu = 1.0, 2.0, 0.3, 100.0, 0.3
    msh = tmp_path / "annulus.msh"
    _quarter_annulus_msh(msh, a, b, 4, 12)
    sc = {
        "mesh": {"kind": "file", "path": str(msh), "dim": 2},
        "materials": {"m": {"model": "linear_elastic", "E": E, "nu": nu}},
        "bcs": [
            {"type": "displacement", "side": "left", "value": {"x": 0.0}},
            {"type": "displacement", "side": "bottom", "value": {"y": 0.0}},
            {"type": "pressure", "where": {"type": "ball", "center": [0.0, 0.0], "radius": a}, "value": p},
        ],
        "load": {"steps": 2},
        "solver": {"degree": 2},
        "output": {"dir": str(tmp_path / "out"), "reactions": ["bottom"], "plot": False},
    }
    s = FE2Solver(load_scene(sc))
    res = s.run(progress=False)
    A = p * a * a / (b * b - a * a)
    B = A * b * b

    def ur(r):
        return (1 + nu) / E * ((1 - 2 * nu) * A * r + B / r)

    x = s.V.tabulate_dof_coordinates()[:, :2]
    u = s.u.x.array.reshape(-1, 2)
    for r in (a, b):
        for point in ([r, 0.0], [0.0, r]):
            k = int(np.argmin(np.linalg.norm(x - point, axis=1)))
            assert np.linalg.norm(x[k] - point) < 1e-12
            np.testing.assert_allclose(np.linalg.norm(u[k]), ur(r), rtol=5e-3)
    np.testing.assert_allclose(res.history[-1]["F_bottom_y"], -p * a, rtol=1e-10)
    np.testing.assert_allclose(res.history[1]["F_bottom_y"], -p * a / 2, rtol=1e-10)


def test_bar_traction_plane_strain(tmp_path):
    """Bar in uniaxial stress (plane strain) under an end traction, pinned by a node BC."""
    L, t, E, nu = 4.0, 0.02, 50.0, 0.25
    sc = {
        "mesh": {"kind": "rectangle", "min": [0.0, 0.0], "max": [L, 1.0], "cells": [8, 2]},
        "materials": {"m": {"model": "linear_elastic", "E": E, "nu": nu}},
        "bcs": [
            {"type": "displacement", "side": "left", "value": {"x": 0.0}},
            {
                "type": "displacement",
                "where": {"type": "ball", "center": [0.0, 0.0], "radius": 1e-6},
                "nodes": True,
                "value": {"y": 0.0},
            },
            {"type": "traction", "side": "right", "value": [t, 0.0]},
        ],
        "load": {"steps": 3},
        "output": {
            "dir": str(tmp_path),
            "fields": False,
            "plot": False,
            "reactions": ["left", "right", "top"],
        },
    }
    res = run_scene(sc, progress=False)
    h = res.history[-1]
    exx = (1 - nu * nu) / E * t
    eyy = -nu * (1 + nu) / E * t
    np.testing.assert_allclose(h["u_right_x"], exx * L, rtol=1e-10)
    np.testing.assert_allclose(h["u_top_y"], eyy * 1.0, rtol=1e-10)
    np.testing.assert_allclose(h["F_left_x"], -t * 1.0, rtol=1e-10)
    np.testing.assert_allclose(res.load_factors, [0, 1 / 3, 2 / 3, 1.0])
    np.testing.assert_allclose(
        res.displacement("right", "x"), exx * L * res.load_factors, rtol=1e-10, atol=1e-16
    )


def test_layered_regions_band(tmp_path):
    """A soft band across a stiff block (nu = 0) under platen compression: springs in series.

    sigma = -delta / (h_soft / E_soft + h_stiff / E_stiff); reaction F_y = sigma W.
    """
    W, Hh, delta = 1.0, 1.0, 1e-3
    E1, E2, w = 10.0, 1.0, 0.25
    sc = {
        "mesh": {
            "kind": "rectangle",
            "min": [0.0, 0.0],
            "max": [W, Hh],
            "cells": [4, 8],
            "cell_type": "quad",
        },
        "materials": {
            "stiff": {"model": "linear_elastic", "E": E1, "nu": 0.0},
            "soft": {"model": "linear_elastic", "E": E2, "nu": 0.0},
        },
        "regions": [
            {
                "name": "band",
                "material": "soft",
                "where": {"type": "band", "point": [0.5, 0.5], "normal": [0.0, 1.0], "width": w},
            },
            {"name": "matrix", "material": "stiff"},
        ],
        "bcs": [
            {"type": "platen", "side": "bottom", "displacement": 0.0},
            {"type": "platen", "side": "top", "displacement": -delta},
            {
                "type": "displacement",
                "where": {"type": "ball", "center": [0.0, 0.0], "radius": 1e-6},
                "nodes": True,
                "value": {"x": 0.0},
            },
        ],
        "load": {"steps": 1},
        "output": {"dir": str(tmp_path), "plot": False},
    }
    s = FE2Solver(load_scene(sc))
    res = s.run(progress=False)
    band, matrix = s.regions
    n_total = s.comm.allreduce(band.n_points + matrix.n_points)
    assert n_total == 32 * s.nqp
    assert s.comm.allreduce(band.cells.size) == 8
    sigma = -delta / (w / E2 + (Hh - w) / E1)
    np.testing.assert_allclose(res.history[-1]["F_top_y"], sigma * W, rtol=1e-10)
    np.testing.assert_allclose(res.history[-1]["F_bottom_y"], -sigma * W, rtol=1e-10)


@pytest.mark.parametrize("tangent", ["modified", "initial"])
def test_linear_material_any_tangent_one_iteration(tangent, tmp_path):
    sc = {
        "mesh": {"kind": "box", "min": [0, 0, 0], "max": [1, 1, 1], "cells": [2, 2, 2]},
        "materials": {"m": {"model": "linear_elastic", "E": 1.0, "nu": 0.2}},
        "bcs": [
            {"type": "platen", "side": "bottom", "displacement": 0.0, "rough": True},
            {"type": "platen", "side": "top", "displacement": -0.01, "rough": True},
        ],
        "load": {"steps": 2},
        "solver": {"tangent": tangent},
        "output": {"dir": str(tmp_path), "fields": False, "plot": False},
    }
    res = run_scene(sc, progress=False)
    assert [h["iterations"] for h in res.history[1:]] == [1, 1]
    # rough platens: a 3D block between clamped plates; reaction is linear in the load
    F = res.reaction("top", "y")
    np.testing.assert_allclose(F[2], 2 * F[1], rtol=1e-10)
    np.testing.assert_allclose(res.reaction("bottom", "y"), -F, rtol=1e-10)


def test_xdmf_file_mesh_matches_builtin(tmp_path):
    """A mesh read back from XDMF (written by convert_to_xdmf from a gmsh file) gives the same
    answer as the same geometry built in."""
    from femdem.meshing import convert_to_xdmf

    msh = tmp_path / "annulus.msh"
    _quarter_annulus_msh(msh, 1.0, 2.0, 2, 6)
    xdmf = convert_to_xdmf(str(msh), 2, out=str(tmp_path / "annulus.xdmf"))
    base = {
        "materials": {"m": {"model": "linear_elastic", "E": 10.0, "nu": 0.2}},
        "bcs": [
            {"type": "displacement", "side": "left", "value": {"x": 0.0}},
            {"type": "displacement", "side": "bottom", "value": {"y": 0.0}},
            {
                "type": "pressure",
                "where": {"type": "ball", "center": [0.0, 0.0], "radius": 1.0},
                "value": 0.1,
            },
        ],
        "load": {"steps": 1},
        "output": {
            "dir": str(tmp_path / "o"),
            "fields": False,
            "plot": False,
            "reactions": ["bottom", "left"],
        },
    }
    r1 = run_scene({**base, "mesh": {"kind": "file", "path": xdmf, "dim": 2}}, progress=False)
    r2 = run_scene({**base, "mesh": {"kind": "file", "path": str(msh), "dim": 2}}, progress=False)
    for k in ("F_bottom_y", "F_left_x", "u_bottom_x", "u_left_y"):
        np.testing.assert_allclose(r1.history[-1][k], r2.history[-1][k], rtol=1e-12)
    np.testing.assert_allclose(r1.history[-1]["F_left_x"], -0.1, rtol=1e-10)
