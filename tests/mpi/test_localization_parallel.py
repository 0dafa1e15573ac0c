"""femdem.localization gathers every rank's cells: the band and the index do not depend on the
rank count (run under ``mpiexec -n 2``; also passes with 1 rank)."""

import math

import numpy as np

from femdem._fenics import MPI
from femdem.localization import localization_index, shear_band

COMM = MPI.COMM_WORLD


def _field():
    rng = np.random.default_rng(3)
    x = rng.uniform([0.0, 0.0], [0.05, 0.1], size=(400, 2))
    t = np.array([math.cos(math.radians(58.0)), math.sin(math.radians(58.0))])
    n = np.array([-t[1], t[0]])
    e = np.tile([4e-4, -1e-3, 0.0], (len(x), 1))
    inside = np.abs((x - [0.025, 0.05]) @ n) < 0.003
    a = 2e-2 * t + 4e-3 * n
    E = 0.5 * (np.outer(a, n) + np.outer(n, a))
    e[inside] = [E[0, 0], E[1, 1], 2 * E[0, 1]]
    return x, e


def test_band_and_index_do_not_depend_on_the_rank_count():
    x, e = _field()
    serial = shear_band(x, e)
    mine = np.arange(len(x)) % COMM.size == COMM.rank  # an interleaved partition
    par = shear_band(x[mine], e[mine], comm=COMM)
    for key in ("angle", "kinematic_angle", "elongation", "localization_index"):
        assert math.isclose(par[key], serial[key], rel_tol=1e-12, abs_tol=1e-12), key
    assert par["n_cells"] == serial["n_cells"]
    assert localization_index(e[mine], comm=COMM) == localization_index(e)
    assert abs(serial["kinematic_angle"] - 58.0) < 1e-8
