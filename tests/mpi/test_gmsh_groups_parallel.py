"""gmsh physical groups under MPI: the tags are distributed with the cells, so regions, BCs and
reactions named by group give the serial answer on any rank count.

Run: ``mpiexec -n 2 python -m pytest tests/mpi`` (also passes with 1 rank).
"""

import os
import sys
import tempfile

import numpy as np

from femdem._fenics import MPI
from femdem.scene import load_scene
from femdem.solver import FE2Solver

sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", "femdem"))
import gmsh  # noqa: E402,F401  (a dependency: a missing gmsh fails, it is not skipped)
from test_gmsh_groups import _scene, two_layer_msh  # noqa: E402

COMM = MPI.COMM_WORLD


def test_two_layer_column_by_groups_in_parallel():
    """The lid platen's reaction of the two-layer column (nu = 0): d / (h_soft / E_soft + h_stiff /
    E_stiff) exactly, whatever the partition; every cell of a region lies in its layer."""
    tmp = COMM.bcast(tempfile.mkdtemp(prefix="femdem_groups_") if COMM.rank == 0 else None, root=0)
    path = os.path.join(tmp, "two.msh")
    if COMM.rank == 0:
        two_layer_msh(path, h=0.2)
    COMM.barrier()
    sc = _scene(path, os.path.join(tmp, "out"))
    sc["bcs"][2] = {
        "type": "platen",
        "where": {"type": "group", "name": "lid"},
        "component": "y",
        "displacement": -0.01,
    }
    sc["output"]["reactions"] = ["lid", "base"]
    s = FE2Solver(load_scene(sc), COMM)
    res = s.run(progress=False)
    k = 1.0 / (0.5 / 10.0 + 0.5 / 40.0)
    np.testing.assert_allclose(res.reaction("lid", "y")[-1], -0.01 * k, rtol=1e-9)
    np.testing.assert_allclose(res.reaction("base", "y")[-1], 0.01 * k, rtol=1e-9)
    n = {r.name: COMM.allreduce(len(r.cells)) for r in s.regions}
    for r in s.regions:
        y = s.cell_centroids[r.cells, 1]
        assert (y > 0.5).all() if r.name == "up" else (y < 0.5).all()
    # the layers hold the same cells as a serial run
    serial = FE2Solver(load_scene(sc), MPI.COMM_SELF) if COMM.rank == 0 else None
    if COMM.rank == 0:
        assert n == {r.name: len(r.cells) for r in serial.regions}
