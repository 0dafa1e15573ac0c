"""Simulation's snapshots: copies of everything that defines the future of a run, their flat
array form and files (a mixin of :class:`rve.engine.simulation.Simulation`), and the compact
shear history they hold."""

from __future__ import annotations

from dataclasses import fields
from typing import TYPE_CHECKING

import numpy as np

from . import files
from .state import State

if TYPE_CHECKING:
    from .simulation import Simulation


def compact_history(h: dict) -> dict:
    """The contacts of a history buffer (n (S...), key (S..., cap), ft (S..., cap, dim)): slot
    (flat index of the slots with n > 0, int64), n (their counts, int32), key (int64) and ft
    (float64, (sum n, dim)) of their contacts in order. Copies."""
    n = h["n"].reshape(-1)
    slot = np.flatnonzero(n > 0)
    cnt = n[slot]
    cap = h["key"].shape[-1]
    key = h["key"].reshape(-1, cap)[slot]
    ft = h["ft"].reshape(-1, cap, h["ft"].shape[-1])[slot]
    take = np.arange(cap)[None, :] < cnt[:, None]
    return {
        "slot": slot.astype(np.int64),
        "n": cnt.astype(np.int32),
        "key": key[take].astype(np.int64),
        "ft": ft[take].astype(np.float64),
    }


def expand_history(c: dict, h: dict):
    """Write a compact history (compact_history) into a zeroed buffer h of a capacity at least
    its largest count."""
    cap = h["key"].shape[-1]
    n = h["n"].reshape(-1)
    key = h["key"].reshape(-1, cap)
    ft = h["ft"].reshape(-1, cap, h["ft"].shape[-1])
    slot = np.asarray(c["slot"], np.int64)
    cnt = np.asarray(c["n"], np.int64)
    if slot.size and cnt.max() > cap:
        raise ValueError(f"history: {cnt.max()} contacts in one slot, above the capacity {cap}")
    n[slot] = cnt
    take = np.arange(cap)[None, :] < cnt[:, None]
    rows = np.repeat(slot, cnt)
    cols = np.nonzero(take)[1]
    key[rows, cols] = c["key"]
    ft[rows, cols] = c["ft"]


class SnapshotsMixin:
    """snapshot / restore, state_arrays / load_state_arrays, save / load."""

    def snapshot(self) -> dict:
        """Everything that defines the future of the run, copied (cheap: arrays only).

        The shear history is the current buffer's contacts only (issue 14, P6): for each pair /
        grain-wall slot with node contacts, their keys and forces (``compact_history``); the
        other buffer of the double buffer is scratch that the next evaluation overwrites."""
        snap = {
            "state": self.state.copy(),
            "time": self.time,
            "step_count": self.step_count,
            "h": self.cell.h.copy(),
            "L": self.cell.L.copy(),
            "L_last": self._L_last.copy(),
            "dt": self.dt,
            "pairs": tuple(a.copy() for a in self._pairs),
            "hist": compact_history(self._hist[0]),
            "whist": compact_history(self._whist[0]),
            "build_pos": self._build_pos.copy(),
            "build_h": self._build_h.copy(),
            "walls": [(w.point.copy(), w.velocity.copy(), w.target_force) for w in self.walls],
            "pair_capacity": self.pair_capacity,
            "wall_capacity": self.wall_capacity,
        }
        return snap

    def restore(self, snap: dict):
        st = snap["state"]
        for f in fields(State):
            getattr(self.state, f.name)[...] = getattr(st, f.name)
        self.time = snap["time"]
        self.step_count = snap["step_count"]
        self.cell.h = snap["h"].copy()
        self.cell.L = snap["L"].copy()
        self._L_last[...] = snap["L_last"]
        self.dt = snap["dt"]
        self.pair_capacity = snap["pair_capacity"]
        self.wall_capacity = snap["wall_capacity"]
        self._pairs = tuple(a.copy() for a in snap["pairs"])
        self._hist, self._pout = self._alloc_pair_buffers(self._pairs[0].shape[0])
        self._whist = [self._wall_hist(len(self.walls)), self._wall_hist(len(self.walls))]
        expand_history(snap["hist"], self._hist[0])
        expand_history(snap["whist"], self._whist[0])
        self._csr_cache = None
        self._invalidate_records()
        self._update_mass()
        self._set_build_reference()
        self._build_pos = snap["build_pos"].copy()
        self._build_h = snap["build_h"].copy()
        self._build_hinv = np.linalg.inv(self._build_h)
        for w, (p, v, tf) in zip(self.walls, snap["walls"]):
            w.point, w.velocity, w.target_force = p.copy(), v.copy(), tf
        self._update_mass()
        self._forces_valid = False
        self._forces_evaluated = False

    def state_arrays(self) -> dict:
        """The snapshot as a flat dict of numpy arrays (for checkpoints of many cells)."""
        snap = self.snapshot()
        arrays = {f"state.{f.name}": getattr(snap["state"], f.name) for f in fields(State)}
        for k in ("h", "L", "L_last", "build_pos", "build_h"):
            arrays[k] = snap[k]
        for n, a in zip(("pi", "pj", "ps"), snap["pairs"]):
            arrays[f"pairs.{n}"] = a
        for name in ("hist", "whist"):
            for k, v in snap[name].items():
                arrays[f"{name}.{k}"] = v
        arrays["scalars"] = np.array(
            [snap["time"], snap["step_count"], snap["dt"], snap["pair_capacity"], snap["wall_capacity"]],
            dtype=np.float64,
        )
        walls = snap["walls"]
        dim = self.state.dim
        arrays["walls.point"] = np.array([w[0] for w in walls]).reshape(len(walls), dim)
        arrays["walls.velocity"] = np.array([w[1] for w in walls]).reshape(len(walls), dim)
        arrays["walls.target"] = np.array([np.nan if w[2] is None else w[2] for w in walls], dtype=np.float64)
        return arrays

    def load_state_arrays(self, data: dict):
        """Inverse of :meth:`state_arrays` (same grains and walls). Also reads the arrays of
        files from before issue 14, which held both history buffers in full (hist0.*, hist1.*:
        the first is the current one)."""
        sc = np.asarray(data["scalars"])

        def hist(name):
            if f"{name}.slot" in data:
                return {k: np.array(data[f"{name}.{k}"]) for k in ("slot", "n", "key", "ft")}
            return compact_history({k: np.array(data[f"{name}0.{k}"]) for k in ("n", "key", "ft")})

        snap = {
            "state": State(**{f.name: np.array(data[f"state.{f.name}"]) for f in fields(State)}),
            "time": float(sc[0]),
            "step_count": int(sc[1]),
            "dt": float(sc[2]),
            "pair_capacity": int(sc[3]),
            "wall_capacity": int(sc[4]),
            "h": np.array(data["h"]),
            "L": np.array(data["L"]),
            # files from before issue 12 have no L_last: their force evaluations used L
            "L_last": np.array(data["L_last"] if "L_last" in data else data["L"]),
            "pairs": (np.array(data["pairs.pi"]), np.array(data["pairs.pj"]), np.array(data["pairs.ps"])),
            "hist": hist("hist"),
            "whist": hist("whist"),
            "build_pos": np.array(data["build_pos"]),
            "build_h": np.array(data["build_h"]),
            "walls": [
                (np.array(p), np.array(v), None if not np.isfinite(t) else float(t))
                for p, v, t in zip(data["walls.point"], data["walls.velocity"], data["walls.target"])
            ],
        }
        self.restore(snap)

    def save(self, path):
        """Write the whole simulation (bank, state, history, knobs) to one .npz, atomically."""
        files.save(self, path)

    @classmethod
    def load(cls, path) -> Simulation:
        """A simulation saved by :meth:`save`."""
        return files.load(cls, path)
