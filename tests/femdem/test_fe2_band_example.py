"""The full-size band example (examples/fe2_biaxial_band.py) at smoke size."""

import numpy as np

from example_runs import load_example

fe2_biaxial_band = load_example("fe2_biaxial_band")


def test_localization_index_is_one_for_uniform_strain_and_large_for_a_band():
    uniform = np.tile([1e-3, -2e-3, 4e-4], (10, 1))
    assert fe2_biaxial_band.localization_index(uniform) == 1.0
    band = uniform.copy()
    band[:2, 2] = 2e-2
    assert fe2_biaxial_band.localization_index(band) > 5.0


def test_band_example_smoke(tmp_path):
    from fe2_bounds import axial_modulus_bound, platen_series

    from femdem.localization import localization_index
    from femdem.scene import load_scene
    from femdem.solver import FE2Solver

    scene = fe2_biaxial_band.setup(smoke=True, out_dir=str(tmp_path))
    solver = FE2Solver(load_scene(scene))
    res = solver.run(progress=False)
    s, e = platen_series(res.history, scene)
    p = scene["materials"]["sand"]["pressure"]
    assert abs(s[0] - p) <= 1e-3 * p  # consolidated isotropically to p
    assert 0.0 < (s[1] - s[0]) / e[1] <= axial_modulus_bound(solver)
    # the imperfection differs from the specimen only by its friction (mu 0.3 against 0.5), and the
    # packings are consolidated alike: while no contact slides, mu does not enter, every point is
    # the same elastic network and the field stays homogeneous (index 1 to round-off); once
    # contacts slide, the weaker point strains more (index > 1)
    _, strain, diags = solver.problem.cell_fields()
    index = localization_index(strain, comm=solver.comm)
    if np.nanmax(diags["rve_sliding_fraction"]) == 0.0:
        assert abs(index - 1.0) <= 1e-9
    else:
        assert index > 1.0 + 1e-6
    assert all(r["residual_ratio"] <= 1e-2 for r in res.history[1:])
