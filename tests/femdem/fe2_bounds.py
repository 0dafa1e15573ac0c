"""Bounds derived on paper for the smoke runs of the FE² examples.

Platen stiffness (minimum potential energy). Under a smooth platen that prescribes the axial
displacement, with the lateral stresses held constant, the incremental work of a step is
F da / 2 = min over admissible fields of (1/2) int de : C(x) : de. A homogeneous strain with the
axial component da / L and the other components free is admissible, so the specimen's axial
modulus is at most 1 / (Cbar^-1)_aa, Cbar the volume mean of the points' tangents. The ``dem``
model's initial tangent is the affine (contact) stiffness of the packing, itself an upper bound
of its incremental stiffness (sliding and rearrangement only lower it), so

    0 < (s_a(step 1) - s_a(step 0)) / e_a(step 1) <= 1 / (Cbar_0^-1)_aa.

A wrong Voigt factor, a reaction off by a factor or a stress that does not follow the strain
breaks it.
"""

import numpy as np


def axial_modulus_bound(solver, axis: int = 1) -> float:
    pb = solver.problem
    nv = pb.nv
    C0 = pb.C_0.reshape(-1, nv, nv)[pb.q_blocks.ravel()]  # owned points, cell-major
    w = pb.qp_weights.ravel()
    wsum = pb.comm.allreduce(float(w.sum()))
    cbar = pb.comm.allreduce(np.einsum("q,qij->ij", w, C0)) / wsum
    return 1.0 / np.linalg.inv(cbar)[axis, axis]


def platen_series(history, scene, side="top", axis=1):
    """(axial stress, axial strain) per step, compression positive, for a max-side platen."""
    lo, hi = np.asarray(scene["mesh"]["min"], float), np.asarray(scene["mesh"]["max"], float)
    ext = hi - lo
    section = float(np.prod([ext[k] for k in range(len(ext)) if k != axis]))
    c = "xyz"[axis]
    s = np.array([-r[f"F_{side}_{c}"] for r in history]) / section
    e = np.array([-r[f"u_{side}_{c}"] for r in history]) / ext[axis]
    return s, e
