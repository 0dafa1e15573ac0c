"""Moving RVEs between ranks (materials.X.rebalance_threshold, femdem/materials/dem/balance.py)
changes no result: the demo scene with DEM RVEs under ``mpiexec -n 2`` with rebalancing forced
on (a tiny threshold: the points move after every step whose DEM cost is out of balance) gives
the load curve and the stresses of the same run without it, bit for bit (the same Newton
iterates, the same DEM work per point on whichever rank). Against the 1-rank run (COMM_SELF on
rank 0) the comparison is to 1e-9 relative, the tolerance of test_fe2_dem_parallel.py: the FE
side differs there in its last bits (the residual and the linear solve sum the ranks' parts in
another order: measured 4e-15 relative on the reactions, 4e-14 on the stresses of this scene,
with and without moving RVEs), which no assignment of the RVEs can change.

Run under ``mpiexec -n 2`` (with 1 rank nothing can move: the test then checks the serial path).
"""

import os
import shutil
import sys
import tempfile

import numpy as np
import pytest

from femdem._fenics import MPI
from femdem.scene import load_scene
from femdem.solver import FE2Solver

sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", "..", "examples"))
import fe2_demo  # noqa: E402

COMM = MPI.COMM_WORLD


@pytest.fixture
def shared_dir():
    d = COMM.bcast(tempfile.mkdtemp(prefix="femdem_rebalance_") if COMM.rank == 0 else None)
    yield d
    COMM.barrier()
    if COMM.rank == 0:
        shutil.rmtree(d, ignore_errors=True)


def _run(out_dir, threshold, comm, every=0, restart=False):
    scene = fe2_demo.setup(smoke=True, out_dir=out_dir)
    scene["mesh"]["cells"] = [2, 2]
    scene["load"]["steps"] = 3
    scene["load"]["final"] = 0.3
    scene["output"]["plot"] = False
    scene["checkpoint"]["every"] = every
    for m in scene["materials"].values():
        m["rebalance_threshold"] = threshold
        m["variation"] = "seed"  # a packing per point: RVE costs differ, so the ranks' do
    solver = FE2Solver(load_scene(scene), comm)
    res = solver.run(progress=False, restart=restart)
    stress, _, diags = solver.problem.cell_fields()
    ids = np.asarray(solver.msh.topology.original_cell_index[: solver.n_cells], dtype=np.int64)
    parts = comm.gather((ids, stress, diags["rve_p"]), root=0)
    fields = None
    if comm.rank == 0:
        ids = np.concatenate([p[0] for p in parts])
        order = np.argsort(ids)
        fields = (np.concatenate([p[1] for p in parts])[order], np.concatenate([p[2] for p in parts])[order])
    return res, fields


def test_moving_rves_changes_no_result(shared_dir):
    forced, f_forced = _run(os.path.join(shared_dir, "forced"), 1e-9, COMM)
    off, f_off = _run(os.path.join(shared_dir, "off"), 0.0, COMM)
    moves = forced.column("rve_moves")
    if COMM.size > 1:
        assert moves.sum() > 0  # RVEs did move (else the comparison tests nothing)
    assert off.column("rve_moves").sum() == 0
    assert np.all(forced.column("rve_imbalance")[1:] >= 1.0)
    # the same Newton path and load curve, bit for bit
    assert forced.column("iterations").tolist() == off.column("iterations").tolist()
    np.testing.assert_array_equal(forced.reaction("top", "y"), off.reaction("top", "y"))
    np.testing.assert_array_equal(forced.displacement("top", "y"), off.displacement("top", "y"))
    if COMM.rank == 0:
        ser, f_ser = _run(os.path.join(shared_dir, "ser"), 1e-9, MPI.COMM_SELF)
        ok = [
            np.array_equal(f_forced[0], f_off[0]) and np.array_equal(f_forced[1], f_off[1]),
            _close(forced.reaction("top", "y"), ser.reaction("top", "y")),
            _close(f_forced[0], f_ser[0]) and _close(f_forced[1], f_ser[1]),
            forced.column("iterations").tolist() == ser.column("iterations").tolist(),
        ]
    else:
        ok = None
    ok = COMM.bcast(ok)
    assert ok[0], "stresses with and without moving RVEs differ"
    assert ok[1], "load curve differs from the 1-rank run"
    assert ok[2], "stresses differ from the 1-rank run"
    assert ok[3], "Newton iterations differ from the 1-rank run"


def _close(a, b):
    return bool(np.allclose(a, b, rtol=1e-9, atol=1e-9 * np.abs(b).max()))


def test_checkpoint_with_moved_rves_restarts_to_the_same_curve(shared_dir):
    """A checkpoint written while RVEs are away from their owners holds them all (fetched from
    their hosts); the run restarted from it continues the same curve, bit for bit."""
    out = os.path.join(shared_dir, "ck")
    full, f_full = _run(out, 1e-9, COMM, every=2)
    if COMM.size > 1:
        assert full.column("rve_moves")[1:3].sum() > 0  # some RVE was away at the step-2 checkpoint
    again, f_again = _run(out, 1e-9, COMM, every=2, restart=True)  # from the step-2 checkpoint...
    assert len(again.history) == len(full.history) == 4
    np.testing.assert_array_equal(again.reaction("top", "y"), full.reaction("top", "y"))
    ok = COMM.bcast(
        np.array_equal(f_again[0], f_full[0]) and np.array_equal(f_again[1], f_full[1])
        if COMM.rank == 0
        else None
    )
    assert ok
