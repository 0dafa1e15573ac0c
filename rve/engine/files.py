"""A whole simulation in one .npz file (bank, state, history, knobs), written atomically
(:func:`rve.util.files.atomic_savez`, the one atomic writer)."""

from __future__ import annotations

import json
import os
from dataclasses import fields

import numpy as np

from ..template import TemplateBank
from ..util.files import atomic_savez
from .laws import ContactLaw
from .state import PeriodicCell, State
from .walls import Wall

FORMAT_VERSION = 1

_BANK_FIELDS = (
    "phi_flat",
    "phi_offset",
    "phi_shape",
    "phi_origin",
    "phi_spacing",
    "node_flat",
    "node_weight_flat",
    "node_offset",
    "node_count",
    "radius",
    "volume",
    "inertia",
    "inertia_inv",
    "is_disc",
    "disc_radius",
)


def save(sim, path):
    """Write ``sim`` (a Simulation) to one .npz, atomically."""
    arrays = sim.state_arrays()
    for k in _BANK_FIELDS:
        arrays[f"bank.{k}"] = getattr(sim.bank, k)
    meta = {
        "format": "femdem-rve-simulation",
        "version": FORMAT_VERSION,
        "dim": sim.state.dim,
        "law": {f.name: getattr(sim.law, f.name) for f in fields(ContactLaw)},
        "periodic": list(sim.cell.periodic),
        "knobs": {
            "local_damping": sim.local_damping,
            "global_damping": sim.global_damping,
            "skin": sim.skin,
            "max_overlap": sim.max_overlap,
            "overlap_ref": sim.overlap_ref,
            "rot_iterations": sim.rot_iterations,
            "gravity": sim.gravity[: sim.state.dim].tolist(),
            "parallel_threshold": sim.parallel_threshold,
        },
        "walls": [
            {
                "point": w.point.tolist(),
                "normal": w.normal.tolist(),
                "velocity": w.velocity.tolist(),
                "target_force": w.target_force,
                "gain": w.gain,
                "kn": w.kn,
                "kt": w.kt,
                "mu": w.mu,
                "name": w.name,
            }
            for w in sim.walls
        ],
    }
    arrays["meta"] = np.frombuffer(json.dumps(meta).encode(), dtype=np.uint8)
    os.makedirs(os.path.dirname(os.path.abspath(os.fspath(path))), exist_ok=True)
    atomic_savez(path, arrays, what="a simulation")


def load(cls, path):
    """The simulation (of class ``cls``) that :func:`save` wrote to ``path``."""
    with np.load(path, allow_pickle=False) as z:
        meta = json.loads(bytes(z["meta"]).decode())
        if meta.get("format") != "femdem-rve-simulation":
            raise ValueError(f"{path}: not a femdem simulation file")
        if meta.get("version") != FORMAT_VERSION:
            raise ValueError(f"{path}: format version {meta.get('version')}; allowed: {FORMAT_VERSION}")
        data = {k: z[k] for k in z.files}
    bank = TemplateBank(
        dim=meta["dim"], templates=(), **{k[5:]: v for k, v in data.items() if k.startswith("bank.")}
    )
    st = State(**{f.name: data[f"state.{f.name}"].copy() for f in fields(State)})
    cell = PeriodicCell(data["h"], data["L"], tuple(meta["periodic"]))
    walls = [
        Wall(
            np.array(w["point"]),
            np.array(w["normal"]),
            velocity=np.array(w["velocity"]),
            target_force=w["target_force"],
            gain=w["gain"],
            kn=w["kn"],
            kt=w["kt"],
            mu=w["mu"],
            name=w["name"],
        )
        for w in meta["walls"]
    ]
    k = meta["knobs"]
    sc = data["scalars"]
    sim = cls(
        bank,
        st,
        ContactLaw(**meta["law"]),
        cell,
        walls,
        dt=float(sc[2]),
        local_damping=k["local_damping"],
        global_damping=k["global_damping"],
        gravity=k["gravity"],
        skin=k["skin"],
        max_overlap=k["max_overlap"],
        overlap_ref=k["overlap_ref"],
        rot_iterations=k["rot_iterations"],
        pair_capacity=int(sc[3]),
        wall_capacity=int(sc[4]),
        parallel_threshold=k["parallel_threshold"],
    )
    sim.load_state_arrays(data)
    return sim
