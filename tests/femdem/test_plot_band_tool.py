"""tools/plot_band.py reads what ``femdem run`` writes (fields/index.json and one HDF5 file per
step): the largest cell shear strain it prints for the last step is the solver's own, computed
in memory from the cell strains (femdem.io.localization.shear_strain)."""

import os
import re
import subprocess
import sys

import numpy as np
from test_fe2_restart_outputs import _scene

from femdem.io.localization import shear_strain
from femdem.scene import load_scene
from femdem.solver import FE2Solver

TOOL = os.path.join(os.path.dirname(__file__), "..", "..", "tools", "plot_band.py")


def test_plot_band_reads_the_last_step(tmp_path):
    sc = _scene(tmp_path / "run", model="linear_elastic")
    solver = FE2Solver(load_scene(sc))
    solver.run(progress=False)
    _, strain, _ = solver.problem.cell_fields()
    expected = float(shear_strain(strain).max())
    out = subprocess.run(
        [sys.executable, TOOL, str(tmp_path / "run"), "--out", str(tmp_path / "band.png"), "--height", "2"],
        capture_output=True,
        text=True,
        check=True,
    ).stdout
    last = [line for line in out.splitlines() if line.startswith("load factor 1.0000")]
    assert last, out
    got = float(re.search(r"max shear strain ([0-9.eE+-]+)", last[0]).group(1))
    assert np.isclose(got, expected, rtol=1e-3)  # printed to 4 significant digits
    assert os.path.getsize(tmp_path / "band.png") > 0
