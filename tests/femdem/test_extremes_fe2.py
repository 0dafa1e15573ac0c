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
    meshio.write(
        str(path),
        meshio.Mesh(pts, [(cell if cell == "triangle" else "quad", cells)]),
        file_format="gmsh22",
        binary=False,
    )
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


def _collapse(pts, m):
    i = np.flatnonzero(m)[0]
    pts[i, :2] += [0.5, 1.0 / 3.0]  # onto a neighbour: two zero-area triangles


def _tangle(pts, m):
    i = np.flatnonzero(m)[0]
    pts[i, :2] += [0.8, 0.5]  # across its neighbours' edges: overlapping cells


@pytest.mark.parametrize(
    "move,cell,what",
    [
        (_collapse, "triangle", "zero area"),
        (_tangle, "triangle", "cells overlap"),
        (_zigzag(0.2), "quad", "not convex"),
    ],
    ids=["zero_area", "tangled", "nonconvex_quads"],
)
def test_degenerate_tangled_or_nonconvex_mesh_is_refused(tmp_path, move, cell, what):
    """Without the check (femdem.meshing.check_mesh) a zero-area triangle reached PETSc ("error
    code 76", nothing named the mesh), and a tangled mesh or non-convex quads solved silently
    wrong (patch test off by 14 % / 79 % and 0.6 % / 61 % in u / stress): DOLFINx integrates with
    |det J|. Now build_mesh refuses them before any work, naming the file and the cell."""
    path = tmp_path / "bad.msh"
    pts, cells = grid_mesh(path, XS, YS, cell=cell, move=move)
    if cell == "triangle":
        a = signed_areas(pts, cells)
        assert np.any(a <= 0) and np.any(
            a > 0
        )  # the mesh is bad: collapsed or inverted cells among good ones
    with pytest.raises(ValueError, match=rf"^mesh\.path = .*bad\.msh.*{what}.*allowed") as err:
        patch_errors({"kind": "file", "path": str(path), "dim": 2}, tmp_path)
    if what != "cells overlap":
        assert "cell " in str(err.value)  # names the cell


def test_dem_steps_count_the_perturbation_probes(monkeypatch):
    """``dem_steps`` is the DEM work of the updates: with tangent = "perturbation" the finite-
    difference probes (nv + 1 runs from the committed state) count too. Every DEM step taken
    during the update is counted by wrapping Simulation.step."""
    from femdem.materials import create, validate
    from femdem.materials.base import PointContext
    from rve.engine import Simulation

    params = {
        "n_grains": 12,
        "kn": 1e6,
        "kt": 1e6,
        "mu": 0.5,
        "pressure": 1e4,
        "density": 1000.0,
        "steps_per_increment": 20,
    }
    taken = {}
    for tangent in ("contact", "perturbation"):
        m = create(
            "dem",
            2,
            1,
            validate("dem", {**params, "tangent": tangent}, "materials.sand"),
            PointContext.empty(),
        )
        counted = [0]
        step = Simulation.step

        def counting(self, n=1, L=None, _step=step, counted=counted):
            counted[0] += int(n)
            return _step(self, n, L=L)

        monkeypatch.setattr(Simulation, "step", counting)
        m.update(np.array([[-1e-4, 0.0, 0.0]]))
        monkeypatch.setattr(Simulation, "step", step)
        assert m.dem_steps == counted[0] > 0
        taken[tangent] = m.dem_steps
    # the probes: one at zero strain plus one per Voigt component, each at least the increment's steps
    assert taken["perturbation"] >= taken["contact"] + 4 * params["steps_per_increment"]
