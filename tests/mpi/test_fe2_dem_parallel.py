"""The FE² demo scene with DEM RVEs: the reaction curve does not depend on the rank count.

Run under ``mpiexec -n 2`` (also passes with 1 rank). The serial reference runs on COMM_SELF.
"""

import os
import shutil
import tempfile

import numpy as np
import pytest

from femdem._fenics import MPI
from femdem.solver import run_scene

from example_runs import load_example

fe2_demo = load_example("fe2_demo")

COMM = MPI.COMM_WORLD


@pytest.fixture
def shared_dir():
    d = COMM.bcast(tempfile.mkdtemp(prefix="femdem_dem_mpi_") if COMM.rank == 0 else None)
    yield d
    COMM.barrier()
    if COMM.rank == 0:
        shutil.rmtree(d, ignore_errors=True)


def test_dem_reactions_independent_of_rank_count(shared_dir):
    scene = fe2_demo.setup(smoke=True, out_dir=os.path.join(shared_dir, "par"))
    scene["mesh"]["cells"] = [2, 2]
    scene["output"]["plot"] = False
    par = run_scene(scene, progress=False)
    F_par = par.reaction("top", "y")
    if COMM.rank == 0:
        ser_scene = fe2_demo.setup(smoke=True, out_dir=os.path.join(shared_dir, "ser"))
        ser_scene["mesh"]["cells"] = [2, 2]
        ser_scene["output"]["plot"] = False
        ser = run_scene(ser_scene, progress=False, comm=MPI.COMM_SELF)
        F_ser = ser.reaction("top", "y")
        ok = bool(np.allclose(F_par, F_ser, rtol=1e-9, atol=1e-9 * np.abs(F_ser).max()))
    else:
        ok = None
    ok = COMM.bcast(ok)
    assert ok
    assert np.abs(F_par[-1]) > 0
