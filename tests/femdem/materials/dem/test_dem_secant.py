"""The Broyden secant of one dem point (femdem/materials/dem/secant.py) against the update written
out on paper."""

import numpy as np

from femdem.materials.dem.secant import BroydenSecant


def test_first_update_by_hand():
    # B0 = I, s = (1e-3, 0, 0), y = (2e-3, 1e-3, 0): B1 = I + (y - s) s^T / |s|^2, i.e. the first
    # column becomes y / s_1 = (2, 1, 0) and the others stay
    sec = BroydenSecant(np.eye(3), np.zeros(3), min_strain=1e-7)
    B1 = sec.update(np.array([1e-3, 0, 0]), np.array([2e-3, 1e-3, 0]))
    np.testing.assert_allclose(B1, [[2, 0, 0], [1, 1, 0], [0, 0, 1]], rtol=1e-12)
    B1[0, 0] = 99.0  # a copy: the secant keeps its own matrix
    assert sec.B[0, 0] == 2.0


def test_secant_equation_along_a_linear_response():
    """Along y = sig_c + A e every update satisfies B (e_k - e_{k-1}) = A (e_k - e_{k-1})."""
    rng = np.random.default_rng(3)
    A = rng.normal(size=(3, 3))
    sig_c = np.array([-1.0, -2.0, 0.1])
    sec = BroydenSecant(np.eye(3), sig_c, min_strain=1e-9)
    prev = np.zeros(3)
    for _ in range(4):
        e = prev + rng.normal(scale=1e-3, size=3)
        B = sec.update(e, sig_c + A @ e)
        np.testing.assert_allclose(B @ (e - prev), A @ (e - prev), rtol=1e-9, atol=1e-15)
        prev = e


def test_small_strain_changes_are_skipped_and_rollback_restores():
    sec = BroydenSecant(np.eye(3), np.zeros(3), min_strain=1e-6)
    B = sec.update(np.array([5e-7, 0, 0]), np.array([1.0, 0, 0]))  # below min_strain: no update
    np.testing.assert_array_equal(B, np.eye(3))
    np.testing.assert_array_equal(sec.last_de, np.zeros(3))  # the pair stays at the committed state
    sec.update(np.array([1e-3, 0, 0]), np.array([3e-3, 0, 0]))
    assert sec.B[0, 0] == 3.0
    sec.rollback(np.zeros(3))
    np.testing.assert_array_equal(sec.B, np.eye(3))
    np.testing.assert_array_equal(sec.last_de, np.zeros(3))
    sec.update(np.array([1e-3, 0, 0]), np.array([3e-3, 0, 0]))
    sec.commit(np.array([3e-3, 0, 0]))
    assert sec.B_c[0, 0] == 3.0
    # a new step's first pair starts from the committed (zero strain, committed stress)
    np.testing.assert_array_equal(sec.last_sig, [3e-3, 0, 0])
    np.testing.assert_array_equal(sec.last_de, np.zeros(3))
