"""Voigt conversions, the linear-elastic model and the material registry."""

import numpy as np
import pytest

from femdem import materials
from femdem.materials import LinearElastic, PointContext, isotropic_stiffness
from femdem.validate import SceneError
from femdem.voigt import (
    strain_to_voigt,
    stress_to_voigt,
    tensor4_to_voigt,
    voigt_size,
    voigt_to_strain,
    voigt_to_stress,
    voigt_to_tensor4,
)


def _sym(rng, n, d):
    a = rng.standard_normal((n, d, d))
    return 0.5 * (a + np.swapaxes(a, 1, 2))


@pytest.mark.parametrize("d", [2, 3])
def test_voigt_roundtrip_and_work(d):
    rng = np.random.default_rng(0)
    eps, sig = _sym(rng, 5, d), _sym(rng, 5, d)
    ev, sv = strain_to_voigt(eps), stress_to_voigt(sig)
    assert ev.shape == (5, voigt_size(d))
    np.testing.assert_allclose(voigt_to_strain(ev), eps, atol=1e-15)
    np.testing.assert_allclose(voigt_to_stress(sv), sig, atol=1e-15)
    # sigma : eps == sigma_v . eps_v  (engineering shear)
    np.testing.assert_allclose(np.einsum("nij,nij->n", sig, eps), np.einsum("ni,ni->n", sv, ev), rtol=1e-13)


def test_voigt_ordering_documented():
    e = np.zeros((3, 3))
    e[1, 2] = e[2, 1] = 0.5  # e_yz = 0.5 -> 2 e_yz = 1 at index 3
    e[0, 1] = e[1, 0] = 0.25  # 2 e_xy = 0.5 at index 5
    np.testing.assert_allclose(strain_to_voigt(e[None])[0], [0, 0, 0, 1.0, 0, 0.5])
    s = np.zeros((2, 2))
    s[0, 1] = s[1, 0] = 3.0
    np.testing.assert_allclose(stress_to_voigt(s[None])[0], [0, 0, 3.0])


@pytest.mark.parametrize("d", [2, 3])
def test_tensor4_voigt_consistent(d):
    E, nu = 7.0, 0.27
    D = isotropic_stiffness(d, E, nu)
    C = voigt_to_tensor4(D[None])[0]
    np.testing.assert_allclose(tensor4_to_voigt(C[None])[0], D, atol=1e-14)
    rng = np.random.default_rng(1)
    eps = _sym(rng, 4, d)
    sig_t = np.einsum("ijkl,nkl->nij", C, eps)
    np.testing.assert_allclose(stress_to_voigt(sig_t), strain_to_voigt(eps) @ D.T, atol=1e-13)


def test_isotropic_plane_strain_values():
    E, nu = 10.0, 0.25
    D = isotropic_stiffness(2, E, nu)
    lam = E * nu / ((1 + nu) * (1 - 2 * nu))
    mu = E / (2 * (1 + nu))
    np.testing.assert_allclose(D, [[lam + 2 * mu, lam, 0], [lam, lam + 2 * mu, 0], [0, 0, mu]])


def test_linear_elastic_contract():
    m = LinearElastic(2, 3, E=2.0, nu=0.2, context=PointContext.empty())
    de = np.array([[1e-3, 0, 0], [0, 1e-3, 0], [0, 0, 1e-3]])
    s1, t1 = m.update(de)
    s2, _ = m.update(2 * de)  # from the committed state, not cumulative
    np.testing.assert_allclose(s2, 2 * s1)
    m.rollback()
    s3, _ = m.update(de)
    np.testing.assert_allclose(s3, s1)
    m.commit()
    s4, _ = m.update(de)
    np.testing.assert_allclose(s4, 2 * s1)
    st = m.state_dict()
    m2 = LinearElastic(2, 3, E=2.0, nu=0.2)
    m2.load_state_dict(st)
    np.testing.assert_allclose(m2.update(de)[0], s4)
    assert t1.shape == (3, 3, 3)
    d = m.diagnostics()
    assert set(d) == {"mean_pressure", "von_mises", "stress_zz"} and d["von_mises"].shape == (3,)
    # empty point sets are legal
    e = LinearElastic(3, 0, E=1.0, nu=0.3)
    s, t = e.update(np.zeros((0, 6)))
    assert s.shape == (0, 6) and t.shape == (0, 6, 6)


def test_registry_and_param_validation():
    assert "linear_elastic" in materials.available()
    p = materials.validate("linear_elastic", {"E": 1.0, "nu": 0.3}, "materials.soil")
    assert p["initial_stress"] is None
    with pytest.raises(SceneError, match=r"materials\.soil\.nu = 0\.6"):
        materials.validate("linear_elastic", {"E": 1.0, "nu": 0.6}, "materials.soil")
    with pytest.raises(SceneError, match=r"materials\.soil\.Young.*unknown parameter"):
        materials.validate("linear_elastic", {"Young": 1.0, "nu": 0.3}, "materials.soil")
    with pytest.raises(SceneError, match=r"materials\.soil\.E is missing"):
        materials.validate("linear_elastic", {"nu": 0.3}, "materials.soil")
    with pytest.raises(KeyError, match="not registered"):
        materials.get("no_such_model")
    materials.register("lazy_broken_test", "femdem.no_such_module:Model", overwrite=True)
    try:
        with pytest.raises(ImportError, match="cannot be imported"):
            materials.get("lazy_broken_test")
    finally:
        materials.unregister("lazy_broken_test")
