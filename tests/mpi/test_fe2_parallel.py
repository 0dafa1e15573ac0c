"""FE² under MPI: results independent of the rank count; parallel outputs and restart.

Run: ``mpiexec -n 2 python -m pytest tests/mpi`` (every test also passes with 1 rank). The serial
reference is computed inside the test on MPI.COMM_SELF.
"""

import json
import os
import shutil
import tempfile

import numpy as np
import pytest

from femdem import materials
from femdem._fenics import MPI
from femdem.materials import LinearElastic, Param
from femdem.scene import load_scene
from femdem.solver import FE2Solver, run_scene

COMM = MPI.COMM_WORLD


class _Cubic(LinearElastic):
    """s = D e + c e^3 (componentwise), consistent tangent (a test material)."""

    PARAMS = LinearElastic.PARAMS[:2] + (Param("c", "float", default=0.0),)

    def __init__(self, dim, n_points, E, nu, c=0.0, context=None):
        super().__init__(dim, n_points, E, nu, context=context)
        self.c = c

    def update(self, de):
        eps = self.strain + de
        self._trial = eps
        t = np.broadcast_to(self.D, (self.n_points, self.nv, self.nv)).copy()
        i = np.arange(self.nv)
        t[:, i, i] += 3 * self.c * eps**2
        return eps @ self.D.T + self.c * eps**3, t


materials.register("cubic_mpi_test", _Cubic, overwrite=True)


@pytest.fixture
def shared_dir():
    d = COMM.bcast(tempfile.mkdtemp(prefix="femdem_fe2_mpi_") if COMM.rank == 0 else None)
    yield d
    COMM.barrier()
    if COMM.rank == 0:
        shutil.rmtree(d, ignore_errors=True)


def _scene(out, dim=2, fields=False, every=0):
    if dim == 2:
        mesh = {
            "kind": "rectangle",
            "min": [0, 0],
            "max": [1, 2],
            "cells": [4, 8],
            "cell_type": "quadrilateral",
        }
        band = {"type": "band", "point": [0.5, 1.0], "normal": [1.0, 1.0], "width": 0.5}
        lateral = ["left", "right"]
    else:
        mesh = {"kind": "box", "min": [0, 0, 0], "max": [1, 2, 1], "cells": [2, 4, 2]}
        band = {"type": "band", "point": [0.5, 1.0, 0.5], "normal": [1.0, 1.0, 0.0], "width": 0.5}
        lateral = ["left", "right", "back", "front"]
    return {
        "scene": {"name": "mpi_case"},
        "mesh": mesh,
        "materials": {
            "weak": {"model": "cubic_mpi_test", "E": 1.0, "nu": 0.3, "c": -30.0},
            "strong": {"model": "linear_elastic", "E": 2.0, "nu": 0.25},
        },
        "regions": [
            {"name": "band", "material": "weak", "where": band},
            {"name": "rest", "material": "strong"},
        ],
        "bcs": [
            {"type": "platen", "side": "bottom", "displacement": 0.0, "rough": True},
            {"type": "platen", "side": "top", "displacement": -0.08, "rough": True},
        ]
        + [{"type": "pressure", "side": s, "value": 0.01, "schedule": "constant"} for s in lateral],
        "load": {"steps": 4},
        "solver": {"rtol": 1e-12},
        "output": {
            "dir": out,
            "fields": fields,
            "csv": fields,
            "plot": fields,
            "reactions": ["top", "bottom"],
        },
        "checkpoint": {"every": every},
    }


def _curve(res):
    keys = [k for k in res.columns if k.startswith(("u_", "F_"))]
    return np.array([[h[k] for k in keys] for h in res.history])


@pytest.mark.parametrize("dim", [2, 3])
def test_reaction_curve_independent_of_rank_count(dim, shared_dir):
    par = run_scene(_scene(os.path.join(shared_dir, "par"), dim), progress=False, comm=COMM)
    ser = run_scene(
        _scene(os.path.join(shared_dir, f"ser{COMM.rank}"), dim), progress=False, comm=MPI.COMM_SELF
    )
    a, b = _curve(par), _curve(ser)
    scale = np.abs(b).max()
    np.testing.assert_allclose(a, b, rtol=0, atol=1e-10 * scale)
    assert [h["iterations"] for h in par.history] == [h["iterations"] for h in ser.history]
    # every rank got the same history
    gathered = COMM.allgather(a)
    for g in gathered:
        np.testing.assert_array_equal(g, a)


def test_owned_points_partition_the_mesh(shared_dir):
    s = FE2Solver(load_scene(_scene(shared_dir)), COMM)
    n_local = sum(r.n_points for r in s.regions)
    assert n_local == s.n_cells * s.nqp
    total = COMM.allreduce(n_local)
    assert total == 4 * 8 * s.nqp
    # global point ids are unique across ranks (rank-count independent seeding)
    s_ids = []
    for r in s.regions:
        ctx_ids = (
            np.asarray(s.msh.topology.original_cell_index[: s.n_cells])[r.cells][:, None] * s.nqp
            + np.arange(s.nqp)
        ).ravel()
        s_ids.append(ctx_ids)
    allids = np.concatenate(COMM.allgather(np.concatenate(s_ids)))
    assert np.unique(allids).size == allids.size == total


def test_parallel_outputs_and_restart(shared_dir):
    out = os.path.join(shared_dir, "run")
    full = run_scene(_scene(out, fields=True, every=2), progress=False, comm=COMM)
    assert os.path.exists(os.path.join(out, "fields.xdmf"))
    assert os.path.exists(os.path.join(out, "reactions.csv"))
    assert os.path.exists(os.path.join(out, "reactions.png"))
    ck = os.path.join(out, "checkpoints")
    latest = json.loads(open(os.path.join(ck, "latest.json")).read())
    assert latest["size"] == COMM.size and latest["tag"] == "step0000004"
    files = sorted(f for f in os.listdir(ck) if f.endswith(".npz"))
    assert len(files) == 2 * COMM.size  # keep = 2 checkpoints (steps 2 and 4), one per rank
    # point latest.json back at the step-2 checkpoint and continue from there: steps 3 and 4
    # are recomputed and must reproduce the uninterrupted run
    COMM.barrier()
    if COMM.rank == 0:
        with open(os.path.join(ck, "latest.json"), "w") as f:
            json.dump({"tag": "step0000002", "size": COMM.size, "tags": ["step0000002"]}, f)
    COMM.barrier()
    again = run_scene(_scene(out, fields=True, every=2), restart=True, progress=False, comm=COMM)
    assert [h["step"] for h in again.history] == [0, 1, 2, 3, 4]
    np.testing.assert_array_equal(_curve(again), _curve(full))
    # one time series across the restart: steps 0-2 of the first run, 3-4 of the restarted one
    from femdem.io.fieldindex import read_index

    steps = read_index(out)
    assert [s["step"] for s in steps] == [0, 1, 2, 3, 4]
    assert [s["mesh"] for s in steps] == ["s001_mesh.xdmf"] * 3 + ["s002_mesh.xdmf"] * 2
    # imbalance is reported and sane
    assert all(h["imbalance"] >= 1.0 for h in full.history[1:])
