"""FE² biaxial compression with the linear-elastic material-point model.

This is the macroscale half of the FE² x LS-DEM workflow, run with the linear-elastic stand-in
that obeys the same material-point contract as the DEM model (``femdem.materials.base``). A
plane-strain specimen of width W and height H sits on a smooth bottom platen, is confined by a
lateral pressure p (applied in full from the first step) and compressed by a smooth top platen
that moves down by ``delta`` over the load steps.

With smooth platens the elastic solution is homogeneous: s_xx = -p and, in plane strain
(e_zz = 0), Hooke's law gives e_yy = ((1 - nu^2) s_yy + nu (1 + nu) p) / E. The first step applies
the whole confinement (and a first platen increment); afterwards p is constant, so the axial
stress increment per axial strain increment is the plane-strain modulus

    E' = d s_yy / d e_yy = E / (1 - nu^2).

**The documented number**: the modulus recovered from the top-platen reaction between the first
and the last step, ``(F_top_y[-1] - F_top_y[1]) / W  /  ((u_top_y[-1] - u_top_y[1]) / H)``,
divided by E', is 1 to round-off (|ratio - 1| < 1e-9); ``tests/femdem/test_fe2_example.py``
asserts it.

Run it:  ``python examples/fe2_biaxial_elastic.py`` (plots the reaction curve), or with
``FEMDEM_SMOKE=1`` for the tiny size the test uses; under MPI:
``mpiexec -n 2 python examples/fe2_biaxial_elastic.py``.
"""

from __future__ import annotations

import os

# --- the physical setup ---------------------------------------------------------------------
W, H = 0.05, 0.10  # specimen width and height (m)
E, NU = 50.0e6, 0.3  # Young's modulus (Pa), Poisson ratio
P_CONF = 100.0e3  # confining pressure (Pa)
AXIAL_STRAIN = 0.01  # final axial strain (compression)


def setup(smoke: bool | None = None, out_dir: str | None = None) -> dict:
    """The scene as a dict (the same structure as a scenes/*.toml file)."""
    if smoke is None:
        smoke = os.environ.get("FEMDEM_SMOKE", "0") not in ("", "0")
    cells = [2, 4] if smoke else [20, 40]
    steps = 3 if smoke else 20
    return {
        "scene": {
            "name": "fe2_biaxial_elastic_example",
            "description": "plane-strain biaxial compression, smooth platens",
        },
        "mesh": {
            "kind": "rectangle",
            "min": [0.0, 0.0],
            "max": [W, H],
            "cells": cells,
            "cell_type": "quadrilateral",
        },
        "materials": {"sand": {"model": "linear_elastic", "E": E, "nu": NU}},
        "bcs": [
            # smooth platens: only the normal displacement is prescribed
            {"type": "platen", "side": "bottom", "displacement": 0.0},
            {"type": "platen", "side": "top", "displacement": -AXIAL_STRAIN * H},
            # one pinned node removes the rigid-body translation in x
            {
                "type": "displacement",
                "where": {"type": "ball", "center": [0.0, 0.0], "radius": 1e-9},
                "nodes": True,
                "value": {"x": 0.0},
            },
            # the confining pressure, constant over the whole loading
            {"type": "pressure", "side": "left", "value": P_CONF, "schedule": "constant"},
            {"type": "pressure", "side": "right", "value": P_CONF, "schedule": "constant"},
        ],
        "load": {"steps": steps},
        "solver": {"degree": 1, "tangent": "full", "rtol": 1e-10},
        "output": {
            "dir": out_dir or "results/fe2_biaxial_elastic_example",
            "reactions": ["top", "bottom"],
            "fields": not smoke,
        },
    }


def run(scene: dict | None = None, progress: bool = False) -> dict:
    """Solve and return the reaction history and the documented number."""
    from femdem.solver import run_scene

    scene = scene or setup()
    res = run_scene(scene, progress=progress)
    F = res.reaction("top", "y")
    u = res.displacement("top", "y")
    secant = ((F[-1] - F[1]) / W) / ((u[-1] - u[1]) / H)
    e_plane = E / (1.0 - NU**2)
    return {"result": res, "axial_strain": -u / H, "axial_stress": -F / W, "modulus_ratio": secant / e_plane}


if __name__ == "__main__":
    out = run(progress=True)
    from femdem._fenics import MPI

    if MPI.COMM_WORLD.rank == 0:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        print(f"secant modulus / E' = {out['modulus_ratio']:.12f}  (expected 1)")
        fig, ax = plt.subplots(figsize=(5, 3.6))
        ax.plot(100 * out["axial_strain"], out["axial_stress"] / 1e3, "o-")
        ax.set_xlabel("axial strain (%)")
        ax.set_ylabel("axial stress (kPa)")
        ax.set_title("FE² biaxial compression (linear elastic)")
        fig.tight_layout()
        path = os.path.join(out["result"].output_dir, "stress_strain.png")
        fig.savefig(path, dpi=120)
        print(f"wrote {path}")
