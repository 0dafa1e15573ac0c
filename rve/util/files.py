"""Atomic, crash-safe file writes with the permissions a user expects, and a plain "disk full".

:func:`atomic_write` writes to a temporary file in the target's folder, flushes it, gives it the
mode ``0666 & ~umask`` (``tempfile.mkstemp`` alone leaves 0600) and renames it over the target,
so a reader (or a run killed at any moment) sees either the old file or the new one, never a part.
A full disk (``ENOSPC``, ``EDQUOT``, or an HDF5 error that says so) removes the temporary file and
raises :class:`DiskFullError`, whose message says what was being written and what to do.
:func:`atomic_savez` is the same for a dict of numpy arrays. :class:`StagedFile` is a file written
row by row that replaces the target at its first :meth:`StagedFile.publish` (a time series that
must stay readable after a kill and keep the previous run's file until it has a row of its own).
"""

from __future__ import annotations

import errno
import os
import tempfile
from collections.abc import Callable
from typing import IO

__all__ = [
    "DiskFullError",
    "StagedFile",
    "atomic_savez",
    "atomic_write",
    "file_mode",
    "is_disk_full",
    "disk_full_error",
    "remove_quietly",
]

_FULL = (errno.ENOSPC, errno.EDQUOT)


class DiskFullError(OSError):
    """The disk (or quota) is full; the message names the file and says what to do."""

    collective = False


def file_mode() -> int:
    """0666 less the process umask (the mode ``open()`` gives a new file)."""
    mask = os.umask(0)
    os.umask(mask)
    return 0o666 & ~mask


def is_disk_full(exc: BaseException) -> bool:
    """An OSError for a full disk or quota (h5py's HDF5 errors carry the text only)."""
    if isinstance(exc, DiskFullError):
        return True
    if isinstance(exc, OSError) and exc.errno in _FULL:
        return True
    text = str(exc)
    return isinstance(exc, OSError) and (
        "No space left on device" in text or "errno = 28" in text or "Disk quota exceeded" in text
    )


def disk_full_error(path: str | os.PathLike, what: str = "output") -> DiskFullError:
    folder = os.path.dirname(os.path.abspath(path))
    return DiskFullError(
        errno.ENOSPC,
        f"disk full while writing {what} {str(path)!r}; the partial file was "
        f"removed. Free space on the disk of {folder!r} (or choose another output folder) "
        "and run again (with --restart to continue from the last checkpoint)",
    )


def remove_quietly(path: str | os.PathLike) -> None:
    try:
        os.unlink(path)
    except OSError:
        pass


def atomic_write(
    path: str | os.PathLike,
    write: Callable[[IO], None] | str | bytes,
    *,
    binary: bool | None = None,
    fsync: bool = False,
    what: str = "output",
    by_name: bool = False,
) -> str:
    """Write ``path`` atomically: ``write(fh)`` (or the given text / bytes; ``by_name``:
    ``write(temporary_path)`` for writers that open the file themselves) into a temporary file
    beside it, flushed (and fsync'ed when ``fsync``), mode :func:`file_mode`, then renamed."""
    path = os.fspath(path)
    folder = os.path.dirname(os.path.abspath(path))
    if binary is None:
        binary = isinstance(write, bytes)
    fd, tmp = tempfile.mkstemp(dir=folder, prefix="." + os.path.basename(path) + ".", suffix=".tmp")
    try:
        if by_name:
            os.close(fd)
            write(tmp)
            if fsync:
                with open(tmp, "rb") as fh:
                    os.fsync(fh.fileno())
        else:
            with os.fdopen(fd, "wb" if binary else "w", **({} if binary else {"newline": ""})) as fh:
                if callable(write):
                    write(fh)
                else:
                    fh.write(write)
                fh.flush()
                if fsync:
                    os.fsync(fh.fileno())
        os.chmod(tmp, file_mode())
        os.replace(tmp, path)
    except BaseException as exc:
        remove_quietly(tmp)
        if is_disk_full(exc) and not isinstance(exc, DiskFullError):
            raise disk_full_error(path, what) from None
        raise
    return path


def atomic_savez(
    path: str | os.PathLike, arrays: dict, *, compressed: bool = False, what: str = "output"
) -> str:
    """``np.savez`` (``compressed``: ``np.savez_compressed``) of ``arrays`` to ``path``, atomically."""
    import numpy as np

    save = np.savez_compressed if compressed else np.savez
    return atomic_write(path, lambda fh: save(fh, **arrays), binary=True, what=what)


class StagedFile:
    """A new text version of ``path``, written to a hidden file beside it (``.<name>.new``, mode
    :func:`file_mode`). :meth:`publish` renames it over ``path`` (once: the open handle keeps
    writing to the renamed file); :meth:`close` without a publish removes it, so ``path`` keeps
    the previous version."""

    def __init__(self, path: str | os.PathLike):
        self.path = os.fspath(path)
        self.staged = os.path.join(os.path.dirname(self.path), f".{os.path.basename(self.path)}.new")
        self.fh = open(self.staged, "w", newline="")
        os.chmod(self.staged, file_mode())

    def publish(self) -> None:
        if self.staged is not None:
            os.replace(self.staged, self.path)
            self.staged = None

    def close(self) -> None:
        if self.fh is not None:
            self.fh.close()
            self.fh = None
        if self.staged is not None:
            os.unlink(self.staged)
            self.staged = None


def output_dir_problem(path: str, create: bool = True) -> str | None:
    """Why ``path`` cannot be an output folder (empty, an existing file, not writable), or None.

    With ``create`` the folder is made (as the run would) and a probe file is written and removed
    in it, which is the one test that holds for every user and file system."""
    if not isinstance(path, str) or not path.strip():
        return 'an empty folder name; allowed: a folder path such as "results/run1"'
    full = os.path.abspath(path)
    if os.path.exists(full) and not os.path.isdir(full):
        return "is an existing file, not a folder; allowed: a folder (new or existing)"
    probe = full
    while not os.path.exists(probe):
        parent = os.path.dirname(probe)
        if parent == probe:
            break
        probe = parent
    if not os.path.isdir(probe):
        return f"{probe!r} is a file, so the folder cannot be made there; allowed: a folder path"
    if not create:
        return (
            None
            if os.access(probe, os.W_OK | os.X_OK)
            else f"cannot be written ({probe!r} is not writable); allowed: a folder you may write to"
        )
    try:
        os.makedirs(full, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=full, prefix=".femdem-write-probe.")
        os.close(fd)
        os.unlink(tmp)
    except OSError as exc:
        if is_disk_full(exc):
            return "the disk is full; allowed: a folder on a disk with free space"
        return f"cannot be written ({exc.strerror}); allowed: a folder you may write to"
    return None
