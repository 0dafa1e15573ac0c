"""Dynamic relaxation with DEM RVEs does not depend on the rank count (before the peak).

The band study's smoke scene (examples/fe2_band_study.py SMOKE: 2 x 4 quadrilaterals, 32 RVEs,
solver.method = "dynamic_relaxation") over its first three load steps, which lie before its peak
(load step 4), on all ranks against the same run on COMM_SELF (rank 0): the same number of macro
steps in every load step, the same load curve and the same stress at every RVE (by the Gauss
point's global id) up to round-off as the DEM amplifies it. benchmarks/bench_rank_divergence.py
measured that amplification (docs/localization.md, "Rank count and round-off past the peak"):
relative differences of 2e-12, 1e-10 and 3e-9 in the RVE stresses after load steps 1, 2 and 3, the
same as a serial run whose one RVE starts from positions scaled by (1 + 1e-15); a per-rank
quantity in the driver (mass, damping, a norm or the convergence check on one rank's dofs) changes
the macro step count or the stresses at the 1e-3 level. Run under ``mpiexec -n 2`` (also passes
with 1 rank).
"""

import numpy as np

from femdem._fenics import MPI
from femdem.scene import load_scene
from femdem.solver import FE2Solver

from example_runs import load_example

fbs = load_example("fe2_band_study")

COMM = MPI.COMM_WORLD
STEPS = 3  # the peak of the smoke's load curve is load step 4
#: relative bounds: ~300 x the measured 1- vs 2-rank round-off after three load steps
STRESS_RTOL = 1e-6
Q_RTOL = 1e-7


def _run(comm, out_dir):
    size = dict(fbs.SMOKE)
    size["strain"] = size["strain"] * STEPS / size["steps"]  # the smoke's first STEPS load steps
    size["steps"] = STEPS
    sc = fbs.setup_size(size, out_dir)
    solver = FE2Solver(load_scene(sc), comm)
    assert solver.relaxation is not None
    pb = solver.problem
    orig = np.asarray(pb.msh.topology.original_cell_index[: pb.n_cells], dtype=np.int64)
    gids = (orig[:, None] * pb.nqp + np.arange(pb.nqp)[None, :]).ravel()
    stresses = []
    record = solver._record

    def record_stress(stats, timers):  # every RVE's stress of each committed load step, by global id
        row = record(stats, timers)
        sig = pb.sig.x.array.reshape(-1, pb.nv)[pb.q_blocks.ravel()]
        g = np.concatenate(comm.allgather(gids))
        s = np.concatenate(comm.allgather(sig), axis=0)
        out = np.empty_like(s)
        out[g] = s
        stresses.append(out)
        return row

    solver._record = record_stress
    solver.run(progress=False)
    _, _, s1, p_c = fbs._curves(solver.history, sc)
    return {
        "q": (s1 - p_c)[1:],
        "substeps": [int(r.get("substeps", 0)) for r in solver.history],
        "stress": np.array(stresses),
    }


def test_relaxation_independent_of_rank_count(tmp_path_factory):
    d = COMM.bcast(str(tmp_path_factory.mktemp("dr_mpi")) if COMM.rank == 0 else None)
    par = _run(COMM, d + "/par")
    if COMM.rank == 0:
        ser = _run(MPI.COMM_SELF, d + "/ser")
        checks = {
            "macro steps": ser["substeps"] == par["substeps"],
            "load curve": bool(np.allclose(par["q"], ser["q"], rtol=Q_RTOL, atol=0.0)),
            "stresses": all(
                np.max(np.abs(a - b)) <= STRESS_RTOL * np.max(np.abs(b))
                for a, b in zip(par["stress"], ser["stress"])
            ),
            # the state is one that could fail: the RVEs carry load and the curve still rises
            "loaded": bool(np.all(np.diff(ser["q"]) > 0) and ser["q"][-1] > 0),
        }
    else:
        checks = None
    checks = COMM.bcast(checks)
    assert all(checks.values()), checks
