"""Descriptors on rasterized and noisy grains of known shape, at several resolutions.

A user's grains come from segmented images, not from analytic level sets. This script renders
known shapes as a scanner would (:func:`rve.parents.synthetic_scan`: partial volume, blur,
noise), segments them back (:func:`rve.parents.segment_scan`), builds their level sets
(:func:`rve.parents.load_labels`) and compares the descriptors with the analytic values:

* 2D: a disc (S = R = 1, no corners); rounded squares and a rounded hexagon (every corner has
  the rounding radius r_c, so R = r_c / r_in; S from the inscribed and circumscribed radii); an
  ellipse b/a = 0.6 (S = b/a; its roundness has no closed form: the reference is the same
  definition on the exact level set at 240 cells across r_in);
* 3D: a sphere, an ellipsoid (1, 0.7, 0.5) (S = 0.5) and a box (1.6, 1.3, 1) with every edge
  rounded by 0.5 (R = 0.5).

Each shape is scanned at several resolutions (r_in in pixels) in two conditions: "binary" (the
partial-volume image thresholded at 1/2, no blur, no noise: pixelation only) and "noisy" (blur
1 px, Gaussian noise 0.2 of the contrast, prefilter 1 px, Otsu threshold), each over several
seeds (a random sub-pixel shift and rotation, and the noise). Printed: mean +- standard
deviation over the seeds of R - R_true, S - S_true and of the number of corners, and the value
on the exact level set with the same settings (``exact``: the bias of the definition itself at
this smoothing, free of pixelation).

    python benchmarks/bench_morphology_noise.py [--seeds 5] [--dims 2 3] [--smoothing 0.15]
"""

from __future__ import annotations

import argparse
import time

import numpy as np
from scipy.spatial.transform import Rotation

from rve import morphology as M
from rve import parents as P
from rve import shapes

RES_2D = (15, 30, 60, 120)
RES_3D = (10, 20)
CONDITIONS = {
    "binary": dict(blur=0.0, noise=0.0, prefilter=0.0, threshold=0.5),
    "noisy": dict(blur=1.0, noise=0.2, prefilter=1.0, threshold=None),
}


def _polygon_levelset(v, rc):
    """The rounded polygon of vertices v and corner radius rc as a function of (spacing, angle)."""
    return lambda g, t: P.convex_levelset(v @ _rot2(t).T, rc, spacing=g)


def _rot2(t):
    return np.array([[np.cos(t), -np.sin(t)], [np.sin(t), np.cos(t)]])


def _square(rc):
    h = 1.0 - rc
    return np.array([[-h, -h], [h, -h], [h, h], [-h, h]]), rc


def _hexagon(rc):
    t = 2 * np.pi * np.arange(6) / 6
    return (1.0 - rc) / np.cos(np.pi / 6) * np.column_stack([np.cos(t), np.sin(t)]), rc


def shapes_2d():
    """name -> (builder(spacing, rotation) -> LevelSet, S_true, R_true or None, n_corners_true)."""
    out = {"disc": (lambda g, t: shapes.disc(1.0, spacing=g), 1.0, 1.0, 0)}
    for name, (v, rc) in (
        ("square r0.2", _square(0.2)),
        ("square r0.4", _square(0.4)),
        ("square r0.7", _square(0.7)),
        ("hexagon r0.4", _hexagon(0.4)),
    ):
        r_cir = float(np.max(np.linalg.norm(v, axis=1))) + rc
        out[name] = (
            _polygon_levelset(v, rc),
            1.0 / r_cir,
            rc,
            len(v),
        )
    out["ellipse 0.6"] = (lambda g, t: _ellipse(1.0 / 0.6, 1.0, g, t), 0.6, None, 2)
    return out


def _ellipse(a, b, g, t):
    """Signed distance to an ellipse of semi-axes (a, b) rotated by t: the distance to a dense
    boundary sampling, signed by the implicit inside test."""
    from scipy.spatial import cKDTree

    s = np.linspace(0, 2 * np.pi, 40000, endpoint=False)
    bd = np.column_stack([a * np.cos(s), b * np.sin(s)]) @ _rot2(t).T
    half = a + 4 * g
    n = int(np.ceil(2 * half / g)) + 1
    ax = -half + g * np.arange(n)
    x = np.stack(np.meshgrid(ax, ax, indexing="ij"), axis=-1).reshape(-1, 2)
    d, _ = cKDTree(bd).query(x)
    xl = x @ _rot2(t)
    sign = np.sign((xl[:, 0] / a) ** 2 + (xl[:, 1] / b) ** 2 - 1.0)
    from rve.levelset import LevelSet

    return LevelSet((sign * d).reshape(n, n), [-half, -half], g)


def shapes_3d():
    box = np.array([[x, y, z] for x in (-1.1, 1.1) for y in (-0.8, 0.8) for z in (-0.5, 0.5)])
    return {
        "sphere": (lambda g, rot: shapes.sphere(1.0, spacing=g), 1.0, 1.0, 0),
        "ellipsoid": (lambda g, rot: shapes.ellipsoid(1.0 / 0.5, 0.7 / 0.5, 1.0, spacing=g), 0.5, None, None),
        "rounded box": (
            lambda g, rot: P.convex_levelset(box @ rot.T, 0.5, spacing=g),
            1.0 / (np.linalg.norm([1.1, 0.8, 0.5]) + 0.5),
            0.5,
            1,
        ),
    }


def scan_descriptors(ls, h, cond, seed, smoothing):
    """Descriptors of the level set ls as seen through a scan of pixel size h."""
    c = CONDITIONS[cond]
    img, _, origin = P.synthetic_scan([ls], h, blur=c["blur"], noise=c["noise"], seed=seed)
    lab = P.segment_scan(img, prefilter=c["prefilter"], threshold=c["threshold"], neck_ratio=None)
    if lab.max() > 1:  # noise specks: keep the largest component
        lab = np.where(lab == 1 + np.argmax(np.bincount(lab.ravel())[1:]), 1, 0)
    grain = P.load_labels(lab, spacing=h)[1]
    return M.describe(grain, smoothing=smoothing)


def run(dims=(2, 3), seeds=5, smoothing=M.SMOOTHING_DEFAULT):
    rows = []
    for dim in dims:
        table = shapes_2d() if dim == 2 else shapes_3d()
        resolutions = RES_2D if dim == 2 else RES_3D
        n_seeds = seeds if dim == 2 else max(2, seeds // 2)
        for name, (build, s_true, r_true, n_true) in table.items():
            r_in_true = 1.0
            ref = M.describe(
                build(r_in_true / (240 if dim == 2 else 30), np.eye(3) if dim == 3 else 0.0),
                smoothing=smoothing,
            )
            if r_true is None:
                r_true = ref.roundness
            for px in resolutions:
                h = r_in_true / px
                for cond in CONDITIONS:
                    vals = []
                    for sd in range(n_seeds):
                        rng = np.random.default_rng(1000 * sd + px)
                        rot = (
                            rng.uniform(0, 2 * np.pi)
                            if dim == 2
                            else Rotation.random(random_state=rng).as_matrix()
                        )
                        ls = build(h / 2, rot).translated(rng.uniform(0, h, dim))
                        d = scan_descriptors(ls, h, cond, sd, smoothing)
                        vals.append((d.roundness - r_true, d.sphericity - s_true, d.n_corners))
                    v = np.array(vals)
                    rows.append(
                        dict(
                            dim=dim,
                            shape=name,
                            px=px,
                            cond=cond,
                            n=len(v),
                            r_true=r_true,
                            s_true=s_true,
                            n_true=n_true,
                            r_exact=ref.roundness - r_true,
                            dR=(v[:, 0].mean(), v[:, 0].std(ddof=1)),
                            dS=(v[:, 1].mean(), v[:, 1].std(ddof=1)),
                            nc=(v[:, 2].mean(), v[:, 2].std(ddof=1)),
                        )
                    )
                    r = rows[-1]
                    print(
                        f"{dim}D {name:13s} r_in {px:4d} px {cond:6s}: "
                        f"R-R_true {r['dR'][0]:+.3f} +- {r['dR'][1]:.3f}  "
                        f"S-S_true {r['dS'][0]:+.4f} +- {r['dS'][1]:.4f}  corners {r['nc'][0]:.1f} +- "
                        f"{r['nc'][1]:.1f} (true {n_true})  [exact LS: R-R_true {r['r_exact']:+.3f}; "
                        f"{r['n']} seeds]",
                        flush=True,
                    )
    return rows


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--seeds", type=int, default=5)
    ap.add_argument("--dims", type=int, nargs="+", default=[2, 3])
    ap.add_argument("--smoothing", type=float, default=M.SMOOTHING_DEFAULT)
    a = ap.parse_args(argv)
    t0 = time.perf_counter()
    print(f"smoothing = {a.smoothing} r_in; conditions: {CONDITIONS}")
    run(tuple(a.dims), a.seeds, a.smoothing)
    print(f"{time.perf_counter() - t0:.0f} s")


if __name__ == "__main__":
    main()
