"""A tiny 3D FE² triaxial test: sphere RVEs at the Gauss points of a tetrahedral box.

A 1 x 2 x 1 (cm) specimen of P1 tetrahedra (one Gauss point, one RVE of spheres, per cell) is
confined by a constant pressure on its four lateral faces and compressed by a smooth top platen.
Every RVE starts from the same consolidated periodic packing (``variation = "none"``).

The documented number: the platen stress ratio (s1 - s3)/(s1 + s3) at the end, asserted to be
between 0 and 1 at smoke size (FEMDEM_SMOKE=1: one cell layer, 2 load steps, 20 spheres).
"""

from __future__ import annotations

import os
import sys

import numpy as np


def setup(smoke: bool | None = None, out_dir: str = "results/fe2_triaxial_3d") -> dict:
    smoke = os.environ.get("FEMDEM_SMOKE") == "1" if smoke is None else smoke
    p = 1.0e4
    dem = {
        "model": "dem",
        "n_grains": 20 if smoke else 40,
        "d_min": 0.8e-3,
        "d_max": 1.2e-3,
        "density": 2650.0,
        "kn": 2.0e3,
        "kt": 2.0e3,
        "mu": 0.5,
        "pressure": p,
        "compaction_mu": 0.1,
        "steps_per_increment": 30 if smoke else 60,
        "relax": True,
        "unbalanced_tol": 0.02,
    }
    bcs = [
        {"type": "platen", "side": "bottom", "displacement": 0.0},
        {
            "type": "displacement",
            "where": {"type": "ball", "center": [0.0, 0.0, 0.0], "radius": 1e-9},
            "nodes": True,
            "value": {"x": 0.0, "z": 0.0},
        },
        {
            "type": "displacement",
            "where": {"type": "ball", "center": [0.01, 0.0, 0.0], "radius": 1e-9},
            "nodes": True,
            "value": {"z": 0.0},
        },
        {"type": "platen", "side": "top", "displacement": -2.0e-4},
    ]
    for side in ("left", "right", "front", "back"):
        bcs.append({"type": "pressure", "side": side, "value": p, "schedule": "constant"})
    return {
        "scene": {"name": "fe2_triaxial_3d"},
        "mesh": {
            "kind": "box",
            "min": [0.0, 0.0, 0.0],
            "max": [0.01, 0.02, 0.01],
            "cells": [1, 1, 1] if smoke else [1, 2, 1],
            "cell_type": "tetrahedron",
        },
        "materials": {"sand": dem},
        "bcs": bcs,
        "load": {"steps": 2 if smoke else 6, "final": 0.5 if smoke else 1.0},
        "solver": {"degree": 1, "rtol": 2e-2, "max_iterations": 15},
        "output": {"dir": out_dir, "reactions": ["top"]},
    }


def run(scene: dict, progress: bool = True) -> dict:
    from femdem.solver import run_scene

    res = run_scene(scene, progress=progress)
    area = (scene["mesh"]["max"][0] - scene["mesh"]["min"][0]) * (
        scene["mesh"]["max"][2] - scene["mesh"]["min"][2]
    )
    s1 = -res.reaction("top", "y") / area
    p = scene["materials"]["sand"]["pressure"]
    ratio = (s1 - p) / (s1 + p)
    return {"result": res, "stress_ratio": ratio, "final_stress_ratio": float(ratio[-1])}


if __name__ == "__main__":
    out = run(setup())
    print(f"final (s1-s3)/(s1+s3) = {out['final_stress_ratio']:.3f}; reactions: {out['result'].csv_path}")
    sys.exit(0 if np.isfinite(out["final_stress_ratio"]) else 1)
