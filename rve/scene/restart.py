"""Restarting a scene run from its checkpoints: the newest intact record, and what may not change.

Each checkpoint (``Cell.save`` after packing and at each stage end) has a ``<tag>.progress.json``
record; the latest is copied to ``progress.json``. A restart takes the newest record whose
checkpoint file reads back whole, and refuses a scene whose physics or completed stages changed.
"""

from __future__ import annotations

import json
import os

import numpy as np

from .outputs import scene_echo
from .schema import RVEScene

__all__ = ["PROGRESS_FILE", "PHYSICS_FIELDS", "progress_record", "physics_changes"]

PROGRESS_FILE = "progress.json"

#: scene fields that decide the physics of a run: a restart may not change them
PHYSICS_FIELDS = (
    "dim",
    "mode",
    "seed",
    "templates",
    "sizes",
    "n",
    "density",
    "law",
    "stiffness_ratio",
    "engine",
    "packing",
    "knobs",
)


def progress_record(ck_dir: str, sc: RVEScene) -> tuple[dict | None, list]:
    """The newest checkpoint record whose checkpoint file is intact (``progress.json``, else the
    per-checkpoint records newest first), and notes on the ones passed over."""
    notes, cands = [], [os.path.join(ck_dir, PROGRESS_FILE)]
    try:
        recs = [os.path.join(ck_dir, f) for f in os.listdir(ck_dir) if f.endswith(".progress.json")]
    except OSError:
        recs = []
    cands += sorted(recs, key=os.path.getmtime, reverse=True)
    for path in cands:
        if not os.path.exists(path):
            continue
        try:
            with open(path) as fh:
                rec = json.load(fh)
            ck = os.path.join(ck_dir, rec["checkpoint"])
            with np.load(ck, allow_pickle=False) as z:
                z.files  # noqa: B018 - reads the zip directory: a truncated file fails here
                for k in z.files:
                    z[k]
            return rec, notes
        except Exception as exc:  # noqa: BLE001 - any unreadable record or checkpoint falls back
            notes.append(
                f"{os.path.basename(path)} (or its checkpoint) is unreadable ({type(exc).__name__}); "
                "falling back to an older checkpoint"
            )
    return None, notes


def _leaves(obj, prefix: str, out: dict) -> dict:
    if isinstance(obj, dict):
        for k, v in obj.items():
            _leaves(v, f"{prefix}.{k}", out)
    elif isinstance(obj, list) and any(isinstance(v, (dict, list)) for v in obj):
        for k, v in enumerate(obj):
            _leaves(v, f"{prefix}[{k}]", out)
    else:
        out[prefix] = obj
    return out


def physics_changes(old: dict, sc: RVEScene, done: int) -> list:
    """``key: old -> new`` for each physics leaf (and each completed stage) that changed."""
    new = scene_echo(sc)
    a, b = {}, {}
    for k in PHYSICS_FIELDS:
        if k in old:
            _leaves(old[k], k, a)
            _leaves(new[k], k, b)
    for i in range(done + 1):
        _leaves(old.get("path", [])[i] if i < len(old.get("path", [])) else None, f"path[{i}]", a)
        _leaves(new["path"][i], f"path[{i}]", b)
    return [
        f"{k}: {json.dumps(a.get(k))} -> {json.dumps(b.get(k))}"
        for k in sorted(set(a) | set(b))
        if a.get(k) != b.get(k)
    ]
