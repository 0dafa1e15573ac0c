"""Homogenization: stress from contacts and branch vectors (thesis Eq. 2.1), contact tangent.

Conventions used throughout femdem:

* Stress is tension-positive (continuum mechanics). The thesis writes Eq. 2.1 as
  ``<sigma> = (1/V) sum_c d^c (x) f^c`` with compression positive; with ``f^c`` the force on the
  grain j at the end of the branch vector ``d^c`` (from i to j) a compressive contact pushes j
  along +d, so here ``sigma_ij = -(1/V) sum_c d_i f_j``.
* Voigt order (:mod:`rve.util.voigt`, the one convention of both packages), 2D: (xx, yy, xy);
  3D: (xx, yy, zz, yz, xz, xy). Strain vectors carry the engineering shear strains
  (2 eps_xy, ...); stress vectors the tensor components.
"""

from __future__ import annotations

import numpy as np

from .engine.step import stiffness_sum
from .util.voigt import (  # noqa: F401  (the one Voigt convention; these names stay importable here)
    VOIGT,
    n_voigt,
    strain_to_tensor,
    stress_voigt_to_tensor,
    tensor_to_strain_voigt,
    tensor_to_stress_voigt,
)


def contact_stress(branch, force, volume) -> np.ndarray:
    """Full (possibly asymmetric) stress tensor -(1/V) sum d (x) f (Eq. 2.1, tension positive)."""
    if branch.shape[0] == 0:
        return np.zeros((branch.shape[1], branch.shape[1]))
    return -np.einsum("ci,cj->ij", branch, force) / volume


def stress_asymmetry(sigma) -> float:
    """|skew(sigma)| / |sym(sigma)| (0 for a packing in rotational equilibrium)."""
    sym = 0.5 * (sigma + sigma.T)
    skw = 0.5 * (sigma - sigma.T)
    ns = np.linalg.norm(sym)
    return float(np.linalg.norm(skw) / ns) if ns > 0 else 0.0


def contact_tangent(branch, normal, kn, kt, volume) -> np.ndarray:
    """Voigt tangent (nv, nv) from contact stiffnesses under affine deformation.

    For a uniform strain increment the relative displacement at a contact is ``de d``; the force
    on j changes by ``-K de d`` with ``K = kn n (x) n + kt (I - n (x) n)``, so
    ``C_ijkl = (1/V) sum_c d_i K_jk d_l``, symmetrized in (i, j) and (k, l). ``kt`` is what the
    caller counts: the non-sliding tangential stiffness (default) or all of it (YADE's version).
    Particle rotations and non-affine relaxation are ignored (an upper bound).
    """
    dim = branch.shape[1]
    if branch.shape[0] == 0:
        return np.zeros((n_voigt(dim), n_voigt(dim)))
    C = stiffness_sum(
        np.ascontiguousarray(branch, dtype=np.float64),
        np.ascontiguousarray(normal, dtype=np.float64),
        np.ascontiguousarray(kn, dtype=np.float64),
        np.ascontiguousarray(kt, dtype=np.float64),
    )
    return tangent_from_sum(C, volume)


def tangent_from_sum(C, volume) -> np.ndarray:
    """The Voigt tangent of :func:`contact_tangent` from its sum C_ijkl = sum_c d_i K_jk d_l
    (rve.engine.step.stiffness_sum, or Simulation.contact_stiffness_sum without a contact list)."""
    dim = C.shape[0]
    nv = n_voigt(dim)
    C = C / volume
    C = 0.25 * (C + C.transpose(1, 0, 2, 3) + C.transpose(0, 1, 3, 2) + C.transpose(1, 0, 3, 2))
    idx = VOIGT[dim]
    D = np.empty((nv, nv))
    for a, (i, j) in enumerate(idx):
        for b, (k, l) in enumerate(idx):
            D[a, b] = C[i, j, k, l]  # engineering shear strain: C_ijkl eps_kl sums both (k,l),(l,k)
    return D


def fabric_tensor(normal) -> np.ndarray:
    """Fabric tensor (1/Nc) sum n (x) n and its deviatoric anisotropy."""
    if normal.shape[0] == 0:
        return np.zeros((normal.shape[1], normal.shape[1]))
    return np.einsum("ci,cj->ij", normal, normal) / normal.shape[0]


def invariants(sigma) -> dict:
    """Mean pressure p (compression positive), deviatoric q, principal stresses, mobilized friction.

    2D: p = -(s1 + s2)/2, q = tau_max = (s_major - s_minor)/2 in compression terms, and
    sin(Phi) = (L1 - L2)/(L1 + L2) (thesis Eq. 2.2) with L the compressive principal stresses.
    3D: p = -tr/3, q = sqrt(3 J2), sin(Phi) = (L1 - L3)/(L1 + L3) (Mohr-Coulomb).
    """
    dim = sigma.shape[0]
    sym = 0.5 * (sigma + sigma.T)
    lam = np.sort(-np.linalg.eigvalsh(sym))[::-1]  # compressive principal stresses, largest first
    p = float(lam.mean())
    if dim == 2:
        q = 0.5 * float(lam[0] - lam[-1])
    else:
        dev = sym - np.trace(sym) / 3 * np.eye(3)
        q = float(np.sqrt(1.5 * np.sum(dev * dev)))
    den = lam[0] + lam[-1]
    sphi = float((lam[0] - lam[-1]) / den) if den > 0 else 0.0
    phi = float(np.degrees(np.arcsin(np.clip(sphi, 0.0, 1.0))))
    return {"p": p, "q": q, "principal": lam, "friction_angle": phi}
