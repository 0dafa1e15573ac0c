"""Does a scene still match the checkpoint it restarts from?

A checkpoint stores the *physics* of the validated scene (mesh, materials, regions, BCs, the
displacement degree and quadrature: everything that decides the solution), flattened to dotted
keys, with its hash and the femdem version. On a restart :func:`check_restart` refuses a scene
whose physics changed, listing each change, or whose load factors up to the checkpoint differ.
Safe to change: ``[output]``, ``[checkpoint]``, the Newton knobs of ``[solver]`` (tolerances,
iterations, cuts, line search, PETSc options: how the same problem is solved) and the load factors
after the checkpoint (more steps extend a run).
"""

from __future__ import annotations

import dataclasses
import hashlib
import json

__all__ = ["scene_physics", "physics_hash", "check_restart"]

#: solver knobs that change the discrete problem, so a restart may not change them
_PHYSICS_SOLVER_KEYS = ("degree", "quadrature_degree")


def _plain(obj):
    if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        return {f.name: _plain(getattr(obj, f.name)) for f in dataclasses.fields(obj)}
    if isinstance(obj, dict):
        return {str(k): _plain(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_plain(v) for v in obj]
    if hasattr(obj, "tolist"):
        return obj.tolist()
    if obj is None or isinstance(obj, (bool, int, float, str)):
        return obj
    return repr(obj)


def _flatten(obj, prefix: str, out: dict) -> dict:
    if isinstance(obj, dict):
        for k, v in obj.items():
            _flatten(v, f"{prefix}.{k}" if prefix else k, out)
    elif isinstance(obj, list) and any(isinstance(v, (dict, list)) for v in obj):
        for k, v in enumerate(obj):
            _flatten(v, f"{prefix}[{k}]", out)
    else:
        out[prefix] = obj
    return out


def _file_digest(path: str) -> str:
    h = hashlib.sha256()
    try:
        with open(path, "rb") as fh:
            for block in iter(lambda: fh.read(1 << 20), b""):
                h.update(block)
    except OSError:
        return f"unreadable {path}"
    return h.hexdigest()[:16]


def scene_physics(scene) -> dict:
    """The physics of a validated :class:`femdem.scene.Scene` as ``{dotted key: value}``."""
    mesh = _plain(scene.mesh)
    if scene.mesh.kind == "file":
        mesh["path"] = f"file content {_file_digest(scene.mesh.path)}"  # a moved file is the same mesh
    mats = {name: {"model": m.model, **_plain(m.params)} for name, m in scene.materials.items()}
    data = {
        "mesh": mesh,
        "materials": mats,
        "regions": _plain(scene.regions),
        "bcs": _plain(scene.bcs),
        "solver": {k: getattr(scene.solver, k) for k in _PHYSICS_SOLVER_KEYS},
    }
    return _flatten(data, "", {})


def physics_hash(physics: dict) -> str:
    return hashlib.sha256(json.dumps(physics, sort_keys=True, default=repr).encode()).hexdigest()


def _show(v) -> str:
    text = json.dumps(v, default=repr)
    return text if len(text) <= 60 else text[:57] + "..."


def check_restart(meta: dict, scene, step: int, version: str) -> list[str]:
    """Raise ``CheckpointError`` if ``scene`` may not continue the checkpoint ``meta`` (at load
    ``step``); returns notes for the log (another femdem version, changed safe knobs)."""
    from .checkpoint import CheckpointError

    notes = []
    hint = (
        "; a restart may change only [output], [checkpoint], the Newton knobs of [solver] and the load "
        "steps after the checkpoint: undo the change, or run without --restart to start again"
    )
    old = meta.get("physics")
    if old is None:
        notes.append(
            "the checkpoint was written by an older femdem without a scene record: the scene "
            "cannot be compared with it"
        )
    else:
        new = json.loads(json.dumps(scene_physics(scene), default=repr))
        if meta.get("physics_hash") != physics_hash(new):
            changed = [
                f"{k}: {_show(old.get(k))} -> {_show(new.get(k))}"
                for k in sorted(set(old) | set(new))
                if old.get(k) != new.get(k)
            ]
            if changed:
                more = f" (and {len(changed) - 8} more)" if len(changed) > 8 else ""
                raise CheckpointError(
                    "restart: the scene's physics changed since the checkpoint: "
                    + "; ".join(changed[:8])
                    + more
                    + hint
                )
    done = [float(f) for f in meta.get("factors", [])[:step]]
    now = [float(f) for f in scene.load.factors[:step]]
    if done and done != now:
        raise CheckpointError(
            f"restart: load.factors up to the checkpoint (step {step}) changed: "
            f"{_show(done)} -> {_show(now)}; only the steps after it may change" + hint
        )
    if meta.get("femdem_version") not in (None, version):
        notes.append(f"the checkpoint was written by femdem {meta['femdem_version']}; this is {version}")
    return notes
