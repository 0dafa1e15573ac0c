"""The nonlocal average of the strain increment does not depend on the rank count: the averaged
strain increments of an FE2Problem on MPI.COMM_WORLD equal those on MPI.COMM_SELF point by point
(matched by global point id), and so does the bare operator on an interleaved partition (run under
``mpiexec -n 2``; also passes with 1 rank)."""

import numpy as np

from femdem._fenics import MPI
from femdem.fe.nonlocal_average import NonlocalAverage
from femdem.fe.problem import FE2Problem
from femdem.scene import load_scene

COMM = MPI.COMM_WORLD


def _scene(length):
    return load_scene(
        {
            "scene": {"name": "nl_mpi"},
            "mesh": {
                "kind": "rectangle",
                "min": [0, 0],
                "max": [1, 2],
                "cells": [6, 12],
                "cell_type": "quadrilateral",
            },
            "materials": {"m": {"model": "linear_elastic", "E": 1.0, "nu": 0.3}},
            "regions": [{"name": "all", "material": "m"}],
            "bcs": [{"type": "platen", "side": "bottom", "displacement": 0.0}],
            "solver": {"nonlocal_length": length},
            "output": {"fields": False, "plot": False, "csv": False},
        }
    )


def _increments(comm, length):
    pb = FE2Problem(_scene(length), comm)
    # a displacement with a strain that varies sharply: u = (0.01 sin(3 x y), 0.02 x^2 - y^3 / 100)
    x = pb.V.tabulate_dof_coordinates()
    u = pb.u.x.array.reshape(-1, 2)
    u[:, 0] = 0.01 * np.sin(3 * x[:, 0] * x[:, 1])
    u[:, 1] = 0.02 * x[:, 0] ** 2 - x[:, 1] ** 3 / 100
    d = pb.strain_increments()
    orig = np.asarray(pb.msh.topology.original_cell_index[: pb.n_cells], dtype=np.int64)
    gid = (orig[:, None] * pb.nqp + np.arange(pb.nqp)[None, :]).ravel()
    return gid, d, pb


def test_problem_average_is_rank_independent():
    gp, dp, pb = _increments(COMM, 0.3)
    gs, ds, _ = _increments(MPI.COMM_SELF, 0.3)
    assert pb.nonlocal_avg.n_total == 6 * 12 * pb.nqp
    ref = ds[np.argsort(gs)][gp]  # the serial value at each of this rank's points
    np.testing.assert_allclose(dp, ref, rtol=0, atol=1e-15 * np.abs(ds).max())
    # the average changed the field (the knob is on), and its off state is the local increment
    _, d0, _ = _increments(COMM, 0.0)
    assert np.abs(dp - d0).max() > 1e-3 * np.abs(d0).max()


def test_operator_is_rank_independent_on_an_interleaved_partition():
    rng = np.random.default_rng(5)
    x = rng.uniform(0, 1, size=(300, 2))
    w = rng.uniform(0.5, 1.5, size=300) / 300
    f = rng.normal(size=(300, 3))
    ids = rng.permutation(300) + 1000
    ser = NonlocalAverage(x, w, ids, 0.1).apply(f)
    mine = np.arange(300) % COMM.size == COMM.rank
    par = NonlocalAverage(x[mine], w[mine], ids[mine], 0.1, COMM).apply(f[mine])
    np.testing.assert_array_equal(par, ser[mine])
