"""The main job (make demo) at smoke size: its platen response against bounds derived on paper
(tests/femdem/fe2_bounds.py) and its plot."""

from fe2_bounds import axial_modulus_bound, platen_series

from femdem.scene import load_scene
from femdem.solver import FE2Solver

from example_runs import load_example

fe2_demo = load_example("fe2_demo")


def test_demo_smoke_platen_response_within_bounds(tmp_path):
    scene = fe2_demo.setup(smoke=True, out_dir=str(tmp_path))
    solver = FE2Solver(load_scene(scene))
    res = solver.run(progress=False)
    s, e = platen_series(res.history, scene)
    p = scene["materials"]["sand"]["pressure"]
    # step 0: every RVE is consolidated isotropically to p, so the platen carries p
    assert abs(s[0] - p) <= 1e-3 * p
    # the first step's secant modulus: positive, at most the affine bound of the packing
    assert 0.0 < (s[1] - s[0]) / e[1] <= axial_modulus_bound(solver)
    # before the peak (0.2 % axial strain) the platen stress rises in every step
    assert s[2] > s[1] > s[0]
    out = {"result": res, "u": -res.displacement("top", "y"), "stress_ratio": (s - p) / (s + p)}
    assert fe2_demo.plot(out, str(tmp_path / "p.png"))
