"""The DEM runs of one update, batched over a thread pool (issue 14, goal 4: RVEs batched per rank).

:func:`run_trials` takes the jobs of this rank, a list of (point index, strain since the point's
committed state), and returns one :class:`TrialOutcome` per job, in job order: the response of
the point's trial (:meth:`.point.PointRecord.run_trial`, i.e. :meth:`rve.cell.Cell.trial`), or
the message of the packing failure it raised (an ``OverlapError`` or ``CellTooSmallError``;
the caller answers it with NaN). That is all :class:`.model.DEMModel` hands over (the adaptive
predictor, the secants and the counters stay with it, serial), and all a rank-to-rank balancer
needs to run the RVEs it was given.

Threads: ``threads = 1`` runs the jobs in the calling thread, one after the other (the serial
loop). ``threads = N > 1`` runs them in a pool of N threads that picks the next job as a thread
comes free. Every RVE is independent (its own cell and simulation; the template bank they share
is read-only) and every outcome is stored at its job's index, so the answers and the state every
point is left in are the serial ones bit for bit whatever N (tests/femdem/materials/
test_dem_batch.py). The compiled step loops release the GIL (``nogil`` on
:func:`rve.engine.lean.chunk_lean`, :func:`rve.engine.servo.chunk_servo`,
:func:`rve.engine.step.chunk`, :func:`rve.engine.step.forces` and the Verlet build
:func:`rve.engine.neighbors._build_pairs`), so N threads run N RVEs' steps at once; what a trial
does in Python around them (rollback, the relaxation checks, the response) holds the GIL and runs
one thread at a time: docs/performance.md ("Batched RVEs") measures both parts.

Numba threads: each pool thread runs its kernels with ``max(1, numba.get_num_threads() // N)``
numba threads (numba's thread count is per thread), so N pool threads never start more numba
threads than the calling thread had: no oversubscription. RVEs below the engine's
``parallel_threshold`` (2000 grains; every FE² scene) run serial kernels either way. Above it the
engine picks its kernels by the thread count it sees (``Simulation._use_lean``), so a pool thread
with one numba thread takes the lean path where the calling thread would take the threaded one;
set NUMBA_NUM_THREADS=1 (the MPI suite does) for the same path whatever N. The pool touches no
DOLFINx or PETSc object: it runs inside ``DEMModel.update``, between two assemblies.
"""

from __future__ import annotations

import os
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from typing import Any

__all__ = ["TrialOutcome", "TrialBatch", "run_trials"]


@dataclass(frozen=True)
class TrialOutcome:
    """What one job returned: the trial's response, or (response None) the packing failure's
    message."""

    response: Any
    error: str = ""


def _run_one(point, strain, max_inertial_number: float) -> TrialOutcome:
    from rve.engine import OverlapError
    from rve.neighbors import CellTooSmallError

    try:  # the cell rolls its pending trial back, bounds the rate, probes the tangent
        return TrialOutcome(point.run_trial(strain, max_inertial_number))
    except (OverlapError, CellTooSmallError) as err:
        # an iterate too large for the packing: the caller answers NaN and the solver cuts the
        # step (the cell is restored by rollback)
        return TrialOutcome(None, str(err))


class TrialBatch:
    """A runner of trial jobs with ``threads`` threads (the pool is started on the first batch
    with more than one job, and kept)."""

    def __init__(self, threads: int = 1):
        threads = int(threads)
        if threads < 1:
            from ...validate import fail

            raise fail("threads", threads, "an integer >= 1")
        self.threads = threads
        self._pool: ThreadPoolExecutor | None = None

    def _init_worker(self, numba_threads: int) -> None:
        import numba

        numba.set_num_threads(numba_threads)

    def _executor(self) -> ThreadPoolExecutor:
        if self._pool is None:
            import numba

            per = max(1, numba.get_num_threads() // self.threads)
            self._pool = ThreadPoolExecutor(
                max_workers=self.threads,
                thread_name_prefix="femdem-rve",
                initializer=self._init_worker,
                initargs=(per,),
            )
        return self._pool

    def run(self, points, jobs, max_inertial_number: float) -> list[TrialOutcome]:
        """The outcome of every job (point index, strain from the committed state), in job order.

        An exception other than a packing failure (a programming or input error) is raised after
        every job has ended: the first one in job order, as the serial loop would raise it."""
        jobs = [(int(k), de) for k, de in jobs]
        if self.threads == 1 or len(jobs) <= 1:
            return [_run_one(points[k], de, max_inertial_number) for k, de in jobs]
        futures = [self._executor().submit(_run_one, points[k], de, max_inertial_number) for k, de in jobs]
        errors = [f.exception() for f in futures]  # waits for every job
        for e in errors:
            if e is not None:
                raise e
        return [f.result() for f in futures]

    def close(self) -> None:
        if self._pool is not None:
            self._pool.shutdown(wait=True)
            self._pool = None

    def __del__(self):  # pragma: no cover - interpreter shutdown order
        pool = getattr(self, "_pool", None)
        if pool is not None:
            pool.shutdown(wait=False)


def run_trials(points, jobs, max_inertial_number: float, threads: int = 1) -> list[TrialOutcome]:
    """One batch with a pool of its own (:class:`TrialBatch`; a caller with many batches keeps
    one)."""
    b = TrialBatch(threads)
    try:
        return b.run(points, jobs, max_inertial_number)
    finally:
        b.close()


def default_threads() -> int:
    """Cores this process may use (os.sched_getaffinity), for scripts that size the pool."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # pragma: no cover - not Linux
        return os.cpu_count() or 1
