"""Atomic per-rank checkpoints of the FE² solver (numpy ``.npz``; no DOLFINx).

Layout of a checkpoint folder::

    ckpt_<tag>_r<rank>of<size>.npz     one per rank, written to a temporary name then os.replace'd
    latest.json                        {"tag", "size", "tags": [...]} (rank 0, atomic, after a barrier)

A checkpoint holds the rank's owned displacement dofs, the committed quadrature-point stress and
tangents, the step counter, load factor and step-control state, every model's ``state_dict()``
(flattened with ``::`` separators) and the reaction history. It restores exactly under the same
rank count and partition (the owned dof coordinates and cell ids are stored and checked).
"""

from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np

__all__ = ["save_checkpoint", "load_checkpoint", "flatten_state", "unflatten_state",
           "CheckpointError", "has_checkpoint"]

SEP = "::"


class CheckpointError(RuntimeError):
    pass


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
                raise CheckpointError(f"state {key!r} is not a numeric/string array "
                                      f"({type(v).__name__})")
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


def save_checkpoint(folder: str | os.PathLike, tag: str, arrays: dict[str, np.ndarray],
                    meta: dict, comm, keep: int = 2) -> Path:
    """Write this rank's file atomically; rank 0 then points ``latest.json`` at ``tag``.

    Collective over ``comm``. Older checkpoints beyond the ``keep`` latest are removed.
    """
    folder = Path(folder)
    if comm.rank == 0:
        folder.mkdir(parents=True, exist_ok=True)
    comm.barrier()
    rank, size = comm.rank, comm.size
    path = _rank_file(folder, tag, rank, size)
    tmp = path.with_name(path.name + f".tmp{os.getpid()}")
    payload = dict(arrays)
    payload["__meta__"] = np.array(json.dumps(meta))
    with open(tmp, "wb") as f:
        np.savez(f, **payload)
        f.flush()
        os.fsync(f.fileno())
    os.replace(tmp, path)
    comm.barrier()
    if rank == 0:
        latest = folder / "latest.json"
        tags: list[str] = []
        if latest.is_file():
            try:
                old = json.loads(latest.read_text())
                if old.get("size") == size:
                    tags = [t for t in old.get("tags", []) if t != tag]
            except (OSError, ValueError):
                tags = []
        tags.append(tag)
        drop, tags = tags[:-keep], tags[-keep:]
        tmpj = latest.with_name(f"latest.json.tmp{os.getpid()}")
        tmpj.write_text(json.dumps({"tag": tag, "size": size, "tags": tags}))
        os.replace(tmpj, latest)
        for t in drop:
            for r in range(size):
                p = _rank_file(folder, t, r, size)
                if p.exists():
                    p.unlink()
    comm.barrier()
    return path


def has_checkpoint(folder: str | os.PathLike) -> bool:
    return (Path(folder) / "latest.json").is_file()


def load_checkpoint(folder: str | os.PathLike, comm) -> tuple[dict[str, np.ndarray], dict]:
    """This rank's arrays and the metadata of the latest checkpoint in ``folder``."""
    folder = Path(folder)
    latest = folder / "latest.json"
    if not latest.is_file():
        raise CheckpointError(f"no checkpoint in {str(folder)!r} (latest.json is missing)")
    info = json.loads(latest.read_text())
    if info["size"] != comm.size:
        raise CheckpointError(f"checkpoint {str(folder)!r} was written by {info['size']} ranks; "
                              f"this run has {comm.size} (restart needs the same rank count)")
    path = _rank_file(folder, info["tag"], comm.rank, comm.size)
    if not path.is_file():
        raise CheckpointError(f"checkpoint file {str(path)!r} is missing")
    with np.load(path, allow_pickle=False) as z:
        arrays = {k: z[k] for k in z.files}
    meta = json.loads(str(arrays.pop("__meta__")))
    return arrays, meta
