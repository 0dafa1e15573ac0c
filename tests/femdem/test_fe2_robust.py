"""Newton safeguards for noisy or badly-tangented material points: noise floor, line search,
trust region (femdem/solver.py), and the dem model's Broyden tangent and quasi-static step bound."""

import fe2_testmodels  # noqa: F401  (registers the test models)
import numpy as np
import pytest
from test_fe2_newton import _scene

from femdem.scene import load_scene
from femdem.solver import ConvergenceError, run_scene


def test_noisy_model_stalls_without_the_noise_floor(tmp_path):
    sc = _scene(
        tmp_path, ("noisy_test", {"eta": 1e-4}), steps=1, rtol=1e-9, max_iterations=12, min_load_increment=0.3
    )
    with pytest.raises(ConvergenceError):
        run_scene(sc, progress=False)


def test_noise_floor_accepts_the_best_iterate_and_says_so(tmp_path):
    eta = 1e-4
    sc = _scene(
        tmp_path, ("noisy_test", {"eta": eta}), steps=2, rtol=1e-9, max_iterations=12, noise_rtol=1e-2
    )
    res = run_scene(sc, progress=False)
    clean = run_scene(_scene(tmp_path, ("linear_elastic", {}), steps=2), progress=False)
    for h in res.history[1:]:
        # accepted at the noise floor: flagged, and the recorded ratio is above rtol (honest)
        assert h["noise_substeps"] >= 1
        assert 1e-9 < h["residual_ratio"] <= 1e-2
        # the accepted residual is the best iterate's one
        r = h["residuals"][-1]
        assert r[-1] == pytest.approx(min(r[1:]), rel=1e-12)
    # the answer is the clean one to within the noise
    np.testing.assert_allclose(res.history[-1]["F_top_y"], clean.history[-1]["F_top_y"], rtol=20 * eta)


def test_noise_rtol_below_rtol_is_refused(tmp_path):
    sc = _scene(tmp_path, ("linear_elastic", {}), rtol=1e-3, noise_rtol=1e-4)
    with pytest.raises(ValueError, match="noise_rtol"):
        load_scene(sc)


def test_line_search_rescues_a_too_soft_tangent(tmp_path):
    model = ("soft_tangent_test", {"c": 50.0, "scale": 0.3})
    sc = _scene(tmp_path, model, steps=1, rtol=1e-6, max_iterations=60, min_load_increment=0.5)
    with pytest.raises(ConvergenceError):
        run_scene(sc, progress=False)
    sc = _scene(
        tmp_path,
        model,
        steps=1,
        rtol=1e-6,
        max_iterations=60,
        min_load_increment=0.5,
        line_search=True,
        line_search_max=6,
    )
    res = run_scene(sc, progress=False)
    h = res.history[1]
    assert h["backtracks"] > 0 and h["cuts"] == 0
    exact = run_scene(_scene(tmp_path, ("cubic_test", {"c": 50.0}), steps=1, rtol=1e-10), progress=False)
    np.testing.assert_allclose(h["F_top_y"], exact.history[1]["F_top_y"], rtol=1e-4)


def test_trust_region_limits_each_correction_and_keeps_the_answer(tmp_path):
    model = ("cubic_test", {"c": -50.0})
    ref = run_scene(_scene(tmp_path, model, steps=1, rtol=1e-10), progress=False)
    res = run_scene(_scene(tmp_path, model, steps=1, rtol=1e-10, max_strain_correction=1e-4), progress=False)
    h = res.history[1]
    assert h["trust_cuts"] > 0
    assert h["iterations"] > ref.history[1]["iterations"]
    np.testing.assert_allclose(h["F_top_y"], ref.history[1]["F_top_y"], rtol=1e-8)


# ------------------------------------------------------------------ dem model safeguards
def _dem(**kw):
    from femdem.materials.dem import DEMModel

    p = {q.name: q.default for q in DEMModel.PARAMS}
    p.update(n_grains=16, d_min=0.8e-3, d_max=1.2e-3, kn=1e6, kt=1e6, pressure=1e4, steps_per_increment=30)
    p.update(kw)
    return DEMModel(2, 1, None, **p)


def test_broyden_tangent_satisfies_the_secant_equation_and_rolls_back():
    m = _dem(tangent_update="broyden")
    B0 = m.points[0].secant.B_c.copy()
    d1 = np.array([[2e-5, -5e-5, 1e-5]])
    d2 = np.array([[3e-5, -8e-5, -1e-5]])
    s1, t1 = m.update(d1)
    s1 = s1.copy()
    s2, t2 = m.update(d2)
    # B_2 (d2 - d1) = s2 - s1 exactly (rank-1 secant update)
    np.testing.assert_allclose(t2[0] @ (d2 - d1)[0], (s2 - s1)[0], rtol=1e-9, atol=1e-9)
    # and B_1 d1 = s1 - s_committed
    s_c = m.points[0].committed.stress
    np.testing.assert_allclose(t1[0] @ d1[0], s1[0] - s_c, rtol=1e-9, atol=1e-9)
    m.rollback()
    np.testing.assert_array_equal(m.points[0].secant.B, B0)
    m.update(d1)
    m.commit()
    st = m.state_dict()
    m2 = _dem(tangent_update="broyden")
    m2.load_state_dict(st)
    np.testing.assert_array_equal(m2.points[0].secant.B_c, m.points[0].secant.B_c)


def test_a_large_increment_is_applied_quasi_statically():
    m = _dem(max_inertial_number=1e-3)
    small = m.points[0].steps_for(np.array([1e-7, 0, 0]), m.params["max_inertial_number"])
    big = m.points[0].steps_for(np.array([1e-2, 0, 0]), m.params["max_inertial_number"])
    assert small == 30
    assert big > 10 * small
    # the bound itself: I = (de / (n dt)) d sqrt(rho / p) <= max_inertial_number
    sim = m.cells[0].sim
    p = m.points[0].committed.diagnostics["p"]
    I = 1e-2 / (big * sim.dt) * 2 * np.mean(sim.radius) * np.sqrt(np.mean(sim.state.density) / p)
    assert I <= 1e-3 * (1 + 1e-12)


def test_an_rve_that_cannot_take_an_iterate_answers_nan_and_recovers():
    m = _dem(steps_per_increment=30, max_inertial_number=0.9)
    s, t = m.update(np.array([[0.0, -0.6, 0.0]]))  # crushes the 16-grain cell
    assert not np.isfinite(s).all()
    assert m.last_error
    m.rollback()
    s, t = m.update(np.array([[0.0, -1e-5, 0.0]]))
    assert np.isfinite(s).all() and np.isfinite(t).all()


def test_trust_region_never_scales_the_dirichlet_lifting(tmp_path):
    """With a committed out-of-balance force (noise floor) the first correction is limited too,
    but the prescribed platen displacement is still met exactly at every step."""
    sc = _scene(
        tmp_path,
        ("noisy_test", {"eta": 1e-3}),
        steps=3,
        rtol=1e-9,
        max_iterations=30,
        noise_rtol=2e-2,
        max_strain_correction=1e-3,
    )
    res = run_scene(sc, progress=False)
    assert sum(h["trust_cuts"] for h in res.history[1:]) > 0
    for k, h in enumerate(res.history[1:], start=1):
        assert h["u_top_y"] == pytest.approx(-0.08 * k / 3, rel=1e-12)
        assert h["residual_ratio"] <= 2e-2
