"""Checkpoint and restart of an FE² run: the committed state of the problem and the load stepping.

:func:`save_run_checkpoint` writes, on every rank, the owned displacement, the committed stress
and tangents at the owned Gauss points, every model's ``state_dict()`` and the history
(:mod:`femdem.io.checkpoint` does the atomic per-rank files); :func:`load_run_checkpoint` reads
them back after checking that the mesh, partition and region layout are the same
(:mod:`femdem.io.restart` checks the scene).
"""

from __future__ import annotations

import json
import logging
import os

import numpy as np

from .._fenics import MPI
from .checkpoint import CheckpointError, flatten_state, load_checkpoint, save_checkpoint, unflatten_state
from .restart import check_restart, physics_hash, scene_physics

__all__ = ["checkpoint_dir", "save_run_checkpoint", "load_run_checkpoint", "jsonable"]

log = logging.getLogger("femdem.solver")


def jsonable(obj):
    if isinstance(obj, dict):
        return {k: jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [jsonable(v) for v in obj]
    if isinstance(obj, (np.floating, np.integer)):
        return obj.item()
    return obj


def checkpoint_dir(scene) -> str:
    c = scene.checkpoint
    return c.dir if c.dir else os.path.join(scene.output.dir, "checkpoints")


def _layout(pb) -> dict[str, np.ndarray]:
    n = pb.V.dofmap.index_map.size_local
    return {
        "layout::dof_coords": pb.V.tabulate_dof_coordinates()[:n].copy(),
        "layout::cell_ids": np.asarray(pb.msh.topology.original_cell_index[: pb.n_cells], dtype=np.int64),
        "layout::region_points": np.array([r.n_points for r in pb.regions]),
    }


def save_run_checkpoint(solver, tag: str | None = None) -> str:
    """Write the committed state of ``solver`` (an :class:`femdem.solver.FE2Solver`; collective).
    Returns the folder."""
    from .. import __version__

    pb, scene = solver.problem, solver.scene
    arrays = _layout(pb)
    arrays["u"] = pb.u_c.x.array[: pb.n_owned_dofs].copy()
    nq = pb.Qs.dofmap.index_map.size_local
    arrays["sig_c"] = pb.sig_c.reshape(-1, pb.nv)[:nq].copy()
    arrays["C_c"] = pb.C_c.reshape(-1, pb.nv**2)[:nq].copy()
    arrays["C_0"] = pb.C_0.reshape(-1, pb.nv**2)[:nq].copy()
    for r in pb.regions:
        for k, v in flatten_state(r.model.state_dict() or {}).items():
            arrays[f"model::{r.name}::{k}"] = v
    if getattr(solver, "relaxation", None) is not None:
        arrays.update(solver.relaxation.state())
    physics = scene_physics(scene)
    meta = {
        "step": solver.step,
        "lam": solver.lam,
        "sub": solver.sub,
        "history": jsonable(solver.history),
        "scene": scene.name,
        "regions": [r.name for r in pb.regions],
        "version": 2,
        "femdem_version": __version__,
        "physics": jsonable(physics),
        "physics_hash": physics_hash(json.loads(json.dumps(jsonable(physics), default=repr))),
        "factors": [float(f) for f in scene.load.factors[: solver.step]],
    }
    tag = tag or f"step{solver.step:07d}"
    folder = checkpoint_dir(scene)
    save_checkpoint(folder, tag, arrays, meta, pb.comm, keep=scene.checkpoint.keep)
    return folder


def load_run_checkpoint(solver) -> dict:
    """Read the latest checkpoint into ``solver.problem`` (collective); returns its meta."""
    from .. import __version__

    pb, scene = solver.problem, solver.scene
    folder = checkpoint_dir(scene)
    arrays, meta = load_checkpoint(folder, pb.comm)
    notes = meta.get("notes", []) + check_restart(meta, scene, int(meta["step"]), __version__)
    if pb.comm.rank == 0:
        for note in notes:
            log.warning("restart: %s", note)
    mine = _layout(pb)
    ok = all(
        k in arrays
        and arrays[k].shape == v.shape
        and np.allclose(arrays[k], v, rtol=0, atol=1e-12 * (1 + np.abs(v).max(initial=0)))
        for k, v in mine.items()
    )
    if not pb.comm.allreduce(ok, op=MPI.LAND):
        raise CheckpointError(
            f"checkpoint in {folder!r} was written for a "
            f"different mesh, partition or region layout; restart with the same "
            f"scene and rank count, or run without --restart to start again"
        )
    n = pb.n_owned_dofs
    pb.u_c.x.array[:n] = arrays["u"]
    pb.u_c.x.scatter_forward()
    pb.u.x.array[:] = pb.u_c.x.array
    nq = pb.Qs.dofmap.index_map.size_local
    for name in ("sig_c", "C_c", "C_0"):
        width = pb.nv if name == "sig_c" else pb.nv**2
        fn = pb.sig if name == "sig_c" else pb.C
        full = fn.x.array.copy().reshape(-1, width)
        full[:nq] = arrays[name]
        setattr(pb, name, full.ravel())
    for r in pb.regions:
        pre = f"model::{r.name}::"
        state = unflatten_state({k[len(pre) :]: v for k, v in arrays.items() if k.startswith(pre)})
        r.model.load_state_dict(state)
    pb.sig.x.array[:] = pb.sig_c
    pb.C.x.array[:] = pb.C_c
    if getattr(solver, "relaxation", None) is not None:
        solver.relaxation.load_state(arrays)
    return meta
