"""Writes whose failure every MPI rank learns, so that no rank waits in a collective forever.

:func:`on_rank0` runs a write on rank 0 only; :func:`on_every_rank` runs one on every rank. Both
reduce the outcome: a full disk becomes a :class:`rve.util.files.DiskFullError` raised on every
rank (``collective = True``, so the CLI prints it once), any other failure a ``RuntimeError``
naming the rank and the file.
"""

from __future__ import annotations

import shutil
from collections.abc import Callable

from rve.util.files import DiskFullError, disk_full_error, is_disk_full

__all__ = ["on_rank0", "on_every_rank", "raise_shared"]

#: a write failure in a folder with less free space than this is reported as a full disk
LOW_SPACE_BYTES = 1 << 20


def _describe(exc: BaseException, path: str, what: str) -> tuple[str, str]:
    low = False
    try:
        low = shutil.disk_usage(path if path else ".").free < LOW_SPACE_BYTES
    except OSError:
        pass
    if is_disk_full(exc) or low:
        return "full", disk_full_error(path, what).strerror
    return "other", f"{type(exc).__name__}: {exc}"


def raise_shared(problems: list, own: BaseException | None = None) -> None:
    """Raise the first (kind, message, rank) of ``problems`` on this rank, if any; a rank whose own
    failure ``own`` is not a full disk raises that (with its traceback), marked collective."""
    problems = [p for p in problems if p is not None]
    if not problems:
        return
    kind, msg, rank = problems[0]
    if own is not None and kind != "full":
        own.collective = True
        raise own
    if kind == "full":
        err = DiskFullError(28, msg)
        err.collective = True
        raise err
    err = RuntimeError(f"writing failed on rank {rank}: {msg}")
    err.collective = True
    raise err


def on_rank0(comm, fn: Callable[[], object], path: str, what: str = "output"):
    """``fn()`` on rank 0; every rank raises if it failed. Returns fn's value on rank 0."""
    out, problem, own = None, None, None
    if comm is None or comm.rank == 0:
        try:
            out = fn()
        except Exception as exc:  # noqa: BLE001 - shared below
            problem, own = (*_describe(exc, path, what), 0), exc
    if comm is not None and comm.size > 1:
        problem = comm.bcast(problem, root=0)
    raise_shared([problem], own)
    return out


def on_every_rank(
    comm, fn: Callable[[], object], path: str, what: str = "output", cleanup: Callable[[], None] | None = None
):
    """``fn()`` on every rank; if it failed anywhere, ``cleanup()`` runs everywhere and every
    rank raises the first failure."""
    out, problem, own = None, None, None
    try:
        out = fn()
    except Exception as exc:  # noqa: BLE001 - shared below
        problem, own = (*_describe(exc, path, what), comm.rank if comm is not None else 0), exc
    problems = comm.allgather(problem) if comm is not None and comm.size > 1 else [problem]
    if any(p is not None for p in problems) and cleanup is not None:
        cleanup()
    raise_shared(problems, own)
    return out
