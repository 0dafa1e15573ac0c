"""Patch tests: affine displacement BCs reproduce uniform strain and stress exactly (1e-10)."""

import numpy as np
import pytest

from femdem.materials import isotropic_stiffness
from femdem.scene import load_scene
from femdem.solver import FE2Solver
from femdem.voigt import strain_to_voigt

E, NU = 210.0, 0.3
H2 = np.array([[1.0e-3, 4.0e-4], [-2.0e-4, -6.0e-4]])
H3 = np.array([[1.0e-3, 4.0e-4, -3.0e-4], [-2.0e-4, -6.0e-4, 5.0e-4], [1.5e-4, 2.5e-4, 8.0e-4]])


def _scene(dim, cell_type, degree, H, tmp_path, bc="affine", extra_bcs=()):
    if dim == 2:
        mesh = {
            "kind": "rectangle",
            "min": [0.0, 0.0],
            "max": [2.0, 1.0],
            "cells": [3, 2],
            "cell_type": cell_type,
        }
    else:
        mesh = {
            "kind": "box",
            "min": [0.0, 0.0, 0.0],
            "max": [1.0, 1.5, 1.0],
            "cells": [2, 2, 2],
            "cell_type": cell_type,
        }
    return {
        "mesh": mesh,
        "materials": {"steel": {"model": "linear_elastic", "E": E, "nu": NU}},
        "bcs": [{"type": "affine", "gradient": H.tolist(), "offset": [1e-4] * dim}, *extra_bcs],
        "load": {"steps": 2},
        "solver": {"degree": degree},
        "output": {"dir": str(tmp_path), "fields": False, "csv": False, "plot": False},
    }


CASES = [
    (2, "triangle", 1),
    (2, "quadrilateral", 1),
    (2, "triangle", 2),
    (3, "tetrahedron", 1),
    (3, "hexahedron", 1),
]


@pytest.mark.parametrize("dim,cell_type,degree", CASES)
def test_patch_affine(dim, cell_type, degree, tmp_path):
    H = H2 if dim == 2 else H3
    s = FE2Solver(load_scene(_scene(dim, cell_type, degree, H, tmp_path)))
    res = s.run(progress=False)
    assert [r["iterations"] for r in res.history[1:]] == [1, 1]
    # displacement at every dof equals H x + c
    x = s.V.tabulate_dof_coordinates()[:, :dim]
    u = s.u.x.array.reshape(-1, dim)
    np.testing.assert_allclose(u, x @ H.T + 1e-4, atol=1e-10 * np.abs(H).max(), rtol=0)
    # uniform strain and stress at every Gauss point
    eps_v = strain_to_voigt(0.5 * (H + H.T)[None])[0]
    sig_v = isotropic_stiffness(dim, E, NU) @ eps_v
    sq = s.sig.x.array.reshape(-1, s.nv)[s.q_blocks.ravel()]
    np.testing.assert_allclose(sq, np.broadcast_to(sig_v, sq.shape), rtol=0, atol=1e-10 * np.abs(sig_v).max())
    stress, strain, diags = s._cell_fields()
    np.testing.assert_allclose(
        strain, np.broadcast_to(eps_v, strain.shape), rtol=0, atol=1e-10 * np.abs(eps_v).max()
    )
    np.testing.assert_allclose(
        stress, np.broadcast_to(sig_v, stress.shape), rtol=0, atol=1e-10 * np.abs(sig_v).max()
    )
    # the free residual vanishes (equilibrium) to round-off
    assert res.history[-1]["residuals"][-1][-1] <= 1e-10 * np.abs(sig_v).max()


def test_patch_mixed_bcs_reactions(tmp_path):
    """Uniaxial strain by smooth platens + symmetry: reactions equal stress x area."""
    sc = {
        "mesh": {
            "kind": "rectangle",
            "min": [0.0, 0.0],
            "max": [2.0, 1.0],
            "cells": [4, 3],
            "cell_type": "quadrilateral",
        },
        "materials": {"m": {"model": "linear_elastic", "E": E, "nu": NU}},
        "bcs": [
            {"type": "platen", "side": "bottom", "displacement": 0.0},
            {"type": "platen", "side": "top", "displacement": -1e-3},
            {"type": "platen", "side": "left", "displacement": 0.0},
            {"type": "platen", "side": "right", "displacement": 0.0},
        ],
        "load": {"steps": 1},
        "output": {"dir": str(tmp_path), "fields": False, "plot": False, "reactions": ["top", "right"]},
    }
    s = FE2Solver(load_scene(sc))
    res = s.run(progress=False)
    D = isotropic_stiffness(2, E, NU)
    sig = D @ np.array([0.0, -1e-3, 0.0])
    h = res.history[-1]
    np.testing.assert_allclose(h["F_top_y"], sig[1] * 2.0, rtol=1e-12)
    np.testing.assert_allclose(h["F_right_x"], sig[0] * 1.0, rtol=1e-12)
    np.testing.assert_allclose(h["u_top_y"], -1e-3, rtol=1e-14)
    assert abs(h["F_top_x"]) < 1e-12
