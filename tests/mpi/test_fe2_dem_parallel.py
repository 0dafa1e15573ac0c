"""The FE² demo scene with DEM RVEs: the reaction curve does not depend on the rank count.

Run under ``mpiexec -n 2`` (also passes with 1 rank). The serial reference runs on COMM_SELF.
"""

import os
import shutil
import sys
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


def _dem_model(n_points, comm, monkeypatch, calls, fail=False):
    from femdem.materials.base import PointContext
    from femdem.materials.dem import DEMModel

    orig = DEMModel._consolidated

    def counted(self, seed):
        calls.append(seed)
        if fail:
            raise ValueError("consolidation failed on purpose")
        return orig(self, seed)

    monkeypatch.setattr(DEMModel, "_consolidated", counted)
    p = {q.name: q.default for q in DEMModel.PARAMS}
    p.update(n_grains=16, d_min=0.8e-3, d_max=1.2e-3, kn=1e6, kt=1e6, pressure=1e4, seed=3)
    ctx = PointContext("all", np.zeros((n_points, 3)), np.ones(n_points), np.arange(n_points), comm, 1)
    return DEMModel(2, n_points, ctx, **p)


def test_the_shared_packing_is_consolidated_once_and_is_the_serial_one(monkeypatch):
    """variation = "none": one consolidation over all ranks (rank 0's, broadcast), also when a
    rank has no point of the region, and every rank's cells are the serial packing bit for bit."""
    calls = []
    n = 2 if COMM.rank == 0 else (0 if COMM.size > 2 and COMM.rank == 2 else 1)
    m = _dem_model(n, COMM, monkeypatch, calls)
    assert COMM.allreduce(len(calls)) == 1
    assert len(calls) == (1 if COMM.rank == 0 else 0) or COMM.size == 1
    ref = _dem_model(1, None, monkeypatch, []).cells[0].state_arrays() if COMM.rank == 0 else None
    ref = COMM.bcast(ref)
    from numba.core.dispatcher import Dispatcher

    for c in m.cells:
        # the received cell's compiled kernels are this process's own (none rebuilt, so none
        # compiled again)
        kernels = [v for v in vars(c.sim).values() if isinstance(v, Dispatcher)]
        assert kernels
        for k in kernels:
            assert getattr(sys.modules[k.py_func.__module__], k.py_func.__name__) is k
        got = c.state_arrays()
        assert got.keys() == ref.keys()
        for k in ref:
            np.testing.assert_array_equal(got[k], ref[k], err_msg=k)


def test_a_failed_shared_consolidation_is_raised_on_every_rank(monkeypatch):
    with pytest.raises(ValueError, match="on purpose"):
        _dem_model(1, COMM, monkeypatch, [], fail=True)
