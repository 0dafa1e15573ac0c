"""The 3D FE² x DEM scene (scenes/fe2_triaxial_dem_3d.toml) at smoke size.

Its material with every boundary node prescribed by one affine displacement (a box of six P1
tetrahedra has no interior node, so the FE solution is exactly u = H x): every Gauss point's RVE
sees the strain of H, and the reactions must equal that stress times the face areas, axial and
lateral alike, with the stress of a standalone RVE of the same packing driven by the same strain
(rve.cell.Cell through the dem model's own update: no FE in that reference).
"""

from __future__ import annotations

import tomllib
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[2]
SCENE = ROOT / "scenes" / "fe2_triaxial_dem_3d.toml"


def smoke(data: dict) -> dict:
    m = data["materials"]["sand"]
    m.update(n_grains=20, steps_per_increment=30)
    return data


def test_scene_file_validates_and_is_cheap():
    from femdem.estimate import estimate_scene
    from femdem.scene import load_scene

    sc = load_scene(SCENE)
    assert sc.dim == 3 and sc.materials["sand"].model == "dem"
    est = estimate_scene(sc)
    assert est.seconds < 3600 and "12 cells x 1 point(s) = 12 material points" in est.summary()


@pytest.mark.slow
def test_affine_compression_reactions_equal_the_rve_stress(tmp_path):
    from femdem.materials import validate
    from femdem.materials.dem import DEMModel
    from femdem.solver import run_scene

    data = smoke(tomllib.loads(SCENE.read_text()))
    L = np.array(data["mesh"]["max"])
    data["mesh"]["cells"] = [1, 1, 1]
    H = np.diag([0.0, 0.0, -2.0e-4])
    data["bcs"] = [{"type": "affine", "gradient": H.tolist()}]
    data["load"] = {"steps": 1}
    data["output"] = {
        "dir": str(tmp_path),
        "reactions": ["front", "right", "top"],
        "fields": False,
        "plot": False,
    }
    res = run_scene(data, progress=False)

    # the reference: one RVE of the same packing, the same strain increment (Voigt, engineering shear)
    raw = {k: v for k, v in tomllib.loads(SCENE.read_text())["materials"]["sand"].items() if k != "model"}
    params = validate("dem", dict(raw, n_grains=20, steps_per_increment=30), "materials.sand")
    model = DEMModel(dim=3, n_points=1, **params)
    stress, _ = model.update(np.array([[0.0, 0.0, -2.0e-4, 0.0, 0.0, 0.0]]))
    s_xx, s_yy, s_zz = stress[0, :3]
    assert s_zz < -1.0e4 and s_xx < 0 and s_yy < 0  # compressed beyond the packing pressure axially
    areas = {"front": L[0] * L[1], "right": L[1] * L[2], "top": L[0] * L[2]}
    F = {s: res.history[-1][f"F_{s}_{c}"] for s, c in (("front", "z"), ("right", "x"), ("top", "y"))}
    # the supports push on the body: on a max face the reaction is the traction sigma n A
    np.testing.assert_allclose(F["front"], s_zz * areas["front"], rtol=1e-8)
    np.testing.assert_allclose(F["right"], s_xx * areas["right"], rtol=1e-8)
    np.testing.assert_allclose(F["top"], s_yy * areas["top"], rtol=1e-8)
    # the lateral / axial stress ratio of the RVE under this uniaxial strain, as the FE² reactions see it
    ratio_fe = (F["right"] / areas["right"]) / (F["front"] / areas["front"])
    assert 0.0 < ratio_fe < 1.0 and ratio_fe == pytest.approx(s_xx / s_zz, rel=1e-8)
