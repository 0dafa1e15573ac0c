"""Geometric stochastic cloning of a synthetic grain population, thesis method vs PCA method.

The thesis' Chapter 4 clones a sample of real grains (Martian regolith simulant, 2769 parents)
from their "morphological DNA": aspect ratio, minimum principal dimension, roundness and the
radius field on a spherical mesh. We have no such scans here, so the parents are SYNTHETIC
angular fragments (:func:`rve.parents.synthetic_parents`: rounded convex hulls of random points,
a construction that shares nothing with the cloning model). The example

1. builds the parents (2D by default; ``dim=3`` in :func:`setup` for grains in 3D),
2. extracts their DNA and clones them with both methods of :mod:`rve.cloning`:
   ``"thesis"`` (Sec. 4.3 as published: independent sampling of aspect ratio, minimum dimension
   and per-point radii, then Laplacian polishing to sorted roundness targets) and ``"pca"`` (joint
   sampling of whole radius fields through principal components, volume-preserving polishing),
3. prints the mutation report of Sec. 4.4 for each (relative errors of mean and standard
   deviation of aspect ratio, roundness, equivalent diameter and volume/surface ratio - the last
   one a control that the cloning does not use - C_u, C_c and Kolmogorov-Smirnov statistics),
4. under ``__main__``, writes the histogram overlays (Figs. 4.9-4.12) and a parents/clones gallery
   (Fig. 4.8) as PNGs.

What to expect (2D, full size, measured): the thesis method drifts where its genes are
correlated in the parents - a large minimum dimension drawn with a small aspect ratio gives an
oversized grain, so the diameter and volume/surface spreads come out far too wide (+35.5 % and
+26.5 %; the thesis reports 19.45 % and 36.57 %) - and its one-sided polishing overshoots the
roundness (+11.3 % on the mean). The PCA method keeps the joint statistics: every mean within 2 %
(aspect ratio 1.50 %, roundness 0.05 %, diameter 1.15 %, volume/surface 1.96 %) and every
standard deviation within 4 % (3.74, 1.18, 0.71, 0.78 %); C_u 1.6 %, C_c 0.6 %.
In 3D (``setup(dim=3)``: 120 parents, 240 clones, seed 0) the PCA method uses model "v3" (the
diameter and the principal proportions sampled jointly with the PCA scores, then matched; see
:mod:`rve.cloning`) and meets the goals on every quantity it clones: mean / spread errors aspect
ratio 0.28 / 0.19 %, roundness 0.00 / 0.33 %, diameter 0.02 / 0.70 %; C_u 1.2 %, C_c 3.9 %. The
volume/surface control, which the cloning does not use, is 0.15 / 5.2 %. The thesis method is far
off on size and volume/surface (diameter mean 29 %, spread 112 %, measured earlier). Before v3,
model v2 gave aspect ratio 3.3 / 7.7 % and diameter 0.28 / 6.3 % (v1: aspect ratio -8.6 %).

**The documented number**: ``aspect_ratio_mean_error_pca``, the relative error of the mean
aspect ratio of the PCA clones with respect to the parents. Full size (2D, 300 parents, 1000
clones, seed 0): 1.50 % (thesis method: 0.32 %). Smoke size (``FEMDEM_SMOKE=1``: 40 parents,
40 clones): 4.84 %; ``tests/rve/test_cloning.py`` asserts it is below 8 % at the smoke size.

Run it: ``python examples/cloning_synthetic.py`` (about four minutes on one core; PNGs under
``results/cloning_synthetic``), or ``FEMDEM_SMOKE=1 python examples/cloning_synthetic.py``.
"""

from __future__ import annotations

import os
import time


def _smoke(smoke) -> bool:
    if smoke is None:
        smoke = os.environ.get("FEMDEM_SMOKE", "0") not in ("", "0")
    return bool(smoke)


def setup(smoke: bool | None = None, dim: int = 2, seed: int = 0, out_dir: str | None = None) -> dict:
    """Parents and settings. Full size: 300 parents / 1000 clones (2D), 120 / 240 (3D)."""
    from rve.cloning import CloningKnobs
    from rve.parents import synthetic_parents

    small = _smoke(smoke)
    if dim == 2:
        n_parents, n_clones, cells = (40, 40, 20) if small else (300, 1000, 24)
    else:
        n_parents, n_clones, cells = (12, 6, 12) if small else (120, 240, 16)
    parents = synthetic_parents(
        n_parents, dim=dim, seed=seed, cells_across=cells, size=1.0, size_cv=0.25, rounding=(0.2, 0.8)
    )
    return {
        "dim": dim,
        "parents": parents,
        "n_clones": n_clones,
        "knobs": CloningKnobs(cells_across=cells),
        "seed": seed,
        "out_dir": out_dir or ("results/cloning_synthetic" + ("_smoke" if small else "")),
    }


def run(config: dict | None = None, progress: bool = False) -> dict:
    """Clone with both methods; return the clone sets, reports and the documented number."""
    from rve.cloning import clone, extract_dna, mutation_report

    cfg = setup() if config is None else config
    out = {"config": cfg}
    for method in ("thesis", "pca"):
        t0 = time.perf_counter()
        dna = extract_dna(cfg["parents"], mesh=cfg["knobs"].mesh_for(cfg["dim"], method))
        clones = clone(dna, cfg["n_clones"], method=method, knobs=cfg["knobs"], seed=cfg["seed"] + 1, progress=progress)
        out[method] = {
            "dna": dna,
            "clones": clones,
            "report": mutation_report(dna, clones),
            "seconds": time.perf_counter() - t0,
        }
    out["aspect_ratio_mean_error_pca"] = out["pca"]["report"].rows["aspect_ratio"]["mean_error"]
    out["aspect_ratio_mean_error_thesis"] = out["thesis"]["report"].rows["aspect_ratio"]["mean_error"]
    return out


if __name__ == "__main__":
    from rve.cloning import plot_gallery, plot_histograms

    res = run(progress=False)
    cfg = res["config"]
    for method in ("thesis", "pca"):
        r = res[method]
        print(f"\n== method {method!r} ({r['seconds']:.0f} s, mesh {r['dna'].mesh.name}) ==")
        print(r["report"].table())
        plot_histograms(r["dna"], r["clones"], os.path.join(cfg["out_dir"], f"histograms_{method}.png"))
        plot_gallery(cfg["parents"], r["clones"], os.path.join(cfg["out_dir"], f"gallery_{method}.png"))
    print(f"\naspect_ratio_mean_error_pca = {100 * res['aspect_ratio_mean_error_pca']:.2f} %")
    print(f"PNGs in {cfg['out_dir']}")
