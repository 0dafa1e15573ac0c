"""Badly shaped macro elements with the linear-elastic model: either the patch test stays exact
(to a round-off that grows with the element aspect ratio) or the run stops with a clear error.

Meshes are written with meshio (gmsh 2.2 ASCII) and read back through ``[mesh] kind = "file"``;
the patch test prescribes u = H x + c on the boundary and checks u at every dof and the stress at
every Gauss point (as tests/femdem/test_fe2_patch.py does on good meshes).
"""

from __future__ import annotations

import meshio
import numpy as np
import pytest

from femdem.materials import isotropic_stiffness
from femdem.scene import load_scene
from femdem.solver import FE2Solver
from femdem.voigt import strain_to_voigt

E, NU = 210.0, 0.3
H = np.array([[1.0e-3, 4.0e-4], [-2.0e-4, -6.0e-4]])
C = np.array([1e-4, -2e-4])


def grid_mesh(path, xs, ys, cell="triangle", flip=False, move=None):
    """Structured mesh of the grid xs x ys (triangles: two per quad), nodes moved by move(pts)."""
    X, Y = np.meshgrid(np.asarray(xs, float), np.asarray(ys, float), indexing="ij")
    pts = np.column_stack([X.ravel(), Y.ravel(), np.zeros(X.size)])
    interior = (X.ravel() > X.min()) & (X.ravel() < X.max()) & (Y.ravel() > Y.min()) & (Y.ravel() < Y.max())
    if move is not None:
        move(pts, interior)
    idx = np.arange(X.size).reshape(X.shape)
    a, b, c, d = idx[:-1, :-1].ravel(), idx[1:, :-1].ravel(), idx[1:, 1:].ravel(), idx[:-1, 1:].ravel()
    if cell == "triangle":
        cells = np.vstack([np.column_stack([a, b, c]), np.column_stack([a, c, d])])
    else:
        cells = np.column_stack([a, b, c, d])
    if flip:
        cells = cells[:, ::-1]
    meshio.write(str(path), meshio.Mesh(pts, [(cell if cell == "triangle" else "quad", cells)]),
                 file_format="gmsh22", binary=False)
    return pts, cells


def signed_areas(pts, cells):
    p = pts[:, :2][cells]
    e1, e2 = p[:, 1] - p[:, 0], p[:, 2] - p[:, 0]
    return 0.5 * (e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0])


def _zigzag(amp):
    """Interior nodes shifted alternately by +-amp in x and +-0.6 amp in y (grid 0.5 x 1/3):
    convex quads up to amp ~0.15, re-entrant corners at 0.2."""
    def move(pts, m):
        k = np.arange(m.sum())
        pts[m, 0] += amp * np.where(k % 2, 1, -1)
        pts[m, 1] += 0.6 * amp * np.where(k % 3, 1, -1)
    return move


def aspect_ratio(pts, cells):
    """Largest (longest edge)^2 / (2 area) over the triangles of a mesh (1-ish for good ones)."""
    p = pts[:, :2][cells]
    e = np.stack([p[:, 1] - p[:, 0], p[:, 2] - p[:, 1], p[:, 0] - p[:, 2]], axis=1)
    longest = np.max(np.einsum("cek,cek->ce", e, e), axis=1)
    area = 0.5 * np.abs(e[:, 0, 0] * e[:, 1, 1] - e[:, 0, 1] * e[:, 1, 0])
    return float(np.max(longest / (2 * area)))


def patch_errors(mesh, tmp_path, degree=1):
    sc = {
        "mesh": mesh,
        "materials": {"m": {"model": "linear_elastic", "E": E, "nu": NU}},
        "bcs": [{"type": "affine", "gradient": H.tolist(), "offset": C.tolist()}],
        "load": {"steps": 1},
        "solver": {"degree": degree},
        "output": {"dir": str(tmp_path / "out"), "fields": False, "csv": False, "plot": False},
    }
    s = FE2Solver(load_scene(sc))
    res = s.run(progress=False)
    x = s.V.tabulate_dof_coordinates()[:, :2]
    u = s.u.x.array.reshape(-1, 2)
    err_u = float(np.abs(u - (x @ H.T + C)).max() / np.abs(H).max())
    sig_v = isotropic_stiffness(2, E, NU) @ strain_to_voigt(0.5 * (H + H.T)[None])[0]
    sq = s.sig.x.array.reshape(-1, s.nv)
    err_s = float(np.abs(sq - sig_v).max() / np.abs(sig_v).max())
    return err_u, err_s, res.history[-1]["iterations"]


def tolerance(ar):
    """Round-off of the patch test grows about linearly with the aspect ratio (measured:
    2e-15 at 1, 2e-13 at 1e3, 7e-10 at 1e6, 3e-7 at 1e9 for the stress)."""
    return max(1e-10, 1e-14 * ar)


XS, YS = np.linspace(0.0, 2.0, 5), np.linspace(0.0, 1.0, 4)


@pytest.mark.parametrize("ar", [1e3, 1e6, 1e9])
@pytest.mark.parametrize("layout", ["column", "row"])
def test_very_thin_triangles_pass_the_patch_test(tmp_path, ar, layout):
    """A column (or row) of elements 1/ar wide next to ordinary ones: triangles with aspect
    ratios up to ~ar."""
    if layout == "column":
        xs, ys = [0.0, 1.0 - 1.0 / ar, 1.0, 2.0], np.linspace(0.0, 1.0, 3)
    else:
        xs, ys = [0.0, 1.0, 2.0], [0.0, 1.0 / ar, 1.0]
    path = tmp_path / "thin.msh"
    pts, cells = grid_mesh(path, xs, ys)
    assert aspect_ratio(pts, cells) > 0.4 * ar
    eu, es, its = patch_errors({"kind": "file", "path": str(path), "dim": 2}, tmp_path)
    assert eu < tolerance(ar) and es < tolerance(ar), (eu, es)
    assert its <= (2 if ar <= 1e6 else 5)  # at 1e9 Newton needs a few more iterations to reach its tolerance


@pytest.mark.parametrize("case", ["flipped", "squashed", "random", "quads_distorted", "builtin_1000"])
def test_distorted_meshes_pass_the_patch_test(tmp_path, case):
    """Clockwise cells, one interior node pushed to within 1e-5 of its neighbour (triangles with
    angles near 0 and 180 degrees), random shifts of 20 % of the spacing, strongly distorted but
    convex quads (Q1, degree-2 quadrature), and a built-in rectangle mesh 1000 x 1 (aspect ~1000)."""
    path = tmp_path / "m.msh"
    rng = np.random.default_rng(0)
    mesh = {"kind": "file", "path": str(path), "dim": 2}
    if case == "flipped":
        grid_mesh(path, XS, YS, flip=True)
    elif case == "squashed":
        def squash(pts, m):
            i = np.flatnonzero(m)[0]
            pts[i, 1] += 1.0 / 3.0 - 1e-5  # within 1e-5 of the node above it
        pts, cells = grid_mesh(path, XS, YS, move=squash)
        assert aspect_ratio(pts, cells) > 1e4
    elif case == "random":
        def shake(pts, m):
            pts[m, :2] += rng.uniform(-0.2, 0.2, (m.sum(), 2)) * [0.25, 1 / 6]
        pts, cells = grid_mesh(path, np.linspace(0, 2, 9), np.linspace(0, 1, 7), move=shake)
        assert np.all(signed_areas(pts, cells) > 0)  # distorted, not tangled
    elif case == "quads_distorted":
        grid_mesh(path, XS, YS, cell="quad", move=_zigzag(0.1))
    else:
        mesh = {"kind": "rectangle", "min": [0.0, 0.0], "max": [1000.0, 1.0], "cells": [1, 3]}
    eu, es, its = patch_errors(mesh, tmp_path)
    tol = tolerance(1e6 if case == "squashed" else 1e3)
    assert eu < tol and es < tol, (eu, es)
    assert its == 1


def test_p2_on_thin_triangles(tmp_path):
    path = tmp_path / "thin.msh"
    grid_mesh(path, [0.0, 1.0 - 1e-4, 1.0, 2.0], np.linspace(0.0, 1.0, 3))
    eu, es, _ = patch_errors({"kind": "file", "path": str(path), "dim": 2}, tmp_path, degree=2)
    assert eu < tolerance(1e4) and es < tolerance(1e4)


MESH_CHECK_BUG = (
    "BUG femdem/meshing.py build_mesh: file meshes are not checked. A zero-area triangle reaches PETSc "
    "(KSPSolve 'error code 76', nothing names the mesh); a tangled mesh (a node moved across its "
    "neighbours' edges: cells overlap) solves silently with a wrong answer (patch test off by 14 % in u, "
    "79 % in stress), and so does a mesh of non-convex quads (det J changes sign inside a cell: 0.6 % in u, "
    "61 % in stress), as DOLFINx integrates with |det J|. Fix: after building, check det J at every "
    "cell's vertices (simplices: once) for sign changes and |det J| > tol h^2 (ValueError 'mesh: cell k "
    "... zero area / not convex'), and that sum |cell area| equals the area enclosed by the boundary, "
    "assemble(x[0] n[0] ds) (ValueError 'mesh: cells overlap')")


def _collapse(pts, m):
    i = np.flatnonzero(m)[0]
    pts[i, :2] += [0.5, 1.0 / 3.0]  # onto a neighbour: two zero-area triangles


def _tangle(pts, m):
    i = np.flatnonzero(m)[0]
    pts[i, :2] += [0.8, 0.5]  # across its neighbours' edges: overlapping cells


@pytest.mark.xfail(strict=True, reason=MESH_CHECK_BUG)
@pytest.mark.parametrize("move,cell", [(_collapse, "triangle"), (_tangle, "triangle"), (_zigzag(0.2), "quad")],
                         ids=["zero_area", "tangled", "nonconvex_quads"])
def test_degenerate_tangled_or_nonconvex_mesh_is_refused(tmp_path, move, cell):
    path = tmp_path / "bad.msh"
    grid_mesh(path, XS, YS, cell=cell, move=move)
    with pytest.raises(ValueError, match="mesh"):
        patch_errors({"kind": "file", "path": str(path), "dim": 2}, tmp_path)
