"""From a CT scan to clones: the image pipeline a user runs, on a synthetic scan of known grains.

The thesis' input is segmented micro-CT (Chapter 4: 2769 scanned grains). A user's grains
arrive as a grey-level image, not as level sets, so this example runs the whole pipeline on a
SYNTHETIC scan, where the true grains are known and every step can be checked:

1. **Grains.** Synthetic angular grains (:func:`rve.grains.synthetic_parents`: rounded convex
   hulls of random points, randomly rotated; exact signed distances), 2D by default
   (``setup(dim=3)`` for a volume).
2. **Touching.** :func:`rve.grains.touching_cluster` moves them into one cluster in which each
   grain touches a neighbour, with a void of ``gap`` between them that the scanner's blur closes:
   in the image they touch, as grains in a scanned sample do.
3. **Scan.** :func:`rve.grains.synthetic_scan` renders the grey-level image a scanner would
   record: the partial-volume fraction of each pixel, a Gaussian point-spread function of
   ``blur`` pixels, Gaussian noise of ``noise`` of the grain/void contrast. ``pixels_per_size``
   pixels across the grains' mean largest extent set the resolution.
4. **Segmentation.** :func:`rve.grains.segment_scan`: a Gaussian prefilter, Otsu's threshold,
   the distance transform of the solid, one marker per regional maximum not joined to a higher
   one over a saddle above ``neck_ratio`` of its height, a watershed from those markers
   (scikit-image): touching grains are split along their necks into labels.
5. **Level sets.** :func:`rve.grains.load_labels`: one signed-distance level set per label.
6. **Descriptors.** :func:`rve.grains.describe` with its default smoothing (0.15 of each
   grain's inscribed radius: the scale at which pixel and segmentation noise stop looking like
   corners; docs/morphology.md).
7. **Clones.** :func:`rve.grains.clone` (method "pca") from the recovered grains, and the
   mutation report of the clones against the recovered grains.

Each recovered grain is matched to the true grain whose interior holds its centroid, and its
descriptors are compared with those of the true grain's exact level set (same definitions).

**The documented numbers** (printed by ``python examples/image_pipeline.py``): the number of
grains recovered against the number scanned, and the mean absolute errors of the equivalent
diameter (relative), sphericity, aspect ratio and roundness of the recovered grains against
the true ones, each with its spread over the grains. ``tests/examples/test_image_pipeline.py`` runs
the smoke size (``FEMDEM_SMOKE=1``: 8 grains in 2D, about 10 s) and asserts the count and the
descriptors within tolerances derived from the pixel size (see there); docs/morphology.md
gives the full-size numbers over several seeds (``benchmarks/bench_image_pipeline.py``).

Run it: ``python examples/image_pipeline.py`` (full size: 40 grains, 2D) or
``FEMDEM_SMOKE=1 python examples/image_pipeline.py``.
"""

from __future__ import annotations

import os
import sys
import time

import numpy as np

try:
    import rve  # noqa: F401
except ImportError:  # a checkout without `pip install -e .`
    sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))


#: grains recovered from the smoke-size scan (all 8 of them)
SMOKE_RANGE = (8, 8)


def setup(smoke: bool | None = None, dim: int = 2, seed: int = 0) -> dict:
    """The settings. Full size: 40 grains (2D) / 16 (3D); smoke: 8 / 6."""
    from rve.util.smoke import smoke_requested

    small = smoke_requested(smoke)
    n = (8 if small else 40) if dim == 2 else (6 if small else 16)
    return {
        "dim": dim,
        "seed": seed,
        "n_grains": n,
        "grains": dict(
            size=1.0,
            size_cv=0.15,
            rounding=(0.3, 0.8),
            elongation=(0.55, 1.0),
            cells_across=60 if dim == 2 else 24,
        ),
        "gap": 0.005,  # in units of the mean grain size: about 1/3 pixel, closed by the blur
        "pixels_per_size": 70 if dim == 2 else 32,
        "blur": 1.0,
        "noise": 0.15,
        "segment": dict(prefilter=1.0, neck_ratio=0.85),
        "n_clones": 2 * n,
    }


def _match(recovered, truth_labels, origin, h):
    """For each recovered grain, the index of the true grain whose interior holds its centroid
    (-1: none)."""
    from rve.grains import centroid

    out = []
    for ls in recovered:
        idx = np.round((centroid(ls) - origin) / h).astype(int)
        if np.any(idx < 0) or np.any(idx >= truth_labels.shape):
            out.append(-1)
        else:
            out.append(int(truth_labels[tuple(idx)]) - 1)
    return out


def run(config: dict | None = None) -> dict:
    """Scan, segment, describe and clone; return the comparison with the true grains."""
    from rve import grains as G

    cfg = setup() if config is None else config
    t0 = time.perf_counter()
    truth = G.synthetic_parents(cfg["n_grains"], dim=cfg["dim"], seed=cfg["seed"], **cfg["grains"])
    cluster = G.touching_cluster(truth, gap=cfg["gap"] * cfg["grains"]["size"], seed=cfg["seed"] + 1)
    h = cfg["grains"]["size"] / cfg["pixels_per_size"]
    image, truth_labels, origin = G.synthetic_scan(
        cluster, h, blur=cfg["blur"], noise=cfg["noise"], seed=cfg["seed"] + 2
    )
    labels = G.segment_scan(image, **cfg["segment"])
    recovered = list(G.load_labels(labels, spacing=h).values())
    # the labels' grids sit at pixel index * h: put them in the scan's frame
    recovered = [ls.translated(origin) for ls in recovered]
    t_seg = time.perf_counter() - t0
    ref = G.describe_many(cluster)
    got = G.describe_many(recovered)
    match = _match(recovered, truth_labels, origin, h)
    pairs = [(g, ref[m]) for g, m in zip(got, match) if m >= 0]
    err = {
        "equivalent_diameter": np.array(
            [abs(g.equivalent_diameter / r.equivalent_diameter - 1) for g, r in pairs]
        ),
        "sphericity": np.array([abs(g.sphericity - r.sphericity) for g, r in pairs]),
        "aspect_ratio": np.array([abs(g.aspect_ratio - r.aspect_ratio) for g, r in pairs]),
        "roundness": np.array([abs(g.roundness - r.roundness) for g, r in pairs]),
    }
    mean_rin_px = float(np.mean([g.inscribed_radius for g in got])) / h
    clones = G.clone(recovered, cfg["n_clones"], method="pca", seed=cfg["seed"] + 3)
    return {
        "config": cfg,
        "image": image,
        "labels": labels,
        "pixel": h,
        "n_scanned": len(truth),
        "n_recovered": len(recovered),
        "number": len(recovered),
        "matched": match,
        "pairs": pairs,
        "errors": err,
        "mean_roundness": (
            float(np.mean([r.roundness for _, r in pairs])),
            float(np.mean([g.roundness for g, _ in pairs])),
        ),
        "mean_r_in_px": mean_rin_px,
        "clones": clones,
        "report": G.mutation_report(got, clones),
        "seconds": time.perf_counter() - t0,
        "seconds_segmentation": t_seg,
    }


def summary(res: dict) -> str:
    cfg = res["config"]
    lines = [
        f"{cfg['dim']}D scan {res['image'].shape}, pixel {res['pixel']:.4g} "
        f"(mean inscribed radius {res['mean_r_in_px']:.1f} px), blur {cfg['blur']} px, noise {cfg['noise']}",
        f"grains: {res['n_recovered']} recovered of {res['n_scanned']} scanned; "
        f"{len(set(m for m in res['matched'] if m >= 0))} distinct true grains matched",
    ]
    for k, v in res["errors"].items():
        unit = " (relative)" if k == "equivalent_diameter" else ""
        lines.append(
            f"  |error| {k:20s}{unit}: mean {v.mean():.4f}, std {v.std(ddof=1):.4f}, max {v.max():.4f} "
            f"over {len(v)} grains"
        )
    true_r, got_r = res["mean_roundness"]
    lines.append(f"  mean roundness: true {true_r:.3f}, recovered {got_r:.3f}")
    lines.append(res["report"].table())
    lines.append(f"{res['seconds']:.0f} s ({res['seconds_segmentation']:.1f} s to build, scan and segment)")
    return "\n".join(lines)


if __name__ == "__main__":
    print(summary(run()))
