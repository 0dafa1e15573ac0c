"""Labelled images and volumes -> level sets (rve.grains.labels)."""

from __future__ import annotations

import numpy as np
import pytest

from rve import grains as G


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
    out = G.load_labels(path, spacing=g, smooth=1.0)
    assert sorted(out) == [3, 7]
    disc, square = out[3], out[7]
    assert G.volume(disc) == pytest.approx(np.sum(img == 3) * g * g, rel=0.04)
    assert G.volume(square) == pytest.approx(np.sum(img == 7) * g * g, rel=0.04)
    # image coordinates kept: voxel (i, j) at spacing * (i, j)
    np.testing.assert_allclose(G.centroid(disc), [2.0, 2.0], atol=0.05)
    np.testing.assert_allclose(G.centroid(square), [5.95, 4.05], atol=0.05)
    assert G.sphericity(disc) > 0.9


def test_load_labels_3d_volume():
    vol = np.zeros((30, 30, 30), dtype=np.uint8)
    zz, yy, xx = np.mgrid[:30, :30, :30]
    vol[(zz - 15) ** 2 + (yy - 15) ** 2 + (xx - 15) ** 2 <= 9**2] = 1
    out = G.load_labels(vol, spacing=1.0)
    assert list(out) == [1]
    d = G.describe(out[1])
    assert d.sphericity > 0.9
    assert d.volume == pytest.approx(np.sum(vol) * 1.0, rel=0.04)


def test_load_labels_bad_inputs(tmp_path):
    with pytest.raises(ValueError, match="path"):
        G.load_labels(tmp_path / "nothing.npy")
    bad = tmp_path / "labels.png"
    bad.write_bytes(b"x")
    with pytest.raises(ValueError, match="extension"):
        G.load_labels(bad)
    with pytest.raises(ValueError, match="labels"):
        G.load_labels(_label_image(), labels=[99])
    with pytest.raises(ValueError, match="dtype"):
        G.load_labels(np.full((4, 4), 0.5))
    with pytest.raises(ValueError, match="mask"):
        G.mask_to_levelset(np.zeros((5, 5), dtype=bool))
