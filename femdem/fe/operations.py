"""What the two macro drivers ask of an FE² problem, as mixins of :class:`femdem.fe.problem.FE2Problem`.

- :class:`NewtonOperations`: the steps of one Newton increment (:func:`femdem.newton.solve_increment`):
  begin an increment at a load factor from the committed state, solve a correction (with the
  first iterate's trust region), set an iterate, assemble the iterate's tangent, the right-hand
  side and the residual norm;
- :class:`RelaxationOperations`: those of a dynamic-relaxation macro step
  (:mod:`femdem.relaxation`): the committed tangent and its absolute row sums (the lumped mass),
  an explicit advance of the displacement, the reference force.

Both work on the problem's spaces, vectors and linear solver (``u``, ``u_c``, ``R``, ``b``,
``dx_vec``, ``A``, ``ksp``, ``bcs``, ``boundary``, ...) and its assembly helpers.
"""

from __future__ import annotations

import numpy as np

from .._fenics import fem
from ..newton import trust_scale

__all__ = ["NewtonOperations", "RelaxationOperations"]


class NewtonOperations:
    """The operations of a Newton increment (femdem.newton.solve_increment)."""

    def begin_increment(self, lam_new: float, assemble: bool) -> tuple[float, float, float]:
        """Set the load to ``lam_new`` from the committed state, assemble the committed tangent
        (``assemble``), the residual and the lifted right-hand side. Returns (||b_free||,
        ||f_int||, ||f_ext|| or 0) for F_ref."""
        self.boundary.set_load(lam_new)
        if self.boundary.has_neumann:
            self.boundary.assemble_external(self.f_ext)
        self._restore_committed()
        self.last_deps = np.zeros((self.n_cells * self.nqp, self.nv))
        if assemble:
            self.C_mat.x.array[:] = self.C_c
            self._assemble_matrix()
        self._assemble_residual()
        self._rhs(with_lifting=True)
        r0 = self._norm_free(self.b)
        return r0, self.f_int.norm(), self.f_ext.norm() if self.boundary.has_neumann else 0.0

    def solve_correction(self) -> int:
        """dx <- K^-1 b; returns the KSP converged reason (< 0: failed)."""
        self.ksp.solve(self.b, self.dx_vec)
        return self.ksp.getConvergedReason()

    def assemble_tangent(self):
        """K <- the tangent of the current iterate."""
        self.C_mat.x.array[:] = self.C.x.array
        self._assemble_matrix()

    def rhs(self, with_lifting: bool):
        self._rhs(with_lifting)

    def residual_norm(self) -> float:
        """||R|| over the free dofs (all ranks)."""
        return self._norm_free(self.R)

    def u_copy(self) -> np.ndarray:
        return self.u.x.array.copy()

    def set_u(self, u: np.ndarray):
        self.u.x.array[:] = u

    def limit_first_correction(self, max_strain_correction: float) -> int:
        """Trust region for the first iterate, whose correction dx = dx_L + dx_R carries the
        Dirichlet lifting dx_L (applied whole: the BCs must hold) and the correction dx_R of the
        committed state's out-of-balance force (scaled so that no point's strain changes by more
        than max_strain_correction). Rewrites self.dx_vec; u is the committed u on entry.
        Returns 1 when it shortened the correction, else 0."""
        if self._bR is None:
            self._bR = self.b.duplicate()
            self._dxR = self.dx_vec.duplicate()
        self.R.copy(self._bR)
        fem.petsc.set_bc(self._bR, self.bcs, x0=self.u.x.petsc_vec, alpha=0.0)
        self.ksp.solve(self._bR, self._dxR)
        if self.ksp.getConvergedReason() < 0:
            return 0
        u0 = self.u.x.array.copy()
        self.u.x.petsc_vec.axpy(-1.0, self._dxR)
        self.u.x.scatter_forward()
        big = self.max_abs(self.strain_increments())
        self.u.x.array[:] = u0
        alpha = trust_scale(big, max_strain_correction)
        if alpha is not None:
            # dx <- dx - (1 - alpha) dx_R
            self.dx_vec.axpy(-(1.0 - alpha), self._dxR)
            return 1
        return 0

    def set_iterate(self, u_prev, alpha: float):
        """u <- u_prev - alpha dx (u_prev None: the current u)."""
        if u_prev is not None:
            self.u.x.array[:] = u_prev
        self.u.x.petsc_vec.axpy(-alpha, self.dx_vec)
        self.u.x.scatter_forward()


class RelaxationOperations:
    """The operations of a dynamic-relaxation macro step (femdem.relaxation)."""

    def assemble_committed_tangent(self):
        """K <- the committed tangent."""
        self.C_mat.x.array[:] = self.C_c
        self._assemble_matrix()

    def tangent_abs_row_sums(self) -> np.ndarray:
        """sum_j |K_ij| of the owned rows of the assembled K (Dirichlet rows and columns are
        zeroed in K, so a free row sums over the free-free block)."""
        indptr, _, data = self.A.getValuesCSR()
        c = np.concatenate([[0.0], np.cumsum(np.abs(data))])
        sums = c[indptr[1:]] - c[indptr[:-1]]
        n = self.n_owned_dofs
        if sums.size != n:
            raise RuntimeError(f"tangent matrix has {sums.size} owned rows, expected {n}")
        return sums

    def advance(self, v: np.ndarray, lam: float):
        """u <- u + v on the free owned dofs and u <- g(lam) on the Dirichlet dofs; f_ext(lam)."""
        self.boundary.set_load(lam)
        if self.boundary.has_neumann:
            self.boundary.assemble_external(self.f_ext)
        n = self.n_owned_dofs
        owned = self.u.x.array[:n]
        owned[self.free] += v[self.free]
        fem.petsc.set_bc(self.u.x.petsc_vec, self.bcs)
        self.u.x.scatter_forward()

    def boundary_predictor(self, lam0: float, lam1: float) -> np.ndarray | None:
        """The committed tangent's displacement answer to the load increment lam0 -> lam1 (its
        Dirichlet lifting and traction increment; not the committed out-of-balance force), on the
        owned dofs: K du = f_ext(lam1) - f_ext(lam0) with du = g(lam1) - g(lam0) on the Dirichlet
        dofs. None when the linear solve fails. Leaves the load at lam0, R and u as they were;
        K must be the assembled committed tangent."""
        # two solves, not one of the difference: the documented runs were made so (one solve
        # changes the predictor at round-off, which the DEM amplifies past the peak)
        n = self.n_owned_dofs
        self.residual_at(lam1)  # R1 = f_int - f_ext(lam1); the BC rows lifted to u - g(lam1)
        self._rhs(with_lifting=True)
        self.ksp.solve(self.b, self.dx_vec)
        ok = self.ksp.getConvergedReason() >= 0
        d1 = self.dx_vec.array_r[:n].copy()
        self.residual_at(lam0)  # the same at lam0: the difference is the increment's answer alone
        self._rhs(with_lifting=True)
        self.ksp.solve(self.b, self.dx_vec)
        ok = ok and self.ksp.getConvergedReason() >= 0
        d0 = self.dx_vec.array_r[:n]
        return (d0 - d1) if ok else None  # u <- u - dx: the increment of u is dx(lam0) - dx(lam1)

    def reference_force(self) -> float:
        """max(||f_int||, ||f_ext||) of the current state."""
        return max(self.f_int.norm(), self.f_ext.norm() if self.boundary.has_neumann else 0.0)
