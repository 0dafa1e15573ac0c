"""Atomic per-rank checkpoints of the FE² solver (numpy ``.npz``; no DOLFINx).

Layout of a checkpoint folder::

    ckpt_<tag>_r<rank>of<size>.npz     one per rank, rve.util.files.atomic_write (fsync'ed, renamed)
    latest.json                        {"tag", "size", "tags": [...]} (rank 0, atomic, after a barrier)

A checkpoint holds the rank's owned displacement dofs, the committed quadrature-point stress and
tangents, the step counter, load factor and step-control state, every model's ``state_dict()``
(flattened with ``::`` separators), the reaction history, the femdem version and the physics of
the validated scene with its hash (:mod:`femdem.io.restart` compares them on a restart). It
restores exactly under the same rank count and partition (the owned dof coordinates and cell ids
are stored and checked).

The ``keep`` latest checkpoints are kept (at least 2). :func:`load_checkpoint` takes the newest
one whose files every rank can read, and says so when it had to fall back to an older one (a
truncated, empty or missing rank file, or a garbage ``latest.json``). Every rank reaches the same
decision, and every failure is raised on every rank.
"""

from __future__ import annotations

import json
import os
import re
from pathlib import Path

import numpy as np

from rve.util.files import atomic_write, remove_quietly

from .collective import on_every_rank, on_rank0

__all__ = [
    "save_checkpoint",
    "load_checkpoint",
    "flatten_state",
    "unflatten_state",
    "CheckpointError",
    "has_checkpoint",
]

SEP = "::"
_FILE = re.compile(r"^ckpt_(?P<tag>.+)_r(?P<rank>\d{4})of(?P<size>\d{4})\.npz$")


class CheckpointError(RuntimeError):
    """A checkpoint that cannot be used (missing, unreadable, another scene); raised on every rank."""

    collective = True


def flatten_state(d: dict, prefix: str = "") -> dict[str, np.ndarray]:
    """Nested dict of arrays/scalars -> flat ``{"a::b": array}`` (for ``np.savez``)."""
    out: dict[str, np.ndarray] = {}
    for k, v in d.items():
        if not isinstance(k, str) or SEP in k:
            raise CheckpointError(f"state key {k!r}: expected a string without {SEP!r}")
        key = f"{prefix}{SEP}{k}" if prefix else k
        if isinstance(v, dict):
            sub = flatten_state(v, key)
            if not sub:
                out[key + SEP + "__emptydict__"] = np.zeros(0)
            out.update(sub)
        else:
            a = np.asarray(v)
            if a.dtype == object:
                raise CheckpointError(f"state {key!r} is not a numeric/string array ({type(v).__name__})")
            out[key] = a
    return out


def unflatten_state(flat: dict[str, np.ndarray]) -> dict:
    out: dict = {}
    for key, a in flat.items():
        parts = key.split(SEP)
        node = out
        for p in parts[:-1]:
            node = node.setdefault(p, {})
        if parts[-1] == "__emptydict__":
            continue
        node[parts[-1]] = a.item() if a.ndim == 0 else a
    return out


def _rank_file(folder: Path, tag: str, rank: int, size: int) -> Path:
    return folder / f"ckpt_{tag}_r{rank:04d}of{size:04d}.npz"


def save_checkpoint(
    folder: str | os.PathLike, tag: str, arrays: dict[str, np.ndarray], meta: dict, comm, keep: int = 2
) -> Path:
    """Write this rank's file atomically; rank 0 then points ``latest.json`` at ``tag``.

    Collective over ``comm``. Older checkpoints beyond the ``keep`` latest are removed. A full
    disk removes the temporary files and raises ``DiskFullError`` on every rank.
    """
    folder = Path(folder)
    on_rank0(comm, lambda: folder.mkdir(parents=True, exist_ok=True), str(folder), "the checkpoint folder")
    comm.barrier()
    rank, size = comm.rank, comm.size
    path = _rank_file(folder, tag, rank, size)
    payload = dict(arrays)
    payload["__meta__"] = np.array(json.dumps(meta))

    def write():
        atomic_write(path, lambda fh: np.savez(fh, **payload), binary=True, fsync=True, what="a checkpoint")

    on_every_rank(comm, write, str(path), "a checkpoint")

    def point_latest():
        latest = folder / "latest.json"
        tags: list[str] = []
        old = _read_latest(folder)
        if old is not None and old.get("size") == size:
            tags = [t for t in old.get("tags", []) if t != tag and isinstance(t, str)]
        tags.append(tag)
        drop, tags = tags[:-keep], tags[-keep:]
        atomic_write(
            latest,
            json.dumps({"tag": tag, "size": size, "tags": tags}),
            fsync=True,
            what="the checkpoint index",
        )
        for t in drop:
            for r in range(size):
                remove_quietly(_rank_file(folder, t, r, size))

    on_rank0(comm, point_latest, str(folder / "latest.json"), "the checkpoint index")
    comm.barrier()
    return path


def has_checkpoint(folder: str | os.PathLike) -> bool:
    return (Path(folder) / "latest.json").is_file() or any(
        _FILE.match(p.name) for p in _listing(Path(folder))
    )


def _listing(folder: Path) -> list[Path]:
    try:
        return list(folder.iterdir())
    except OSError:
        return []


def _read_latest(folder: Path) -> dict | None:
    try:
        info = json.loads((folder / "latest.json").read_text())
    except (OSError, ValueError):
        return None
    return info if isinstance(info, dict) else None


def _candidates(folder: Path, size: int) -> tuple[list[str], list[str], int | None]:
    """(tags newest first, notes, the rank count that wrote them) from latest.json, else the files."""
    notes = []
    info = _read_latest(folder)
    files = [m for p in _listing(folder) if (m := _FILE.match(p.name))]
    if info is not None and isinstance(info.get("tags"), list) and isinstance(info.get("size"), int):
        tags = [t for t in info["tags"] if isinstance(t, str)][::-1]
        return tags, notes, info["size"]
    if (folder / "latest.json").exists():
        notes.append(
            f"{str(folder / 'latest.json')!r} is unreadable; looking at the checkpoint files instead"
        )
    sizes = sorted({int(m["size"]) for m in files})
    if not files:
        return [], notes, None
    wsize = size if size in sizes else sizes[0]
    tags = sorted(
        {m["tag"] for m in files if int(m["size"]) == wsize},
        key=lambda t: (int(re.sub(r"\D.*$", "", t[4:]) or 0) if t.startswith("step") else -1, "partial" in t),
        reverse=True,
    )
    return tags, notes, wsize


def _read_rank_file(path: Path) -> tuple[dict | None, str]:
    if not path.is_file():
        return None, "missing"
    try:
        with np.load(path, allow_pickle=False) as z:
            arrays = {k: z[k] for k in z.files}
        meta = json.loads(str(arrays.pop("__meta__")))
        return (arrays, meta), ""
    except Exception as exc:  # noqa: BLE001 - any unreadable file falls back
        return None, f"unreadable ({type(exc).__name__}: {str(exc)[:80]})"


def load_checkpoint(folder: str | os.PathLike, comm) -> tuple[dict[str, np.ndarray], dict]:
    """This rank's arrays and the metadata of the newest checkpoint in ``folder`` that every rank
    can read. ``meta["notes"]`` lists the fallbacks taken (empty when the latest one was used)."""
    folder = Path(folder)
    found = _candidates(folder, comm.size) if comm.rank == 0 else None
    tags, notes, wsize = comm.bcast(found, root=0)
    hint = "; run without --restart to start from the beginning"
    if wsize is None:
        raise CheckpointError(
            f"no checkpoint in {str(folder)!r} (latest.json and checkpoint files are missing){hint}"
        )
    if wsize != comm.size:
        raise CheckpointError(
            f"checkpoint {str(folder)!r} was written by {wsize} ranks; "
            f"this run has {comm.size} (restart needs the same rank count: "
            f"mpiexec -n {wsize}){hint}"
        )
    for k, tag in enumerate(tags):
        got, why = _read_rank_file(_rank_file(folder, tag, comm.rank, comm.size))
        whys = comm.allgather(why)
        bad = [f"rank {r}: {w}" for r, w in enumerate(whys) if w]
        if not bad:
            arrays, meta = got
            meta["notes"] = notes
            return arrays, meta
        nxt = (
            f"falling back to the previous one ({tags[k + 1]})"
            if k + 1 < len(tags)
            else "no older one is left"
        )
        notes.append(f"checkpoint {tag!r} in {str(folder)!r} cannot be used ({'; '.join(bad)}); {nxt}")
    raise CheckpointError(
        "; ".join(notes) + f"; no intact checkpoint in {str(folder)!r}{hint}"
        if notes
        else f"no checkpoint in {str(folder)!r}{hint}"
    )
