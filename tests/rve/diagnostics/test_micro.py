"""Per-contact micromechanics (rve.diagnostics.micro) on hand-built configurations with known answers."""

import numpy as np
import pytest

from rve import diagnostics as D
from rve.diagnostics import ccb
from rve.homogenize import contact_stress, invariants


def test_contact_frame_sums_and_p_tau_hand_built():
    """Three contacts with known components; p, tau equal the symmetric part of Eq. 2.1."""
    n = np.array([[1.0, 0.0], [0.0, 1.0], [np.sqrt(0.5), np.sqrt(0.5)]])
    t = np.stack([-n[:, 1], n[:, 0]], axis=1)
    fr = np.array([3.0, 2.0, 1.0])
    ft = np.array([0.5, -0.25, 0.0])
    f = fr[:, None] * n + ft[:, None] * t
    d = np.array([1.0, 2.0, 0.5])[:, None] * n
    c = D.contact_frame(d, f, n)
    assert np.allclose(c["fr"], fr) and np.allclose(c["ft"], ft)
    # discs: r along d, so phi = delta + 90 deg
    assert np.allclose(np.cos(c["phi"] - c["delta"]), 0.0, atol=1e-12)
    s = D.force_sums(f, n)
    assert s["sum_fr"] == pytest.approx(6.0) and s["sum_ft"] == pytest.approx(0.75)
    assert s["sum_f1"] == pytest.approx(np.abs(f[:, 0]).sum()) and s["sum_f2"] == pytest.approx(
        np.abs(f[:, 1]).sum()
    )
    V = 7.0
    p, tau = D.contact_p_tau(d, f, n, V)
    assert p == pytest.approx(np.sum(np.linalg.norm(d, axis=1) * fr) / (2 * V))
    inv = invariants(contact_stress(d, f, V))
    assert p == pytest.approx(inv["p"], rel=1e-12) and tau == pytest.approx(inv["q"], rel=1e-12)
    # a single normal contact along x: uniaxial, Phi = 90 deg
    p1, t1 = D.contact_p_tau(np.array([[1.0, 0.0]]), np.array([[4.0, 0.0]]), np.array([[1.0, 0.0]]), 2.0)
    assert p1 == pytest.approx(1.0) and t1 == pytest.approx(1.0)


def test_eq_2_10_on_a_hand_built_loop():
    """A regular 12-gon loop under affine motions: sin(psi) = (e1 + e2)/(e1 - e2) (Eq. 2.9), the
    contact-term form (Eq. 2.10) agrees, and isochoric motion gives A = B (Eq. 2.11)."""
    th = np.linspace(0, 2 * np.pi, 12, endpoint=False)
    P = 3.0 * np.stack([np.cos(th), np.sin(th)], axis=1) + [1.0, 2.0]
    u0 = 0.5 * np.stack([np.sin(3 * th), np.cos(2 * th)], axis=1)  # some prior displacement
    for e1, e2, want in ((2e-4, -1e-4, 1.0 / 3.0), (1e-4, -1e-4, 0.0), (1e-4, 0.0, 1.0)):
        ang = 0.3
        R = np.array([[np.cos(ang), -np.sin(ang)], [np.sin(ang), np.cos(ang)]])
        E = R @ np.diag([e1, e2]) @ R.T + np.array([[0, 1e-5], [-1e-5, 0]])  # plus a small spin
        du = P @ E.T
        k = D.ccb_kinematics(P, u0, du, dt=1.0)
        assert k["sin_psi"] == pytest.approx(want, abs=2e-3)
        eps, _, area = ccb.strain_increment(P, P + du)
        assert D.dilation_angle_of(eps) == pytest.approx(np.degrees(np.arcsin(want)), abs=0.2)
        assert k["A"] - k["B"] == pytest.approx(area * np.trace(eps), rel=1e-3, abs=1e-9)
        if want == 0.0:  # isochoric to first order: A = B up to the second-order area change
            assert abs(k["A"] - k["B"]) < 0.01 * abs(k["B"])


def test_mechanism_classification_hand_built():
    """Two equal discs (r = 1, touching along x): rigid pair rotation, gear-like rolling, rest,
    and a sliding contact."""
    a = 1e-3
    c, s = np.cos(a), np.sin(a)
    # 0: rigid rotation of the pair about i by a: j moves, both spin a
    dxj0 = np.array([2 * c - 2, 2 * s])
    # 1: rolling in place: branch fixed, spins opposite (rho_i w_i = -rho_j w_j)
    dx_i = np.zeros((4, 2))
    dx_j = np.array([dxj0, [0, 0], [0, 0], [0, 0]])
    d_end = np.array([[2 * c, 2 * s], [2, 0], [2, 0], [2, 0]])
    pt_end = np.array([[c, s], [1, 0], [1, 0], [1, 0]])  # contact point relative to grain i
    dth_i = np.array([a, a, 0.0, a])
    dth_j = np.array([a, -a, 0.0, -a])
    sliding = np.array([False, False, False, True])
    code = D.classify_mechanisms(d_end, pt_end, dx_i, dx_j, dth_i, dth_j, sliding, l_ref=1e-3)
    assert list(code) == [2, 1, 3, 0]  # rotation, rolling, static, sliding
