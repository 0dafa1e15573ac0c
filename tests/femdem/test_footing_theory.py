"""Bearing-capacity factors, the strip-footing lower bound and the footing mesh (femdem.footing).

The reference values are the tables of the textbooks (e.g. Das, Principles of Foundation
Engineering: N_c, N_q of Prandtl/Reissner and N_gamma of Vesic 1973; Meyerhof's and Hansen's
N_gamma), printed to two decimals.
"""

import math

import numpy as np
import pytest

from femdem import footing as F

TABLE = {  # phi: (N_c, N_q, N_gamma Vesic, N_gamma Meyerhof, N_gamma Hansen)
    0: (5.14, 1.00, 0.00, 0.00, 0.00),
    20: (14.83, 6.40, 5.39, 2.87, 2.95),
    30: (30.14, 18.40, 22.40, 15.67, 15.07),
    40: (75.31, 64.20, 109.41, 93.69, 79.54),
}


@pytest.mark.parametrize("phi", sorted(TABLE))
def test_bearing_capacity_factors_match_the_tables(phi):
    nc, nq, ng_v, ng_m, ng_h = TABLE[phi]
    assert round(F.N_c(phi), 2) == nc
    assert round(F.N_q(phi), 2) == nq
    assert round(F.N_gamma(phi, "vesic"), 2) == ng_v
    assert round(abs(F.N_gamma(phi, "meyerhof")), 2) == ng_m
    assert round(abs(F.N_gamma(phi, "hansen")), 2) == ng_h


def test_terzaghi_superposition_and_bad_method():
    phi, q, c, gamma, B = 30.0, 1e4, 2e3, 18e3, 1.5
    want = c * 30.14 + q * 18.40 + 0.5 * gamma * B * 22.40
    assert F.bearing_capacity(phi, q=q, c=c, gamma=gamma, B=B) == pytest.approx(want, rel=5e-4)
    with pytest.raises(ValueError, match="method = 'terzaghi'"):
        F.N_gamma(30, "terzaghi")


def test_lower_bound_is_kp_squared_q_and_below_prandtl():
    """K_p(30 deg) = 3 exactly, so the two-zone bound is 9 q; a lower bound can never exceed the
    exact (slip-line) collapse pressure of the same associated soil, q N_q (Prandtl)."""
    assert F.passive_coefficient(30.0) == pytest.approx(3.0, rel=1e-12)
    assert F.lower_bound_pressure(30.0, 2.0) == pytest.approx(18.0, rel=1e-12)
    for phi in np.linspace(1.0, 50.0, 50):
        assert F.lower_bound_pressure(phi, 1.0) < F.N_q(phi)


def test_two_zone_field_is_admissible():
    """The field of the bound, checked on paper's terms: tractions continuous across x = b (sigma_x
    equal, no shear), and sigma_1 / sigma_3 = K_p (Coulomb with c = 0 at yield) in both zones."""
    phi, q = 27.0, 1.0
    kp = F.passive_coefficient(phi)
    zone1 = (kp * q, kp**2 * q)  # (sigma_x, sigma_y), compression positive, tau_xy = 0
    zone2 = (kp * q, q)
    assert zone1[0] == zone2[0]
    for sx, sy in (zone1, zone2):
        s1, s3 = max(sx, sy), min(sx, sy)
        assert math.degrees(math.asin((s1 - s3) / (s1 + s3))) == pytest.approx(phi, abs=1e-9)
    assert zone1[1] == pytest.approx(F.lower_bound_pressure(phi, q))


def test_davis_angle():
    assert F.davis_friction_angle(30.0, 30.0) == pytest.approx(30.0, abs=1e-12)
    assert F.davis_friction_angle(30.0, 0.0) == pytest.approx(math.degrees(math.atan(0.5)), abs=1e-12)
    assert F.davis_friction_angle(30.0, 10.0) < 30.0


def test_footing_mesh_groups_have_the_right_lengths(tmp_path):
    """The facet groups of the gmsh footing mesh, read back through DOLFINx, have the lengths of
    the sides they name, and the soil group covers the rectangle's area."""
    import gmsh  # noqa: F401  (a dependency: a missing gmsh fails, it is not skipped)

    from femdem._fenics import fem, ufl
    from femdem.meshing import build_mesh, mesh_groups
    from femdem.scene import MeshSpec

    geo = F.FootingGeometry(half_width=0.4, width=2.0, depth=1.2, h_fine=0.15, h_coarse=0.4)
    path = tmp_path / "f.msh"
    info = F.footing_mesh(str(path), geo)
    assert info["cells"] > 10
    msh = build_mesh(MeshSpec("file", 2, path=str(path)))
    groups = mesh_groups(msh)
    assert set(groups.groups) == set(F.GROUPS)
    ft = groups.tags[1]
    ds = ufl.Measure("ds", domain=msh, subdomain_data=ft)
    want = {"footing": 0.4, "surface": 1.6, "symmetry": 1.2, "far_side": 1.2, "bottom": 2.0}
    for name, length in want.items():
        got = fem.assemble_scalar(fem.form(1.0 * ds(groups.groups[name].tag)))
        assert got == pytest.approx(length, rel=1e-12), name
    dx = ufl.Measure("dx", domain=msh, subdomain_data=groups.tags[2])
    assert fem.assemble_scalar(fem.form(1.0 * dx(groups.groups["soil"].tag))) == pytest.approx(2.4, rel=1e-12)


def test_footing_geometry_is_checked():
    with pytest.raises(ValueError, match=r"width = 0.3: expected > half_width"):
        F.FootingGeometry(half_width=0.5, width=0.3).check()
    with pytest.raises(ValueError, match=r"h_fine = 1.0: expected <= h_coarse"):
        F.FootingGeometry(h_fine=1.0, h_coarse=0.5).check()
