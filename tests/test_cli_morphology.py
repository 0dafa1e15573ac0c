"""`femdem morphology --smoothing`: the corner-smoothing knob of rve.morphology on the CLI."""

from __future__ import annotations

import numpy as np


def test_morphology_smoothing_knob(tmp_path, capsys):
    """--smoothing reaches rve.morphology: a rasterized disc of radius 80 px has no corner at the
    default and dozens at the old one-cell smoothing; a negative value is one plain message."""
    from femdem.cli import main

    yy, xx = np.mgrid[0:170, 0:170]
    np.save(tmp_path / "disc.npy", ((yy - 84.6) ** 2 + (xx - 85.3) ** 2 <= 80**2).astype(np.int32))
    csv = tmp_path / "m.csv"
    assert main(["morphology", str(tmp_path / "disc.npy"), "--csv", str(csv)]) == 0
    row = csv.read_text().splitlines()[1].split(",")
    assert float(row[4]) == 1.0 and float(row[6]) == 0  # roundness, n_corners
    assert main(["morphology", str(tmp_path / "disc.npy"), "--csv", str(csv), "--smoothing", "0"]) == 0
    assert float(csv.read_text().splitlines()[1].split(",")[6]) > 10
    capsys.readouterr()
    assert main(["morphology", str(tmp_path / "disc.npy"), "--smoothing", "-1"]) == 2
    err = capsys.readouterr().err
    assert "smoothing" in err and "Traceback" not in err
