"""rve.homogenize on cases derived on paper: Eq. 2.1 (tension positive), the contact tangent of a
spring lattice, the Voigt maps, the fabric tensor and the invariants (thesis Eq. 2.2)."""

from __future__ import annotations

import numpy as np
import pytest

from rve import homogenize as H


def sym(a):
    return 0.5 * (a + a.T)


@pytest.mark.parametrize("dim", [2, 3])
def test_voigt_maps_by_hand_and_round_trip(dim):
    assert H.n_voigt(dim) == (3 if dim == 2 else 6)
    if dim == 2:
        np.testing.assert_array_equal(H.strain_to_tensor([1.0, 2.0, 8.0], 2), [[1.0, 4.0], [4.0, 2.0]])
        np.testing.assert_array_equal(H.stress_voigt_to_tensor([1.0, 2.0, 4.0], 2), [[1.0, 4.0], [4.0, 2.0]])
    else:
        t = np.array([[1.0, 6.0, 5.0], [6.0, 2.0, 4.0], [5.0, 4.0, 3.0]])
        np.testing.assert_array_equal(H.strain_to_tensor([1.0, 2.0, 3.0, 8.0, 10.0, 12.0], 3), t)
        np.testing.assert_array_equal(H.stress_voigt_to_tensor([1.0, 2.0, 3.0, 4.0, 5.0, 6.0], 3), t)
        np.testing.assert_array_equal(H.tensor_to_stress_voigt(t), [1.0, 2.0, 3.0, 4.0, 5.0, 6.0])
        np.testing.assert_array_equal(H.tensor_to_strain_voigt(t), [1.0, 2.0, 3.0, 8.0, 10.0, 12.0])
    rng = np.random.default_rng(dim)
    a, b = rng.normal(size=(dim, dim)), rng.normal(size=(dim, dim))
    ev, sv = H.tensor_to_strain_voigt(a), H.tensor_to_stress_voigt(b)
    assert sv @ ev == pytest.approx(np.sum(sym(a) * sym(b)), rel=1e-13)  # work: plain dot product
    np.testing.assert_allclose(H.strain_to_tensor(ev, dim), sym(a), rtol=1e-14, atol=1e-15)
    np.testing.assert_allclose(H.stress_voigt_to_tensor(sv, dim), sym(b), rtol=1e-14, atol=1e-15)


@pytest.mark.parametrize("shape", [(2,), (4,), (3, 1)])
def test_strain_shape_is_named(shape):
    with pytest.raises(ValueError, match=r"strain increment: shape .*; allowed: \(3,\) in Voigt order"):
        H.strain_to_tensor(np.zeros(shape), 2)


def test_contact_stress_is_eq_2_1_tension_positive():
    """Two contacts pushing j along +d (compression): sigma = -(1/V) sum d (x) f, by hand."""
    branch = np.array([[1.0, 0.0], [0.0, 2.0]])
    force = np.array([[3.0, 2.0], [0.5, 4.0]])
    s = H.contact_stress(branch, force, 2.0)
    np.testing.assert_allclose(s, -np.array([[3.0, 2.0], [1.0, 8.0]]) / 2.0)
    assert np.all(np.diag(s) < 0)  # compressive contacts give negative normal stress
    np.testing.assert_array_equal(H.contact_stress(np.zeros((0, 3)), np.zeros((0, 3)), 1.0), np.zeros((3, 3)))
    assert H.stress_asymmetry(s) == pytest.approx(
        np.sqrt(2 * 0.25**2) / np.linalg.norm([1.5, 0.75, 0.75, 4.0])
    )
    assert H.stress_asymmetry(np.zeros((2, 2))) == 0.0
    # one contact, and stresses far below 1 (no unit is special)
    np.testing.assert_allclose(
        H.contact_stress(branch[:1], force[:1], 2.0), -np.array([[3.0, 2.0], [0.0, 0.0]]) / 2.0
    )
    assert H.stress_asymmetry(1e-3 * s) == pytest.approx(H.stress_asymmetry(s), rel=1e-12)
    assert H.stress_asymmetry(np.diag([1.0, 2.0])) == 0.0


def test_contact_tangent_of_the_hexagonal_lattice():
    """Six neighbours at spacing d in a hexagonal lattice (one grain per cell, area sqrt(3)/2 d^2,
    three contacts per grain): lambda = sqrt(3)/4 (kn - kt), mu = sqrt(3)/4 (kn + kt)."""
    d, kn, kt = 1.0, 3.0, 1.0
    ang = np.radians([0.0, 60.0, 120.0])
    n = np.column_stack([np.cos(ang), np.sin(ang)])
    D = H.contact_tangent(d * n, n, np.full(3, kn), np.full(3, kt), np.sqrt(3) / 2 * d * d)
    lam, mu = np.sqrt(3) / 4 * (kn - kt), np.sqrt(3) / 4 * (kn + kt)
    np.testing.assert_allclose(
        D, [[lam + 2 * mu, lam, 0.0], [lam, lam + 2 * mu, 0.0], [0.0, 0.0, mu]], atol=1e-14
    )
    np.testing.assert_array_equal(
        H.contact_tangent(np.zeros((0, 3)), np.zeros((0, 3)), [], [], 1.0), np.zeros((6, 6))
    )


def test_contact_tangent_simple_cubic_and_definition():
    """Simple cubic, spacing d: C11 = kn / d, C12 = 0, C44 = kt / (2 d) (tests/rve/cell/test_cell.py's
    lattice moduli); and for random contacts D e_v = Voigt(sym((1/V) sum d (x) K (e d)))."""
    kn, kt, d = 2.0, 0.5, 1.0
    n = np.eye(3)
    D = H.contact_tangent(d * n, n, np.full(3, kn), np.full(3, kt), d**3)
    ref = np.zeros((6, 6))
    ref[range(3), range(3)] = kn / d
    ref[range(3, 6), range(3, 6)] = kt / (2 * d)
    np.testing.assert_allclose(D, ref, atol=1e-15)
    rng = np.random.default_rng(4)
    m = 7
    nn = rng.normal(size=(m, 3))
    nn /= np.linalg.norm(nn, axis=1, keepdims=True)
    br = nn * rng.uniform(0.5, 1.5, (m, 1))
    knv, ktv = rng.uniform(1, 2, m), rng.uniform(0.1, 1, m)
    D = H.contact_tangent(br, nn, knv, ktv, 3.0)
    for _ in range(3):
        e = sym(rng.normal(size=(3, 3)))
        ds = np.zeros((3, 3))
        for c in range(m):
            K = knv[c] * np.outer(nn[c], nn[c]) + ktv[c] * (np.eye(3) - np.outer(nn[c], nn[c]))
            ds += np.outer(br[c], K @ (e @ br[c])) / 3.0
        np.testing.assert_allclose(D @ H.tensor_to_strain_voigt(e), H.tensor_to_stress_voigt(ds), rtol=1e-12)


def test_fabric_tensor():
    n = np.array([[1.0, 0.0], [0.0, 1.0], [1.0, 0.0], [1.0, 0.0]])
    np.testing.assert_allclose(H.fabric_tensor(n), [[0.75, 0.0], [0.0, 0.25]])
    np.testing.assert_array_equal(H.fabric_tensor(np.zeros((0, 3))), np.zeros((3, 3)))


def test_invariants_2d_by_hand():
    """sigma = -diag(300, 100) rotated by 30 deg: p = 200, q = 100, Phi = asin(200/400) = 30 deg."""
    t = np.radians(30.0)
    R = np.array([[np.cos(t), -np.sin(t)], [np.sin(t), np.cos(t)]])
    s = R @ np.diag([-300.0, -100.0]) @ R.T
    s[0, 1] += 7.0  # the skew part does not count
    s[1, 0] -= 7.0
    inv = H.invariants(s)
    assert inv["p"] == pytest.approx(200.0) and inv["q"] == pytest.approx(100.0)
    np.testing.assert_allclose(inv["principal"], [300.0, 100.0])
    assert inv["friction_angle"] == pytest.approx(30.0)
    assert H.invariants(np.diag([100.0, 100.0]))["friction_angle"] == 0.0  # tension: no friction angle
    assert H.invariants(np.diag([-100.0, -100.0]))["friction_angle"] == pytest.approx(0.0, abs=1e-6)
    small = H.invariants(1e-3 * s)  # the same state at a thousandth of the stress: the same angle
    assert small["friction_angle"] == pytest.approx(30.0) and small["p"] == pytest.approx(0.2)
    zero = H.invariants(np.zeros((2, 2)))
    assert zero["friction_angle"] == 0.0 and zero["p"] == 0.0 and zero["q"] == 0.0
    # one principal stress in tension: (L1 - L2) / (L1 + L2) > 1 is read as 90 degrees
    assert H.invariants(np.diag([-300.0, 100.0]))["friction_angle"] == 90.0


def test_invariants_3d_by_hand():
    """Triaxial -diag(100, 100, 300): p = 500/3, q = 200 (sqrt(3 J2)), Phi = asin(200/400) = 30 deg."""
    inv = H.invariants(np.diag([-100.0, -300.0, -100.0]))
    assert inv["p"] == pytest.approx(500.0 / 3.0)
    assert inv["q"] == pytest.approx(200.0)
    np.testing.assert_allclose(inv["principal"], [300.0, 100.0, 100.0])
    assert inv["friction_angle"] == pytest.approx(30.0)
    s = np.array([[-150.0, 20.0, 0.0], [20.0, -120.0, 10.0], [0.0, 10.0, -90.0]])
    dev = s - np.trace(s) / 3 * np.eye(3)
    assert H.invariants(s)["q"] == pytest.approx(np.sqrt(1.5 * np.sum(dev * dev)))
    lam = np.sort(-np.linalg.eigvalsh(s))
    assert H.invariants(s)["friction_angle"] == pytest.approx(
        np.degrees(np.arcsin((lam[-1] - lam[0]) / (lam[-1] + lam[0])))
    )
