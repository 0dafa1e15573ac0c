"""The tiny 3D FE² triaxial example at smoke size: its platen response against bounds derived
on paper (tests/femdem/fe2_bounds.py)."""

from fe2_bounds import axial_modulus_bound, platen_series

from femdem.scene import load_scene
from femdem.solver import FE2Solver

from example_runs import load_example

fe2_triaxial_3d = load_example("fe2_triaxial_3d")


def test_triaxial_3d_smoke(tmp_path):
    scene = fe2_triaxial_3d.setup(smoke=True, out_dir=str(tmp_path))
    solver = FE2Solver(load_scene(scene))
    res = solver.run(progress=False)
    s, e = platen_series(res.history, scene)
    p = scene["materials"]["sand"]["pressure"]
    assert abs(s[0] - p) <= 1e-3 * p  # consolidated isotropically to p
    assert 0.0 < (s[1] - s[0]) / e[1] <= axial_modulus_bound(solver)
    assert s[2] > s[1] > s[0]  # pre-peak: the axial stress rises
