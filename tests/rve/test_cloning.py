"""Parents (images, synthetic), geometric stochastic cloning (thesis Ch. 4), mutation report,
clone library."""

from __future__ import annotations

import importlib.util
import os
from pathlib import Path

import numpy as np
import pytest

from rve import clonelib, cloning as C, morphology as M, parents as P

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def parents2d():
    return P.synthetic_parents(40, dim=2, seed=7, cells_across=20, rounding=(0.2, 0.8))


@pytest.fixture(scope="module")
def dna2d(parents2d):
    return C.extract_dna(parents2d)


@pytest.fixture(scope="module")
def clones2d(dna2d):
    return {m: C.clone(dna2d, 40, method=m, knobs=C.CloningKnobs(cells_across=20), seed=11) for m in C.METHODS}


@pytest.fixture(scope="module")
def parents3d():
    return P.synthetic_parents(8, dim=3, seed=2, cells_across=10, rounding=(0.3, 0.8))


# ----------------------------------------------------------------------------------------------
# parents
# ----------------------------------------------------------------------------------------------


def test_convex_sdf_is_exact():
    rng = np.random.default_rng(0)
    for dim in (2, 3):
        v = rng.normal(size=(9, dim))
        x = rng.normal(size=(400, dim)) * 2
        sd = P.convex_sdf(v, x)
        # brute force: distance to a dense sampling of the hull boundary
        from scipy.spatial import ConvexHull, cKDTree

        h = ConvexHull(v)
        k = 300 if dim == 2 else 40
        pts = []
        for simplex in h.simplices:
            a = v[simplex]
            if dim == 2:
                t = np.linspace(0, 1, k)[:, None]
                pts.append(a[0] + t * (a[1] - a[0]))
            else:
                u, w = np.meshgrid(np.linspace(0, 1, k), np.linspace(0, 1, k))
                m = (u + w) <= 1
                pts.append(a[0] + u[m, None] * (a[1] - a[0]) + w[m, None] * (a[2] - a[0]))
        d, _ = cKDTree(np.concatenate(pts)).query(x)
        tol = 0.01 if dim == 2 else 0.03
        np.testing.assert_allclose(np.abs(sd), d, atol=tol)
        assert np.all(sd[d > tol] * np.sign(sd[d > tol]) > 0)


def test_synthetic_parents_seeded_and_truthful():
    a, info = P.synthetic_parents(12, dim=2, seed=5, cells_across=24, return_info=True)
    b = P.synthetic_parents(12, dim=2, seed=5, cells_across=24)
    c = P.synthetic_parents(12, dim=2, seed=6, cells_across=24)
    for x, y in zip(a, b):
        np.testing.assert_array_equal(x.phi, y.phi)
    assert any(x.shape != y.shape or not np.array_equal(x.phi, y.phi) for x, y in zip(a, c))
    # roundness measured vs the construction's truth (every corner has the rounding radius)
    meas = np.array([M.roundness(ls) for ls in a])
    true = np.array([i["rounding"] / M.inscribed_radius(ls) for ls, i in zip(a, info)])
    assert np.mean(np.abs(meas - np.minimum(true, 1.0))) < 0.05


def test_synthetic_parents_3d(parents3d):
    ds = M.describe_many(parents3d)
    assert all(0.05 < d.aspect_ratio <= 1.0 and 0 < d.roundness <= 1 for d in ds)
    assert all(d.dim == 3 for d in ds)


def _label_image():
    img = np.zeros((80, 60), dtype=np.int32)
    yy, xx = np.mgrid[:80, :60]
    img[(yy - 20) ** 2 + (xx - 20) ** 2 <= 12**2] = 3
    img[50:70, 30:52] = 7
    return img


@pytest.mark.parametrize("ext", [".npy", ".npz", ".tif"])
def test_load_labels_from_files(tmp_path, ext):
    img = _label_image()
    path = tmp_path / f"labels{ext}"
    if ext == ".npy":
        np.save(path, img)
    elif ext == ".npz":
        np.savez(path, labels=img)
    else:
        tifffile = pytest.importorskip("tifffile")
        tifffile.imwrite(path, img)
    g = 0.1
    out = P.load_labels(path, spacing=g, smooth=1.0)
    assert sorted(out) == [3, 7]
    disc, square = out[3], out[7]
    assert M.volume(disc) == pytest.approx(np.sum(img == 3) * g * g, rel=0.04)
    assert M.volume(square) == pytest.approx(np.sum(img == 7) * g * g, rel=0.04)
    # image coordinates kept: voxel (i, j) at spacing * (i, j)
    np.testing.assert_allclose(M.centroid(disc), [2.0, 2.0], atol=0.05)
    np.testing.assert_allclose(M.centroid(square), [5.95, 4.05], atol=0.05)
    assert M.sphericity(disc) > 0.9


def test_load_labels_3d_volume():
    vol = np.zeros((30, 30, 30), dtype=np.uint8)
    zz, yy, xx = np.mgrid[:30, :30, :30]
    vol[(zz - 15) ** 2 + (yy - 15) ** 2 + (xx - 15) ** 2 <= 9**2] = 1
    out = P.load_labels(vol, spacing=1.0)
    assert list(out) == [1]
    d = M.describe(out[1])
    assert d.sphericity > 0.9
    assert d.volume == pytest.approx(np.sum(vol) * 1.0, rel=0.04)


def test_load_labels_bad_inputs(tmp_path):
    with pytest.raises(ValueError, match="path"):
        P.load_labels(tmp_path / "nothing.npy")
    bad = tmp_path / "labels.png"
    bad.write_bytes(b"x")
    with pytest.raises(ValueError, match="extension"):
        P.load_labels(bad)
    with pytest.raises(ValueError, match="labels"):
        P.load_labels(_label_image(), labels=[99])
    with pytest.raises(ValueError, match="dtype"):
        P.load_labels(np.full((4, 4), 0.5))
    with pytest.raises(ValueError, match="mask"):
        P.mask_to_levelset(np.zeros((5, 5), dtype=bool))


def test_parents_bad_inputs():
    with pytest.raises(ValueError, match="dim"):
        P.synthetic_parents(3, dim=4)
    with pytest.raises(ValueError, match="elongation"):
        P.synthetic_parents(3, elongation=(0.5, 1.5))
    with pytest.raises(ValueError, match="n_points"):
        P.synthetic_parents(3, n_points=(2, 3))
    with pytest.raises(ValueError, match="rounding"):
        P.convex_levelset(np.eye(3)[:, :2], -1.0, spacing=0.1)


# ----------------------------------------------------------------------------------------------
# building blocks
# ----------------------------------------------------------------------------------------------


@pytest.mark.parametrize("mesh", [M.RadialMesh(2, 64), M.RadialMesh.thesis()], ids=lambda m: m.name)
def test_radial_levelset_is_a_signed_distance(mesh):
    ls = C.radial_levelset(np.full(mesh.size, 1.0), mesh, cells_across=20)
    x = np.stack(np.meshgrid(*ls.grid_points(), indexing="ij"), axis=-1)
    exact = np.linalg.norm(x, axis=-1) - 1.0
    band = np.abs(exact) < 2 * ls.spacing
    err = np.abs(np.asarray(ls.phi) - exact) / ls.spacing
    assert err[band].max() < 0.06
    assert err.max() < 0.1


def test_radial_levelset_reproduces_a_parent(parents2d, dna2d):
    i = 3
    ls = C.radial_levelset(dna2d.radius[i], dna2d.mesh, cells_across=24)
    d = M.describe(ls, mesh=dna2d.mesh)
    ref = dna2d.descriptors[i]
    assert d.volume == pytest.approx(ref.volume, rel=0.02)
    assert d.aspect_ratio == pytest.approx(ref.aspect_ratio, rel=0.03)
    np.testing.assert_allclose(d.radius_field, ref.radius_field, rtol=0.03)


def test_polish_raises_roundness_to_target():
    mesh = M.RadialMesh(2, 64)
    r = 1.0 + 0.08 * np.random.default_rng(1).normal(size=mesh.size)
    ls = C.radial_levelset(r, mesh, cells_across=20)
    r0 = M.roundness(ls)
    target = min(1.0, r0 + 0.2)
    out = C.polish(ls, target, preserve_volume=True, refine=True)
    assert out.rounds >= 1
    assert out.roundness == pytest.approx(target, abs=0.05)
    assert M.volume(out.levelset) == pytest.approx(M.volume(ls), rel=0.01)
    plain = C.polish(ls, target)
    assert plain.roundness >= target


def test_dna_shapes(dna2d):
    n, m = dna2d.n, dna2d.mesh.size
    assert dna2d.radius.shape == dna2d.normalised.shape == (n, m)
    assert dna2d.principal_dimensions.shape == (n, 2)
    assert np.all(dna2d.aspect_ratio <= 1.0) and np.all(dna2d.normalised_std() > 0)
    np.testing.assert_allclose(dna2d.min_dimension, dna2d.principal_dimensions[:, -1])


# ----------------------------------------------------------------------------------------------
# cloning
# ----------------------------------------------------------------------------------------------


def test_clone_is_deterministic(dna2d):
    kn = C.CloningKnobs(cells_across=16)
    for method in C.METHODS:
        a = C.clone(dna2d, 3, method=method, knobs=kn, seed=42)
        b = C.clone(dna2d, 3, method=method, knobs=kn, seed=42)
        for x, y in zip(a.levelsets, b.levelsets):
            np.testing.assert_array_equal(x.phi, y.phi)
            np.testing.assert_array_equal(x.origin, y.origin)
        c = C.clone(dna2d, 3, method=method, knobs=kn, seed=43)
        assert not all(x.shape == y.shape and np.array_equal(x.phi, y.phi) for x, y in zip(a.levelsets, c.levelsets))


def test_clones_are_valid_grains(clones2d):
    for cs in clones2d.values():
        assert len(cs) == 40
        for ls, d in zip(cs.levelsets, cs.descriptors):
            assert np.any(ls.phi < 0)
            np.testing.assert_allclose(d.centroid, 0.0, atol=1e-6)  # centred at the centroid
            assert 0 < d.roundness <= 1 and 0 < d.aspect_ratio <= 1


def test_clone_statistics_follow_the_parents(dna2d, clones2d):
    """Loose but meaningful at 40 parents / 40 clones (sampling alone gives a few per cent)."""
    rep = C.mutation_report(dna2d, clones2d["pca"])
    r = rep.rows
    assert r["aspect_ratio"]["mean_error"] < 0.08
    assert r["roundness"]["mean_error"] < 0.08
    assert r["equivalent_diameter"]["mean_error"] < 0.08
    assert r["volume_surface_ratio"]["mean_error"] < 0.10
    assert max(v["std_error"] for v in r.values()) < 0.35
    assert all(v["ks_pvalue"] > 0.01 for v in r.values())
    # the thesis method: embryos are rough, polishing reaches the sorted targets from below
    th = clones2d["thesis"]
    final = np.array([d.roundness for d in th.descriptors])
    reached = th.embryo_roundness < th.target_roundness
    assert np.all(final[reached] >= th.target_roundness[reached] - 1e-12)
    rep_t = C.mutation_report(dna2d, th)
    assert rep_t.rows["aspect_ratio"]["mean_error"] < 0.1


def test_pca_targets_are_met(clones2d):
    cs = clones2d["pca"]
    final = np.array([d.roundness for d in cs.descriptors])
    reach = cs.embryo_roundness < cs.target_roundness
    assert np.median(np.abs(final[reach] - cs.target_roundness[reach])) < 0.02


def test_clone_3d_smoke(parents3d):
    kn = C.CloningKnobs(cells_across=10, mesh=M.RadialMesh(3, 16, 8))
    for method in C.METHODS:
        cs = C.clone(parents3d, 2, method=method, knobs=kn, seed=1)
        assert len(cs) == 2 and cs.mesh.name == "sphere-16x(8+poles)"
        for ls, d in zip(cs.levelsets, cs.descriptors):
            assert ls.dim == 3 and np.any(ls.phi < 0)
            assert 0 < d.aspect_ratio <= 1 and 0 < d.roundness <= 1


def test_output_grid_and_dtype_knobs(dna2d):
    kn = C.CloningKnobs(cells_across=16, output_cells=30, dtype="float32")
    cs = C.clone(dna2d, 2, method="pca", knobs=kn, seed=3)
    for ls, d in zip(cs.levelsets, cs.descriptors):
        assert ls.phi.dtype == np.float32
        ext = d.principal_dimensions[-1]
        assert ext / ls.spacing == pytest.approx(30, rel=0.1)


def test_mutation_report_against_hand_computed_errors():
    """Three parent and four clone ellipses of known semi-axes: aspect ratio b / a and equivalent
    diameter 2 sqrt(a b) are analytic, and the report's errors are recomputed here from them by
    hand (mean, ddof=1 std, linear-interpolated percentiles for C_u and C_c, the two-sample KS
    distance); the measured level sets carry a discretization error of ~0.1 %."""
    from rve import shapes

    par = [(1.0, 0.5), (2.0, 1.6), (3.0, 3.0)]
    clo = [(1.5, 0.9), (2.5, 1.5), (2.0, 2.0), (3.5, 2.1)]

    def levelsets(ab):
        return [shapes.ellipse(a, b, spacing=b / 60) for a, b in ab]

    rep = C.mutation_report(levelsets(par), levelsets(clo))

    def stats(ab):
        ab = np.array(ab)
        return {"aspect_ratio": ab[:, 1] / ab[:, 0], "equivalent_diameter": 2 * np.sqrt(ab[:, 0] * ab[:, 1])}

    sp, sc = stats(par), stats(clo)
    for q in ("aspect_ratio", "equivalent_diameter"):
        pm, cm = sp[q].mean(), sc[q].mean()
        ps, cs = sp[q].std(ddof=1), sc[q].std(ddof=1)
        row = rep.rows[q]
        assert row["mean_error"] == pytest.approx(abs(cm - pm) / pm, abs=3e-3), q
        assert row["std_error"] == pytest.approx(abs(cs - ps) / ps, abs=1e-2), q
    # KS distance of the diameters: the largest gap between the two empirical CDFs
    grid = np.sort(np.concatenate([sp["equivalent_diameter"], sc["equivalent_diameter"]]))
    cdf = [np.searchsorted(np.sort(x), grid, side="right") / len(x) for x in (sp["equivalent_diameter"],
                                                                             sc["equivalent_diameter"])]
    assert rep.rows["equivalent_diameter"]["ks"] == pytest.approx(np.max(np.abs(cdf[0] - cdf[1])), abs=1e-12)

    def gradation(d):
        d = np.sort(d)
        def pct(p):  # linear interpolation between order statistics (numpy's default)
            x = (len(d) - 1) * p / 100
            i = int(np.floor(x))
            return d[i] + (x - i) * (d[min(i + 1, len(d) - 1)] - d[i])
        d10, d30, d60 = pct(10), pct(30), pct(60)
        return d60 / d10, d30**2 / (d10 * d60)

    (cu_p, cc_p), (cu_c, cc_c) = gradation(sp["equivalent_diameter"]), gradation(sc["equivalent_diameter"])
    assert rep.gradation["cu_error"] == pytest.approx(abs(cu_c - cu_p) / cu_p, abs=5e-3)
    assert rep.gradation["cc_error"] == pytest.approx(abs(cc_c - cc_p) / cc_p, abs=5e-3)
    assert rep.n_parents == 3 and rep.n_clones == 4 and "aspect_ratio" in rep.table()


def test_radius_spectrum_of_an_ellipse():
    """r(theta) = R / mean R - 1 of an ellipse of small eccentricity is eps cos(2 theta) to first
    order, eps = (a - b) / (a + b): its power sits in mode 2, eps^2 / 2, and the odd modes vanish."""
    from rve import shapes

    a, b = 1.0, 0.9
    d = M.describe(shapes.ellipse(a, b, spacing=0.01))
    p = C.radius_spectrum([d], degrees=4)
    eps = (a - b) / (a + b)
    assert p[1] == pytest.approx(eps**2 / 2, rel=0.03)
    assert p[0] < 1e-3 * p[1] and p[2] < 1e-3 * p[1]


def test_plots_write_png(tmp_path, parents2d, clones2d, parents3d):
    p1 = C.plot_histograms(parents2d, clones2d["pca"], tmp_path / "h.png")
    p2 = C.plot_gallery(parents2d, clones2d["pca"], tmp_path / "g.png", n=3)
    p3 = C.plot_gallery(parents3d[:2], parents3d[2:4], tmp_path / "g3.png", n=2)
    for p in (p1, p2, p3):
        assert os.path.getsize(p) > 1000
        assert open(p, "rb").read(8) == b"\x89PNG\r\n\x1a\n"


def test_cloning_bad_inputs(dna2d, parents2d):
    for kw, name in [
        (dict(cells_across=3), "cells_across"),
        (dict(mesh="16x8"), "mesh"),
        (dict(truncation=0.0), "truncation"),
        (dict(output_cells=2), "output_cells"),
        (dict(roundness_points=4), "roundness_points"),
        (dict(attack=1.5), "attack"),
        (dict(polish_iterations=0), "polish_iterations"),
        (dict(interpolation="spline"), "interpolation"),
        (dict(pca_variance=0.0), "pca_variance"),
        (dict(pca_bandwidth=-1.0), "pca_bandwidth"),
        (dict(pca_model="v4"), "pca_model"),
        (dict(pca_variance=1.5), "pca_variance"),
        (dict(dtype="float16"), "dtype"),
    ]:
        with pytest.raises(ValueError, match=name):
            C.CloningKnobs(**kw)
    with pytest.raises(ValueError, match="method"):
        C.clone(dna2d, 2, method="genetic")
    with pytest.raises(ValueError, match="n"):
        C.clone(dna2d, 0)
    with pytest.raises(ValueError, match="source"):
        C.clone([], 2)
    with pytest.raises(ValueError, match="mesh"):
        C.clone(parents2d[:3], 1, knobs=C.CloningKnobs(mesh=M.RadialMesh.thesis()))
    with pytest.raises(ValueError, match="parents"):
        C.extract_dna([parents2d[0], "grain"])
    with pytest.raises(ValueError, match="values"):
        C.radial_levelset(np.ones(5), M.RadialMesh(2, 64))


def test_knobs_dict_round_trip():
    k = C.CloningKnobs(cells_across=30, mesh=M.RadialMesh(3, 32, 16), truncation=2.0, attack=0.3,
                       pca_model="v2", pca_variance=0.9)
    assert C.CloningKnobs.from_dict(k.to_dict()) == k


@pytest.mark.parametrize("size", ["separate", "joint"])
def test_pca_model_reconstructs_the_parents(dna2d, size):
    """mean + Z basis + residual is every parent's log radius field exactly; with "separate" the
    first score is the parent's mean log radius (its size) and the shape components are
    orthogonal to it."""
    mu, basis, Z, resid = C._pca(dna2d, 0.9, size)
    f = np.log(dna2d.radius)
    assert np.allclose(mu + Z @ basis + resid, f, atol=1e-10)
    if size == "separate":
        s = f.mean(axis=1)
        assert np.allclose(Z[:, 0], s - s.mean())
        assert np.allclose(basis[0], 1.0) and np.allclose(basis[1:].sum(axis=1), 0.0, atol=1e-10)


def test_pca_model_defaults_by_dimension():
    k = C.CloningKnobs()
    assert k.pca_model_for(2) == "v1" and k.pca_model_for(3) == "v3"
    assert k.pca_variance_for("v1") == 0.95 and k.pca_variance_for("v2") == 0.8
    assert k.pca_variance_for("v3") == 0.8
    assert C.CloningKnobs(pca_model="v1").pca_model_for(3) == "v1"
    assert C.CloningKnobs(pca_variance=0.9).pca_variance_for("v2") == 0.9


@pytest.mark.parametrize("model", ["v2", "v3"])
def test_pca_v2_v3_clones_2d_are_valid(dna2d, model):
    cs = C.clone(dna2d, 6, method="pca", knobs=C.CloningKnobs(cells_across=20, pca_model=model), seed=4)
    assert len(cs) == 6
    for d in cs.descriptors:
        assert np.isfinite(d.aspect_ratio) and 0 < d.roundness <= 1


def test_balanced_picks_use_every_parent_equally():
    rng = np.random.default_rng(0)
    idx = C._balanced_picks(7, 23, rng)
    counts = np.bincount(idx, minlength=7)
    assert idx.shape == (23,) and counts.min() == 3 and counts.max() == 4


# ----------------------------------------------------------------------------------------------
# clone library
# ----------------------------------------------------------------------------------------------


def test_library_round_trip(tmp_path, clones2d, parents3d):
    cs = clones2d["pca"]
    path = clonelib.save_clones(tmp_path / "lib2d.npz", cs)
    lib = clonelib.load_library(path)
    assert lib.version == clonelib.VERSION and len(lib) == len(cs)
    assert lib.meta["method"] == "pca" and lib.meta["seed"] == 11
    assert C.CloningKnobs.from_dict(lib.meta["knobs"]) == cs.knobs
    for a, b in zip(cs.levelsets, lib.levelsets):
        np.testing.assert_array_equal(a.phi, b.phi)
        np.testing.assert_array_equal(a.origin, b.origin)
        assert a.spacing == b.spacing
    for a, b in zip(cs.descriptors, lib.descriptors):
        assert a.roundness == b.roundness and a.n_corners == b.n_corners and a.mesh == b.mesh
        np.testing.assert_array_equal(a.corner_radii, b.corner_radii)
        np.testing.assert_array_equal(a.radius_field, b.radius_field)
    levelsets, descriptors = lib
    assert len(levelsets) == len(descriptors)
    # 3D, float32, no descriptors
    p3 = clonelib.save_library(tmp_path / "lib3d.npz", parents3d[:2], None, {"note": "synthetic"}, dtype="float32")
    lib3 = clonelib.load_library(p3)
    assert lib3.descriptors is None and lib3.meta == {"note": "synthetic"}
    assert lib3.levelsets[0].phi.dtype == np.float32 and lib3.levelsets[0].dim == 3
    np.testing.assert_allclose(lib3.levelsets[1].phi, parents3d[1].phi, rtol=1e-6, atol=1e-7)
    assert not [f for f in os.listdir(tmp_path) if f.endswith(".tmp")]


def test_library_version_and_format_checked(tmp_path, parents2d):
    import json

    path = clonelib.save_library(tmp_path / "lib.npz", parents2d[:2])

    def rewrite(**changes):
        with np.load(path) as z:
            d = {k: z[k] for k in z.files}
        head = json.loads(bytes(d["meta"]).decode())
        head.update(changes)
        d["meta"] = np.frombuffer(json.dumps(head).encode(), dtype=np.uint8)
        np.savez(path, **d)

    lib = clonelib.load_library(path)
    assert len(lib.templates) == 2 and lib.templates[0].n_nodes > 0 and lib.templates[0].volume > 0
    rewrite(version=clonelib.VERSION + 1)
    with pytest.raises(ValueError, match="version"):
        clonelib.load_library(path)
    rewrite(format="something-else")
    with pytest.raises(ValueError, match="format"):
        clonelib.load_library(path)
    with pytest.raises(ValueError, match="path"):
        clonelib.load_library(tmp_path / "missing.npz")


def test_library_bad_inputs(tmp_path, parents2d, parents3d):
    with pytest.raises(ValueError, match="levelsets"):
        clonelib.save_library(tmp_path / "a.npz", [])
    with pytest.raises(ValueError, match="levelsets"):
        clonelib.save_library(tmp_path / "a.npz", [parents2d[0], parents3d[0]])
    with pytest.raises(ValueError, match="descriptors"):
        clonelib.save_library(tmp_path / "a.npz", parents2d[:2], [M.describe(parents2d[0])])
    with pytest.raises(ValueError, match="dtype"):
        clonelib.save_library(tmp_path / "a.npz", parents2d[:2], dtype="int8")
    with pytest.raises(ValueError, match="meta"):
        clonelib.save_library(tmp_path / "a.npz", parents2d[:2], meta={"x": object()})
    assert not os.path.exists(tmp_path / "a.npz")


# ----------------------------------------------------------------------------------------------
# the example's documented number
# ----------------------------------------------------------------------------------------------


def test_example_cloning_synthetic_smoke():
    spec = importlib.util.spec_from_file_location("cloning_synthetic", ROOT / "examples" / "cloning_synthetic.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    res = mod.run(mod.setup(smoke=True))
    assert res["aspect_ratio_mean_error_pca"] < 0.08
    assert res["pca"]["report"].n_clones == 40


def test_stretched_field_maps_an_ellipsoid_to_an_ellipsoid():
    """The proportion correction of PCA clones: x -> T x of a star-shaped radius field."""
    mesh = M.RadialMesh(3, 48, 24)
    d = mesh.directions()
    semi = np.array([1.0, 0.7, 0.5])
    c = np.array([1.2, 1.0, 1 / 1.2])
    got = C._stretched_field(C._ellipsoid_radius(d, semi), mesh, np.diag(c), "cubic")
    want = C._ellipsoid_radius(d, semi * c)
    assert np.max(np.abs(got / want - 1)) < 0.01
    assert np.allclose(C._stretched_field(want, mesh, np.eye(3), "linear"), want)
