"""rve.grains.report on synthetic descriptors whose statistics are set by hand: the mutation
report's errors, gradation, KS statistics and table, and the radius-field spectrum of fields built
from single Fourier modes (2D) and spherical harmonics (3D). No level set is measured: fast."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import stats

from rve import grains as G
from rve.grains.descriptors import Descriptors
from rve.grains.report import mutation_report, radius_spectrum


def desc(ar=0.5, rd=0.5, d=1.0, vs=0.2, sph=0.7, field=None, mesh=None, dim=2):
    mesh = mesh or G.RadialMesh.default(dim)
    z = np.zeros(dim)
    return Descriptors(
        dim=dim,
        volume=1.0,
        surface_area=1.0,
        volume_surface_ratio=vs,
        equivalent_diameter=d,
        centroid=z,
        principal_axes=np.eye(dim),
        principal_dimensions=np.ones(dim),
        aspect_ratio=ar,
        inscribed_radius=1.0,
        inscribed_center=z,
        circumscribed_radius=1.0,
        circumscribed_center=z,
        sphericity=sph,
        roundness=rd,
        regularity=0.5 * (sph + rd),
        corner_radii=np.zeros(0),
        corner_weights=np.zeros(0),
        n_corners=0,
        radius_field=np.ones(mesh.size) if field is None else field,
        mesh=mesh,
    )


PAR = dict(
    ar=[0.4, 0.6, 0.8], rd=[0.3, 0.5, 0.55], d=[1.0, 2.0, 4.0], vs=[0.1, 0.2, 0.3], sph=[0.6, 0.7, 0.9]
)
CLO = dict(
    ar=[0.5, 0.5, 0.7, 0.9],
    rd=[0.3, 0.6, 0.6, 0.7],
    d=[1.5, 2.0, 2.5, 5.0],
    vs=[0.2, 0.2, 0.2, 0.3],
    sph=[0.6, 0.6, 0.8, 0.8],
)
NAMES = {
    "ar": "aspect_ratio",
    "rd": "roundness",
    "d": "equivalent_diameter",
    "vs": "volume_surface_ratio",
    "sph": "sphericity",
}


def make(table, n):
    return [desc(**{k: v[i] for k, v in table.items()}) for i in range(n)]


def test_report_rows_by_hand():
    rep = mutation_report(make(PAR, 3), make(CLO, 4))
    assert rep.n_parents == 3 and rep.n_clones == 4
    assert list(rep.rows) == list(G.REPORT_QUANTITIES)
    for k, q in NAMES.items():
        a, b = np.array(PAR[k]), np.array(CLO[k])
        r = rep.rows[q]
        assert r["parent_mean"] == pytest.approx(a.mean()) and r["clone_mean"] == pytest.approx(b.mean())
        assert r["mean_error"] == pytest.approx(abs(b.mean() - a.mean()) / a.mean())
        assert r["parent_std"] == pytest.approx(a.std(ddof=1)) and r["clone_std"] == pytest.approx(
            b.std(ddof=1)
        )
        assert r["std_error"] == pytest.approx(abs(b.std(ddof=1) - a.std(ddof=1)) / a.std(ddof=1))
        # KS distance: the largest gap of the two empirical CDFs on the pooled values
        grid = np.concatenate([a, b])
        gap = max(abs(np.mean(a <= x) - np.mean(b <= x)) for x in grid)
        assert r["ks"] == pytest.approx(gap, abs=1e-12), q
        assert r["ks_pvalue"] == pytest.approx(stats.ks_2samp(a, b).pvalue)
    assert rep.max_mean_error() == max(r["mean_error"] for r in rep.rows.values())
    assert rep.max_std_error() == max(r["std_error"] for r in rep.rows.values())
    assert rep.max_mean_error() == pytest.approx((0.55 - 0.45) / 0.45)  # the roundness's, by hand


def test_gradation_by_hand():
    """Diameters (1, 2, 4): D10 = 1.2, D30 = 1.6, D60 = 2.4 (linear between order statistics);
    Cu = D60/D10 = 2, Cc = D30^2 / (D10 D60) = 2.56 / 2.88."""
    rep = mutation_report(make(PAR, 3), make(CLO, 4))
    np.testing.assert_allclose(rep.gradation["parents"], [1.2, 1.6, 2.4, 2.0, 2.56 / 2.88])
    # clones (1.5, 2, 2.5, 5): D10 = 1.65, D30 = 1.95, D60 = 2.4
    c = [1.65, 1.95, 2.4, 2.4 / 1.65, 1.95**2 / (1.65 * 2.4)]
    np.testing.assert_allclose(rep.gradation["clones"], c)
    assert rep.gradation["cu_error"] == pytest.approx(abs(c[3] - 2.0) / 2.0)
    assert rep.gradation["cc_error"] == pytest.approx(abs(c[4] - 2.56 / 2.88) / (2.56 / 2.88))


def test_table_and_zero_spread():
    rep = mutation_report(make(PAR, 3), make(CLO, 4))
    t = rep.table().splitlines()
    assert t[0] == "mutation report: 3 parents, 4 clones"
    r = rep.rows["aspect_ratio"]
    assert t[2] == (
        f"{'aspect_ratio':<22}{r['parent_mean']:>12.4g}{r['clone_mean']:>12.4g}{100 * r['mean_error']:>8.2f}"
        f"{r['parent_std']:>12.4g}{r['clone_std']:>12.4g}{100 * r['std_error']:>8.2f}"
        f"{r['ks']:>7.3f}{r['ks_pvalue']:>7.3f}"
    )
    assert t[-2].startswith(
        "Cu = D60/D10: parents 2.000, clones 1.455 (27.27 %); Cc = D30^2/(D10 D60): parents 0.889"
    )
    assert t[-1].startswith("radius-field power per degree 1..8, error %: ")
    same = [desc(ar=0.5), desc(ar=0.5)]
    rep2 = mutation_report(same, [desc(ar=0.6), desc(ar=0.4)], quantities=("aspect_ratio",))
    assert list(rep2.rows) == ["aspect_ratio"] and np.isnan(rep2.rows["aspect_ratio"]["std_error"])
    assert rep2.rows["aspect_ratio"]["mean_error"] == pytest.approx(0.0, abs=1e-15)


def test_report_bad_inputs():
    with pytest.raises(ValueError, match=r"parents/clones: 1 and 2; allowed: at least 2 of each"):
        mutation_report([desc()], [desc(), desc()])
    with pytest.raises(ValueError, match=r"parents/clones: 2 and 1"):
        mutation_report([desc(), desc()], [desc()])
    with pytest.raises(ValueError, match=r"quantities: 'colour'; allowed: "):
        mutation_report([desc(), desc()], [desc(), desc()], quantities=("colour",))


def test_spectrum_2d_single_modes():
    """r(theta) = 1 + e cos(k theta): power e^2 / 2 in mode k alone (r / mean r - 1 = e cos)."""
    mesh = G.RadialMesh.default(2)
    th = 2 * np.pi * np.arange(mesh.size) / mesh.size
    for k, e in ((2, 0.1), (3, 0.05), (8, 0.02)):
        p = radius_spectrum([desc(field=1 + e * np.cos(k * th + 0.3), mesh=mesh)])
        ref = np.zeros(8)
        ref[k - 1] = e * e / 2
        np.testing.assert_allclose(p, ref, atol=1e-15)
    two = radius_spectrum(
        [desc(field=1 + 0.1 * np.cos(2 * th), mesh=mesh), desc(field=np.ones(mesh.size), mesh=mesh)],
        degrees=3,
    )
    np.testing.assert_allclose(two, [0.0, 0.005 / 2, 0.0], atol=1e-15)  # the mean over the grains
    small = G.RadialMesh(2, 8)
    with pytest.raises(
        ValueError, match=r"degrees: 4 needs a polar mesh of >= 9 angles; allowed: degrees <= 3"
    ):
        radius_spectrum([desc(field=np.ones(8), mesh=small)], degrees=4)
    assert radius_spectrum([desc(field=np.ones(8), mesh=small)], degrees=3).shape == (3,)
    with pytest.raises(ValueError, match="descriptors: empty"):
        radius_spectrum([])
    for bad in (0, 1.5):
        with pytest.raises(ValueError, match=rf"degrees: {bad!r}; allowed: an integer >= 1"):
            radius_spectrum([desc()], degrees=bad)


def test_spectrum_3d_spherical_harmonics():
    """r = 1 + e Y_l0 on the thesis mesh: the fit puts e^2 / (4 pi) in degree l (Y_l0 orthonormal)."""
    mesh = G.RadialMesh.thesis()
    z = mesh.directions()[:, 2]
    y20 = np.sqrt(5 / (16 * np.pi)) * (3 * z * z - 1)
    y10 = np.sqrt(3 / (4 * np.pi)) * z
    for y, deg in ((y10, 1), (y20, 2)):
        e = 0.05
        r = 1 + e * y
        p = radius_spectrum([desc(field=r / 1.0, mesh=mesh, dim=3)])
        # r / mean(r) - 1 = (e y - e mean y) / (1 + e mean y): exact reference from the same normalisation
        rn = r / r.mean() - 1
        a = np.linalg.lstsq(np.column_stack([np.ones_like(z) / np.sqrt(4 * np.pi), y]), rn, rcond=None)[0]
        assert p[deg - 1] == pytest.approx(a[1] ** 2 / (4 * np.pi), rel=1e-6)
        assert p[deg - 1] == pytest.approx(e * e / (4 * np.pi), rel=0.05)
        others = np.delete(p, deg - 1)
        assert np.all(others < 1e-6 * p[deg - 1])
    coarse = G.RadialMesh(3, 8, 4)
    with pytest.raises(ValueError, match=r"degrees: 8 needs >= 81 mesh directions"):
        radius_spectrum([desc(field=np.ones(coarse.size), mesh=coarse, dim=3)])


def test_table_lines_and_spectrum_block_exactly():
    """The header, the gradation line and the spectrum line, character for character; the spectrum
    block holds the two mean spectra and their relative error, NaN where the parents' power is 0."""
    mesh = G.RadialMesh.default(2)
    th = 2 * np.pi * np.arange(mesh.size) / mesh.size
    par = [desc(d=1.0 + i, field=1 + 0.1 * np.cos(2 * th), mesh=mesh) for i in range(3)]
    clo = [
        desc(d=1.5 + i, field=1 + 0.05 * np.cos(2 * th) + 0.02 * np.cos(3 * th), mesh=mesh) for i in range(3)
    ]
    rep = mutation_report(par, clo)
    sp, sc = rep.spectrum["parents"], rep.spectrum["clones"]
    np.testing.assert_allclose(sp[:3], [0.0, 0.005, 0.0], atol=1e-15)
    np.testing.assert_allclose(sc[:3], [0.0, 0.00125, 0.0002], atol=1e-15)
    assert rep.spectrum["error"][1] == pytest.approx(0.75)
    round_parents = [desc(d=1.0 + i, mesh=mesh) for i in range(3)]  # r = 0 exactly: no power anywhere
    assert np.all(np.isnan(mutation_report(round_parents, clo).spectrum["error"]))
    lines = rep.table().splitlines()
    assert lines[1] == (
        f"{'quantity':<22}{'parent mean':>12}{'clone mean':>12}{'err %':>8}"
        f"{'parent std':>12}{'clone std':>12}{'err %':>8}{'KS':>7}{'p':>7}"
    )
    g = rep.gradation
    assert lines[-2] == (
        f"Cu = D60/D10: parents {g['parents'][3]:.3f}, clones {g['clones'][3]:.3f} "
        f"({100 * g['cu_error']:.2f} %); "
        f"Cc = D30^2/(D10 D60): parents {g['parents'][4]:.3f}, clones {g['clones'][4]:.3f} "
        f"({100 * g['cc_error']:.2f} %)"
    )
    e = rep.spectrum["error"]
    assert lines[-1] == "radius-field power per degree 1..8, error %: " + " ".join(
        f"{100 * v:.1f}" for v in e
    )
    assert "75.0" in lines[-1]


def test_spectrum_degree_limits_and_messages():
    mesh9 = G.RadialMesh(2, 9)  # 9 angles: modes up to 4
    assert radius_spectrum([desc(field=np.ones(9), mesh=mesh9)], degrees=4).shape == (4,)
    assert radius_spectrum([desc(field=np.ones(9), mesh=mesh9)], degrees=1).shape == (1,)
    with pytest.raises(ValueError, match=r"^descriptors: empty; allowed: a non-empty list of Descriptors$"):
        radius_spectrum([])
    with pytest.raises(
        ValueError, match=r"^degrees: 5 needs a polar mesh of >= 11 angles; allowed: degrees <= 4$"
    ):
        radius_spectrum([desc(field=np.ones(9), mesh=mesh9)], degrees=5)
    m3 = G.RadialMesh(3, 8, 2)  # 8 x (2 + poles) = 18 directions: degree 3 needs 16
    assert m3.size == 18
    assert radius_spectrum([desc(field=np.ones(18), mesh=m3, dim=3)], degrees=3).shape == (3,)
    with pytest.raises(ValueError, match=r"^degrees: 4 needs >= 25 mesh directions; "):
        radius_spectrum([desc(field=np.ones(18), mesh=m3, dim=3)], degrees=4)
    with pytest.raises(ValueError, match=r"^parents\[0\]: str; allowed: LevelSet or Descriptors$"):
        mutation_report(["a", "b"], [desc(), desc()])
    with pytest.raises(ValueError, match=r"^clones\[1\]: int; allowed: LevelSet or Descriptors$"):
        mutation_report([desc(), desc()], [desc(), 3])


@pytest.mark.parametrize("deg,m", [(2, 1), (2, -2), (3, -1), (3, 3)])
def test_spectrum_3d_real_harmonics_with_m(deg, m):
    """r = 1 + e Y_lm for m != 0 (the real harmonics sqrt(2) (-1)^m Re/Im Y_l|m|, unit norm):
    e^2 / (4 pi) in degree l, the rest near 0; the sign of Y_lm does not matter, its norm does."""
    from scipy.special import sph_harm_y

    mesh = G.RadialMesh.thesis()
    u = mesh.directions()
    theta, phi = np.arccos(np.clip(u[:, 2], -1, 1)), np.arctan2(u[:, 1], u[:, 0])
    y = sph_harm_y(deg, abs(m), theta, phi)
    ylm = np.sqrt(2.0) * (y.imag if m < 0 else y.real)
    e = 0.05
    p = radius_spectrum([desc(field=1 + e * ylm, mesh=mesh, dim=3)])
    assert p[deg - 1] == pytest.approx(e * e / (4 * np.pi), rel=0.05)
    assert np.all(np.delete(p, deg - 1) < 1e-3 * p[deg - 1])
    # a mixture of degrees 1 and 4 (a clone and its parent on different meshes compare)
    z = u[:, 2]
    y10 = np.sqrt(3 / (4 * np.pi)) * z
    q = radius_spectrum([desc(field=1 + e * ylm + 0.03 * y10, mesh=mesh, dim=3)], degrees=4)
    assert q[0] == pytest.approx(0.03**2 / (4 * np.pi), rel=0.05) and q[deg - 1] == pytest.approx(
        p[deg - 1], rel=0.05
    )
