"""Isotropic linear elasticity at material points (plane strain in 2D).

Stress ``s = s0 + D (e_c + de)`` with the committed strain ``e_c`` and the isotropic stiffness in
Voigt form (engineering shear), Lame ``lam = E nu / ((1 + nu)(1 - 2 nu))``, ``mu = E / (2 (1 + nu))``:

    3D:  D = lam 1 1^T + mu diag(2, 2, 2, 1, 1, 1)   on [xx, yy, zz, 2yz, 2xz, 2xy]
    2D (plane strain, e_zz = 0):  D = lam 1 1^T + mu diag(2, 2, 1)   on [xx, yy, 2xy],
    with the out-of-plane stress  s_zz = s0_zz + lam (e_xx + e_yy)  kept as a diagnostic.
"""

from __future__ import annotations

import numpy as np

from ..voigt import voigt_size
from .base import Param, PointContext

__all__ = ["LinearElastic", "isotropic_stiffness"]


def isotropic_stiffness(dim: int, E: float, nu: float) -> np.ndarray:
    """Voigt stiffness (nv, nv); 2D is plane strain."""
    if not (E > 0 and -1.0 < nu < 0.5):
        raise ValueError(f"need E > 0 and -1 < nu < 0.5, got E={E!r}, nu={nu!r}")
    lam = E * nu / ((1.0 + nu) * (1.0 - 2.0 * nu))
    mu = E / (2.0 * (1.0 + nu))
    nv = voigt_size(dim)
    nd = dim  # number of normal components
    d = np.zeros((nv, nv))
    d[:nd, :nd] = lam
    d[np.arange(nd), np.arange(nd)] += 2.0 * mu
    d[np.arange(nd, nv), np.arange(nd, nv)] = mu
    return d


def _check_nu(v):
    return None if -1.0 < v < 0.5 else "a Poisson ratio in (-1, 0.5)"


class LinearElastic:
    """Isotropic linear-elastic material-point model (the reference model of the FE² solver)."""

    PARAMS = (
        Param(
            "E",
            "float",
            check=lambda v: (
                None
                if 0 < v <= 1e20
                else "a Young's modulus > 0 and <= 1e20 (larger ones overflow the linear solver in any "
                "unit system)"
            ),
            doc="Young's modulus",
            unit="Pa",
        ),
        Param("nu", "float", check=_check_nu, doc="Poisson ratio"),
        Param(
            "initial_stress",
            "vector",
            default=None,
            doc="prestress in Voigt order (3 values in 2D plus optional s_zz, 6 in 3D)",
        ),
    )

    def __init__(
        self,
        dim: int,
        n_points: int,
        E: float,
        nu: float,
        initial_stress=None,
        context: PointContext | None = None,
    ):
        self.dim = int(dim)
        self.n_points = int(n_points)
        self.nv = voigt_size(self.dim)
        self.E, self.nu = float(E), float(nu)
        self.D = isotropic_stiffness(self.dim, self.E, self.nu)
        self.lam = self.E * self.nu / ((1 + self.nu) * (1 - 2 * self.nu))
        s0 = np.zeros(self.nv)
        s0_zz = 0.0
        if initial_stress is not None:
            s0v = np.asarray(initial_stress, dtype=float)
            allowed = (self.nv, self.nv + 1) if self.dim == 2 else (self.nv,)
            if s0v.shape not in [(n,) for n in allowed]:
                raise ValueError(
                    f"initial_stress = {initial_stress!r}: expected {' or '.join(map(str, allowed))} values"
                )
            s0 = s0v[: self.nv]
            s0_zz = float(s0v[self.nv]) if s0v.size > self.nv else 0.0
        self.s0 = s0
        self.s0_zz = s0_zz
        self.strain = np.zeros((self.n_points, self.nv))  # committed total strain
        self._trial: np.ndarray | None = None

    # -- contract ----------------------------------------------------------------------------
    def update(self, strain_increment):
        de = np.asarray(strain_increment, dtype=float)
        if de.shape != (self.n_points, self.nv):
            raise ValueError(f"strain_increment has shape {de.shape}, expected {(self.n_points, self.nv)}")
        eps = self.strain + de
        self._trial = eps
        stress = self.s0 + eps @ self.D.T
        tangent = np.broadcast_to(self.D, (self.n_points, self.nv, self.nv)).copy()
        return stress, tangent

    def commit(self):
        if self._trial is not None:
            self.strain = self._trial
        self._trial = None

    def rollback(self):
        self._trial = None

    def state_dict(self):
        return {"strain": self.strain.copy()}

    def load_state_dict(self, d):
        s = np.asarray(d["strain"], dtype=float)
        if s.shape != self.strain.shape:
            raise ValueError(f"state 'strain' has shape {s.shape}, expected {self.strain.shape}")
        self.strain = s.copy()
        self._trial = None

    def diagnostics(self):
        s = self.s0 + self.strain @ self.D.T
        if self.dim == 2:
            szz = self.s0_zz + self.lam * (self.strain[:, 0] + self.strain[:, 1])
            full = [s[:, 0], s[:, 1], szz, np.zeros_like(szz), np.zeros_like(szz), s[:, 2]]
        else:
            full = [s[:, i] for i in range(6)]
        sxx, syy, szz, syz, sxz, sxy = full
        p = -(sxx + syy + szz) / 3.0
        q = np.sqrt(
            0.5 * ((sxx - syy) ** 2 + (syy - szz) ** 2 + (szz - sxx) ** 2) + 3.0 * (syz**2 + sxz**2 + sxy**2)
        )
        out = {"mean_pressure": p, "von_mises": q}
        if self.dim == 2:
            out["stress_zz"] = szz
        return out
