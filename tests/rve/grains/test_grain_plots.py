"""The cloning's figures (rve.grains.plots) are written."""

from __future__ import annotations

import os

from rve import grains as G


def test_plots_write_png(tmp_path, parents2d, clones2d, parents3d):
    p1 = G.plot_histograms(parents2d, clones2d["pca"], tmp_path / "h.png")
    p2 = G.plot_gallery(parents2d, clones2d["pca"], tmp_path / "g.png", n=3)
    p3 = G.plot_gallery(parents3d[:2], parents3d[2:4], tmp_path / "g3.png", n=2)
    for p in (p1, p2, p3):
        assert os.path.getsize(p) > 1000
        assert open(p, "rb").read(8) == b"\x89PNG\r\n\x1a\n"
