"""Geometric stochastic cloning of a synthetic grain population, thesis method vs PCA method.

The thesis' Chapter 4 clones a sample of real grains (Martian regolith simulant, 2769 parents)
from their "morphological DNA": aspect ratio, minimum principal dimension, roundness and the
radius field on a spherical mesh. We have no such scans here, so the parents are SYNTHETIC
angular fragments (:func:`rve.grains.synthetic_parents`: rounded convex hulls of random points,
a construction that shares nothing with the cloning model). The example

1. builds the parents (2D by default; ``dim=3`` in :func:`setup` for grains in 3D),
2. extracts their DNA and clones them with both methods of :mod:`rve.grains`:
   ``"thesis"`` (Sec. 4.3 as published: independent sampling of aspect ratio, minimum dimension
   and per-point radii, then Laplacian polishing to sorted roundness targets) and ``"pca"`` (joint
   sampling of whole radius fields through principal components, volume-preserving polishing),
3. prints the mutation report of Sec. 4.4 for each (relative errors of mean and standard
   deviation of aspect ratio, roundness, equivalent diameter and volume/surface ratio - the last
   one a control that the cloning does not use - C_u, C_c and Kolmogorov-Smirnov statistics),
4. under ``__main__``, writes the histogram overlays (Figs. 4.9-4.12) and a parents/clones gallery
   (Fig. 4.8) as PNGs.

What to expect: over seeds, ``benchmarks/bench_cloning_seeds.py`` measures both methods at this
example's full sizes (docs/morphology.md, "Chapter 4", signed errors, mean +- std): in 2D (5
seeds) the thesis method drifts where its genes are correlated in the parents - a large minimum
dimension drawn with a small aspect ratio gives an oversized grain, so the diameter and
volume/surface spreads come out far too wide (+41.8 +- 6.7 % and +27.0 +- 2.4 %; the thesis, in
3D, reports 19.45 % and 36.57 %) - and its one-sided polishing overshoots the roundness
(+10.8 +- 0.8 % on the mean); the PCA method (model v1) keeps every mean within 1.5 % except the
sphericity (+3.1 +- 0.9 %) and every spread within 3.5 %. In 3D (3 seeds) PCA model v3 imposes the
diameter and the proportions on each clone (errors near zero by construction), misses the
roundness mean by +9.8 +- 1.2 % (its embryos are rounder than their targets at the corner
smoothing of images), and is off by -3.2 +- 0.7 % on volume/surface, which it does not use; the
thesis method is off by +17.7 +- 3.3 % on the diameter mean and +93 +- 16 % on its spread.

**The documented number**: ``aspect_ratio_mean_error_pca``, the relative error of the mean
aspect ratio of the PCA clones with respect to the parents. Over 5 seeds at the full size (2D,
300 parents, 1000 clones): 1.31 +- 0.80 % (signed -1.31; thesis method +0.85 +- 0.86 %). Smoke
size (``FEMDEM_SMOKE=1``: 40 parents, 40 clones, seed 0): 4.86 %; ``tests/examples/test_cloning_synthetic.py``
bounds it by the measured scatter over the parents' seeds at the smoke size (mean +- 3.5 sd of
seeds 0-7, ``python tools/seed_scatter.py --examples cloning_synthetic --json
tests/examples/seed_scatter.json``; docs/testing.md).

Run it: ``python examples/cloning_synthetic.py`` (about four minutes on one core; PNGs under
``results/cloning_synthetic``), or ``FEMDEM_SMOKE=1 python examples/cloning_synthetic.py``.
"""

from __future__ import annotations

import os
import time


def setup(smoke: bool | None = None, dim: int = 2, seed: int = 0, out_dir: str | None = None) -> dict:
    """Parents and settings. Full size: 300 parents / 1000 clones (2D), 120 / 240 (3D)."""
    from rve.grains import CloningKnobs, synthetic_parents
    from rve.util.smoke import smoke_requested

    small = smoke_requested(smoke)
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
    from rve.grains import clone, extract_dna, mutation_report

    cfg = setup() if config is None else config
    out = {"config": cfg}
    for method in ("thesis", "pca"):
        t0 = time.perf_counter()
        dna = extract_dna(cfg["parents"], mesh=cfg["knobs"].mesh_for(cfg["dim"], method))
        clones = clone(
            dna, cfg["n_clones"], method=method, knobs=cfg["knobs"], seed=cfg["seed"] + 1, progress=progress
        )
        out[method] = {
            "dna": dna,
            "clones": clones,
            "report": mutation_report(dna, clones),
            "seconds": time.perf_counter() - t0,
        }
    out["aspect_ratio_mean_error_pca"] = out["pca"]["report"].rows["aspect_ratio"]["mean_error"]
    out["aspect_ratio_mean_error_thesis"] = out["thesis"]["report"].rows["aspect_ratio"]["mean_error"]
    out["number"] = out["aspect_ratio_mean_error_pca"]
    return out


if __name__ == "__main__":
    from rve.grains import plot_gallery, plot_histograms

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
