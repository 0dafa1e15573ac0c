"""femdem.voigt against conventions derived on paper (no DOLFINx): the component order, the
engineering shear, the work identity s : e = s_v . e_v, the tangent's definition d s_I = D_IJ de_J,
the inverse maps, vectorization and the messages for bad shapes."""

from __future__ import annotations

import numpy as np
import pytest

from femdem import voigt as V


def sym(a):
    return 0.5 * (a + np.swapaxes(a, -1, -2))


def test_sizes_pairs_labels_and_shear_factors():
    assert V.voigt_size(2) == 3 and V.voigt_size(3) == 6
    assert V.voigt_pairs(2) == ((0, 0), (1, 1), (0, 1))
    assert V.voigt_pairs(3) == ((0, 0), (1, 1), (2, 2), (1, 2), (0, 2), (0, 1))
    assert V.STRAIN_LABELS[2] == ("xx", "yy", "2xy") and V.STRESS_LABELS[3] == (
        "xx",
        "yy",
        "zz",
        "yz",
        "xz",
        "xy",
    )
    np.testing.assert_array_equal(V.shear_factors(2), [1.0, 1.0, 2.0])
    np.testing.assert_array_equal(V.shear_factors(3), [1.0, 1.0, 1.0, 2.0, 2.0, 2.0])
    for d in (1, 4, "2", None):
        with pytest.raises(ValueError, match=rf"dim = {d!r}: expected 2 or 3"):
            V.voigt_size(d)
        with pytest.raises(ValueError, match="expected 2 or 3"):
            V.voigt_pairs(d)


def test_component_order_and_engineering_shear_by_hand():
    e2 = np.array([[1.0, 4.0], [4.0, 2.0]])
    np.testing.assert_array_equal(V.strain_to_voigt(e2), [1.0, 2.0, 8.0])
    np.testing.assert_array_equal(V.stress_to_voigt(e2), [1.0, 2.0, 4.0])
    e3 = np.array([[1.0, 6.0, 5.0], [6.0, 2.0, 4.0], [5.0, 4.0, 3.0]])
    np.testing.assert_array_equal(V.strain_to_voigt(e3), [1.0, 2.0, 3.0, 8.0, 10.0, 12.0])
    np.testing.assert_array_equal(V.stress_to_voigt(e3), [1.0, 2.0, 3.0, 4.0, 5.0, 6.0])
    np.testing.assert_array_equal(V.voigt_to_strain([1.0, 2.0, 8.0]), e2)
    np.testing.assert_array_equal(V.voigt_to_stress([1.0, 2.0, 4.0]), e2)
    np.testing.assert_array_equal(V.voigt_to_strain([1.0, 2.0, 3.0, 8.0, 10.0, 12.0]), e3)
    np.testing.assert_array_equal(V.voigt_to_stress([1.0, 2.0, 3.0, 4.0, 5.0, 6.0]), e3)


@pytest.mark.parametrize("d", [2, 3])
def test_work_identity_round_trips_and_symmetric_part(d):
    rng = np.random.default_rng(d)
    a, b = rng.normal(size=(7, d, d)), rng.normal(size=(7, d, d))  # not symmetric: the symmetric part counts
    ev, sv = V.strain_to_voigt(a), V.stress_to_voigt(b)
    assert ev.shape == sv.shape == (7, V.voigt_size(d))
    np.testing.assert_allclose(np.sum(sv * ev, axis=-1), np.einsum("pij,pij->p", sym(b), sym(a)), rtol=1e-13)
    np.testing.assert_allclose(V.voigt_to_strain(ev), sym(a), rtol=1e-14, atol=1e-15)
    np.testing.assert_allclose(V.voigt_to_stress(sv), sym(b), rtol=1e-14, atol=1e-15)
    np.testing.assert_allclose(V.strain_to_voigt(V.voigt_to_strain(ev)), ev, rtol=1e-14, atol=1e-15)
    t = V.voigt_to_strain(ev)
    np.testing.assert_array_equal(t, np.swapaxes(t, -1, -2))


@pytest.mark.parametrize("d", [2, 3])
def test_tangent_is_the_derivative_in_voigt_strain(d):
    """A general C (no symmetry): for every symmetric strain e, Voigt(sym(C : e)) = D e_v."""
    rng = np.random.default_rng(10 + d)
    C = rng.normal(size=(3, d, d, d, d))
    D = V.tensor4_to_voigt(C)
    assert D.shape == (3, V.voigt_size(d), V.voigt_size(d))
    for _ in range(4):
        e = sym(rng.normal(size=(d, d)))
        s = np.einsum("pijkl,kl->pij", C, e)
        np.testing.assert_allclose(V.stress_to_voigt(s), D @ V.strain_to_voigt(e), rtol=1e-12, atol=1e-12)
    # inverse: a Voigt tangent maps to a tensor with both minor symmetries and back
    Dv = rng.normal(size=(2, V.voigt_size(d), V.voigt_size(d)))
    c = V.voigt_to_tensor4(Dv)
    np.testing.assert_array_equal(c, np.swapaxes(c, -1, -2))
    np.testing.assert_array_equal(c, np.swapaxes(c, -3, -4))
    np.testing.assert_allclose(V.tensor4_to_voigt(c), Dv, rtol=1e-14)
    for _ in range(3):  # and it acts as Dv does
        e = sym(rng.normal(size=(d, d)))
        np.testing.assert_allclose(
            V.stress_to_voigt(np.einsum("pijkl,kl->pij", c, e)),
            Dv @ V.strain_to_voigt(e),
            rtol=1e-12,
            atol=1e-12,
        )


@pytest.mark.parametrize("d", [2, 3])
def test_isotropic_tangent_by_hand(d):
    lam, mu = 3.0, 2.0
    eye = np.eye(d)
    C = lam * np.einsum("ij,kl->ijkl", eye, eye) + mu * (
        np.einsum("ik,jl->ijkl", eye, eye) + np.einsum("il,jk->ijkl", eye, eye)
    )
    n = d * (d + 1) // 2
    ref = np.zeros((n, n))
    ref[:d, :d] = lam
    ref[range(d), range(d)] = lam + 2 * mu
    ref[range(d, n), range(d, n)] = mu
    np.testing.assert_allclose(V.tensor4_to_voigt(C), ref, rtol=1e-15)
    np.testing.assert_allclose(V.voigt_to_tensor4(ref), C, rtol=1e-15)


@pytest.mark.parametrize(
    "call,message",
    [
        (
            lambda: V.strain_to_voigt(np.zeros((2, 3))),
            r"eps has shape \(2, 3\): expected \(\.\.\., d, d\) with d = 2 or 3",
        ),
        (lambda: V.strain_to_voigt(np.zeros(3)), r"eps has shape \(3,\)"),
        (lambda: V.stress_to_voigt(np.zeros((4, 4))), r"sigma has shape \(4, 4\)"),
        (
            lambda: V.voigt_to_strain(np.zeros(4)),
            r"strain has shape \(4,\): expected \(\.\.\., 3\) or \(\.\.\., 6\)",
        ),
        (lambda: V.voigt_to_strain(np.float64(1.0)), r"strain has shape \(\)"),
        (lambda: V.voigt_to_stress(np.zeros((2, 5))), r"stress has shape \(2, 5\)"),
        (
            lambda: V.tensor4_to_voigt(np.zeros((2, 2, 2))),
            r"tangent has shape \(2, 2, 2\): expected \(\.\.\., d, d, d, d\)",
        ),
        (lambda: V.tensor4_to_voigt(np.zeros((2, 2, 2, 3))), r"tangent has shape \(2, 2, 2, 3\)"),
        (lambda: V.tensor4_to_voigt(np.zeros((4, 4, 4, 4))), r"tangent has shape \(4, 4, 4, 4\)"),
        (
            lambda: V.voigt_to_tensor4(np.zeros((3, 6))),
            r"tangent has shape \(3, 6\): expected \(\.\.\., nv, nv\)",
        ),
        (lambda: V.voigt_to_tensor4(np.zeros(3)), r"tangent has shape \(3,\)"),
        (lambda: V.voigt_to_tensor4(np.zeros((4, 4))), r"tangent has shape \(4, 4\)"),
    ],
)
def test_bad_shapes_are_named(call, message):
    with pytest.raises(ValueError, match=message):
        call()


@pytest.mark.parametrize("d", [2, 3])
def test_vectorized_over_several_leading_axes(d):
    """Leading axes (2, 5): every point as if alone (the leading sizes differ from d and nv)."""
    rng = np.random.default_rng(20 + d)
    n = V.voigt_size(d)
    a = rng.normal(size=(2, 5, d, d))
    ev, sv = V.strain_to_voigt(a), V.stress_to_voigt(a)
    assert ev.shape == sv.shape == (2, 5, n)
    for p in np.ndindex(2, 5):
        np.testing.assert_array_equal(ev[p], V.strain_to_voigt(a[p]))
        np.testing.assert_array_equal(V.voigt_to_strain(ev)[p], V.voigt_to_strain(ev[p]))
        np.testing.assert_array_equal(V.voigt_to_stress(sv)[p], V.voigt_to_stress(sv[p]))
    C = rng.normal(size=(2, 5) + (d,) * 4)
    D = V.tensor4_to_voigt(C)
    assert D.shape == (2, 5, n, n)
    np.testing.assert_array_equal(D[1, 3], V.tensor4_to_voigt(C[1, 3]))
    c = V.voigt_to_tensor4(D)
    assert c.shape == (2, 5) + (d,) * 4
    np.testing.assert_array_equal(c[1, 3], V.voigt_to_tensor4(D[1, 3]))
