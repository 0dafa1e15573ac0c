"""The FE² problem on one communicator: spaces, forms, residual, strain increments, commit/rollback.

Plane strain in 2D, or 3D. Find u with u = g(lambda) on Gamma_D such that for all v,

    R(u; v) = int_Omega sigma(eps(u)) : eps(v) dx - sum_k int_{Gamma_k} t_k(lambda) . v ds = 0,

with ``sigma`` returned by the material-point model of each region at the Gauss points. In Voigt
form (:mod:`femdem.voigt`) ``sigma : eps(v) = sigma_v . B v`` and the consistent Jacobian is

    J(u; du, v) = int_Omega (D_q B du) . (B v) dx,       D_q = d sigma_v / d eps_v at the points.

Stress ``sigma_q`` and tangent ``D_q`` live in quadrature spaces (``basix.ufl.quadrature_element``)
whose points are exactly the integration points of ``dx`` (degree ``quadrature_degree``); the
strain increment at the points is evaluated with ``fem.Expression(B (u - u_c), points)`` on the
rank's owned cells only.

:class:`FE2Problem` owns these objects and the committed state (u_c, sigma_c, D_c, D_0); it
offers the operations a Newton increment (:mod:`femdem.newton`) needs: begin an increment at a
load factor, solve a correction, set an iterate, evaluate the models at it, the residual norm,
commit and roll back. The load stepping is :mod:`femdem.solver`.
"""

from __future__ import annotations

import math
import time

import numpy as np

from .. import materials as _materials
from .._fenics import MPI, PETSc, basix, fem, ufl
from ..boundary import Boundary, check_bc_sizes
from ..materials.base import PointContext, Region, check_response
from ..meshing import bounding_geometry, build_mesh, cell_mask
from ..scene import Scene, SolverOptions
from ..validate import SceneError
from ..voigt import voigt_size

__all__ = ["FE2Problem", "strain_voigt", "default_quadrature_degree"]


def strain_voigt(u, dim: int):
    """UFL Voigt strain of ``u`` (engineering shear), ordering of :mod:`femdem.voigt`."""
    e = ufl.sym(ufl.grad(u))
    if dim == 2:
        return ufl.as_vector([e[0, 0], e[1, 1], 2 * e[0, 1]])
    return ufl.as_vector([e[0, 0], e[1, 1], e[2, 2], 2 * e[1, 2], 2 * e[0, 2], 2 * e[0, 1]])


def default_quadrature_degree(degree: int, simplex: bool) -> int:
    """2 (p - 1) on simplices (exact stiffness on affine cells), 2 p on quads/hexes."""
    return 2 * (degree - 1) if simplex else 2 * degree


class FE2Problem:
    """Mesh, spaces, regions (their models created through the registry), BCs, forms and the
    linear solver of one scene on one communicator, with the committed state."""

    def __init__(self, scene: Scene, comm=None):
        self.scene = scene
        self.comm = comm if comm is not None else MPI.COMM_WORLD
        self.opts: SolverOptions = scene.solver
        t0 = time.perf_counter()
        self.msh = build_mesh(scene.mesh, self.comm)
        msh = self.msh
        self.dim = dim = msh.geometry.dim
        if msh.topology.dim != dim:
            raise ValueError(f"mesh: topological dimension {msh.topology.dim} != geometric {dim}")
        self.nv = nv = voigt_size(dim)
        self.geo = bounding_geometry(msh, scene.mesh.tolerance)
        check_bc_sizes(scene.bcs, self.geo)
        tdim = msh.topology.dim
        self.n_cells = msh.topology.index_map(tdim).size_local
        self.owned_cells = np.arange(self.n_cells, dtype=np.int32)

        # -- spaces ---------------------------------------------------------------------------
        cell = msh.basix_cell()
        simplex = cell in (basix.CellType.triangle, basix.CellType.tetrahedron)
        self.qdeg = (
            self.opts.quadrature_degree
            if self.opts.quadrature_degree is not None
            else default_quadrature_degree(self.opts.degree, simplex)
        )
        pts, wts = basix.make_quadrature(cell, self.qdeg)
        self.q_points, self.q_weights = pts, wts
        self.nqp = nqp = pts.shape[0]
        self.V = fem.functionspace(msh, ("Lagrange", self.opts.degree, (dim,)))
        qe_s = basix.ufl.quadrature_element(cell, value_shape=(nv,), points=pts, weights=wts)
        qe_t = basix.ufl.quadrature_element(cell, value_shape=(nv, nv), points=pts, weights=wts)
        self.Qs = fem.functionspace(msh, qe_s)
        self.Qt = fem.functionspace(msh, qe_t)
        self.u = fem.Function(self.V, name="displacement")
        self.u_c = fem.Function(self.V, name="u_committed")
        self.du = fem.Function(self.V, name="du")
        self.sig = fem.Function(self.Qs, name="stress_q")
        self.C = fem.Function(self.Qt, name="tangent_q")
        self.C_mat = fem.Function(self.Qt, name="tangent_matrix_q")
        self.q_blocks = self.Qs.dofmap.list[: self.n_cells].astype(np.int64)  # (cells, nqp)
        if not np.array_equal(self.q_blocks, self.Qt.dofmap.list[: self.n_cells]):
            raise RuntimeError("stress and tangent quadrature spaces number points differently")
        if self.q_blocks.size and self.q_blocks.max() >= self.Qs.dofmap.index_map.size_local:
            raise RuntimeError("owned cells reference ghost quadrature points")

        # -- Gauss point geometry (owned cells) ----------------------------------------------
        x_expr = fem.Expression(ufl.SpatialCoordinate(msh), pts)
        j_expr = fem.Expression(abs(ufl.JacobianDeterminant(msh)), pts)
        xq = x_expr.eval(msh, self.owned_cells).reshape(self.n_cells, nqp, dim)
        detj = j_expr.eval(msh, self.owned_cells).reshape(self.n_cells, nqp)
        self.qp_weights = detj * wts[None, :]  # (cells, nqp)
        self.cell_volume = self.qp_weights.sum(axis=1)
        self.qp_coords = np.zeros((self.n_cells, nqp, 3))
        self.qp_coords[:, :, :dim] = xq
        self._deps_expr = fem.Expression(strain_voigt(self.du, dim), pts)
        self._eps_expr = fem.Expression(strain_voigt(self.u, dim), pts)
        self.nonlocal_avg = None  # solver.nonlocal_length > 0: the average of the strain increments
        if self.opts.nonlocal_length > 0:
            from .nonlocal_average import NonlocalAverage

            orig = np.asarray(msh.topology.original_cell_index[: self.n_cells], dtype=np.int64)
            gids = (orig[:, None] * nqp + np.arange(nqp)[None, :]).ravel()
            self.nonlocal_avg = NonlocalAverage(
                xq.reshape(-1, dim), self.qp_weights.ravel(), gids, self.opts.nonlocal_length, self.comm
            )

        # -- regions and models ---------------------------------------------------------------
        self.regions = self._build_regions()

        # -- boundary conditions, forms, linear algebra ---------------------------------------
        self.boundary = Boundary(self.V, scene.bcs, self.geo)
        self.bcs = self.boundary.bcs
        v = ufl.TestFunction(self.V)
        w = ufl.TrialFunction(self.V)
        md = {"quadrature_degree": self.qdeg, "quadrature_scheme": "default"}
        dxq = ufl.Measure("dx", domain=msh, metadata=md)
        self.L_int = fem.form(ufl.inner(self.sig, strain_voigt(v, dim)) * dxq)
        self.a_form = fem.form(
            ufl.inner(ufl.dot(self.C_mat, strain_voigt(w, dim)), strain_voigt(v, dim)) * dxq
        )
        self.A = fem.petsc.create_matrix(self.a_form)
        self.f_int = fem.petsc.create_vector(self.V)
        self.f_ext = fem.petsc.create_vector(self.V)
        self.R = fem.petsc.create_vector(self.V)
        self.b = fem.petsc.create_vector(self.V)
        self.lift = fem.petsc.create_vector(self.V)
        self.dx_vec = fem.petsc.create_vector(self.V)
        self.free = self.boundary.free_mask()
        self.ksp = self._make_ksp()
        self.n_owned_dofs = self.V.dofmap.index_map.size_local * self.V.dofmap.index_map_bs

        # -- committed state ------------------------------------------------------------------
        self._bR = self._dxR = None  # work vectors of the first-iterate trust region
        self.last_deps = None  # strain increments of the last evaluated iterate
        self.sig_c = self.sig.x.array.copy()
        self.C_c = self.C.x.array.copy()
        self.C_0 = self.C.x.array.copy()
        self.t_setup = time.perf_counter() - t0

    # ---------------------------------------------------------------------------------------
    # setup helpers
    # ---------------------------------------------------------------------------------------
    def _build_regions(self) -> list[Region]:
        msh, nqp = self.msh, self.nqp
        tdim = msh.topology.dim
        from .._fenics import mesh as _mesh

        mids = _mesh.compute_midpoints(msh, tdim, self.owned_cells)  # (cells, 3)
        self.cell_centroids = mids[:, : msh.geometry.dim].copy()  # owned cells' midpoints (post-processing)
        owner = -np.ones(self.n_cells, dtype=np.int64)
        regions: list[Region] = []
        for k, rs in enumerate(self.scene.regions):
            mask = cell_mask(msh, rs.where, self.geo, self.owned_cells, mids) & (owner < 0)
            owner[mask] = k
        missing = int(np.count_nonzero(owner < 0))
        missing_total = self.comm.allreduce(missing)
        if missing_total:
            ex = mids[owner < 0][0].tolist() if missing else None
            exs = [e for e in self.comm.allgather(ex) if e is not None]
            raise SceneError(
                f"regions: {missing_total} cells belong to no region (e.g. the cell "
                f'at {exs[0]}); add a last region with where = {{type = "all"}}'
            )
        orig = np.asarray(msh.topology.original_cell_index[: self.n_cells], dtype=np.int64)
        for k, rs in enumerate(self.scene.regions):
            cells = np.flatnonzero(owner == k).astype(np.int32)
            mat = self.scene.materials[rs.material]
            reg = Region(rs.name, rs.where, rs.material, dict(mat.params), mat.model)
            reg.cells = cells
            reg.point_blocks = self.q_blocks[cells].ravel()
            reg.local_points = (cells[:, None].astype(np.int64) * nqp + np.arange(nqp)[None, :]).ravel()
            gids = (orig[cells][:, None] * nqp + np.arange(nqp)[None, :]).ravel()
            ctx = PointContext(
                rs.name,
                self.qp_coords[cells].reshape(-1, 3),
                self.qp_weights[cells].ravel(),
                gids,
                self.comm,
                nqp,
            )
            reg.model = _materials.create(mat.model, self.dim, reg.n_points, mat.params, ctx)
            if int(getattr(reg.model, "n_points", reg.n_points)) != reg.n_points:
                raise ValueError(
                    f"region {rs.name!r}: model {mat.model!r} reports n_points = "
                    f"{reg.model.n_points}, expected {reg.n_points}"
                )
            regions.append(reg)
        counts = self.comm.allreduce(np.array([r.n_points for r in regions], dtype=np.int64))
        for r, n in zip(regions, counts):
            if n == 0:
                raise SceneError(
                    f"regions: region {r.name!r} contains no cell midpoint; check "
                    f"its `where` predicate ({r.predicate.describe()})"
                )
        return regions

    def _make_ksp(self):
        ksp = PETSc.KSP().create(self.comm)
        ksp.setOperators(self.A)
        prefix = f"femdem_fe2_{id(self)}_"
        ksp.setOptionsPrefix(prefix)
        opts = PETSc.Options()
        defaults = {"ksp_type": "preonly", "pc_type": "lu"}
        if PETSc.Sys.hasExternalPackage("mumps"):
            defaults["pc_factor_mat_solver_type"] = "mumps"
        elif self.comm.size > 1 and PETSc.Sys.hasExternalPackage("superlu_dist"):
            defaults["pc_factor_mat_solver_type"] = "superlu_dist"
        user = dict(self.opts.petsc_options)
        for k, val in {**defaults, **user}.items():
            opts[prefix + k] = val if not isinstance(val, bool) else ("true" if val else "false")
        try:
            ksp.setFromOptions()
            unused = [k for k in user if not k.startswith("mat_") and not opts.used(prefix + k)]
        except PETSc.Error as exc:
            unused, error = None, exc
        for k in {**defaults, **user}:
            del opts[prefix + k]
        if unused is None:
            raise SceneError(
                f"solver.petsc = {user!r}: PETSc refused these options (error {error.ierr}: "
                f"{str(error).strip().splitlines()[-1][:120]}); allowed: valid KSP / PC options "
                f'and values, e.g. ksp_type = "preonly", pc_type = "lu"'
            )
        if unused:
            raise SceneError(
                f"solver.petsc.{unused[0]} = {user[unused[0]]!r}: PETSc did not use this option "
                "(misspelt, or not an option of the chosen solver); allowed: KSP / PC options such "
                "as ksp_type, pc_type, pc_factor_mat_solver_type, ksp_rtol"
            )
        return ksp

    # ---------------------------------------------------------------------------------------
    # linear algebra pieces
    # ---------------------------------------------------------------------------------------
    def _assemble_matrix(self):
        self.A.zeroEntries()
        fem.petsc.assemble_matrix(self.A, self.a_form, bcs=self.bcs)
        self.A.assemble()

    def _assemble_residual(self):
        """R <- f_int(sig) - f_ext (owned entries)."""
        with self.f_int.localForm() as lf:
            lf.set(0.0)
        fem.petsc.assemble_vector(self.f_int, self.L_int)
        self.f_int.ghostUpdate(addv=PETSc.InsertMode.ADD, mode=PETSc.ScatterMode.REVERSE)
        self.f_int.copy(self.R)
        if self.boundary.has_neumann:
            self.R.axpy(-1.0, self.f_ext)

    def _norm_free(self, vec) -> float:
        a = vec.array_r[: self.n_owned_dofs][self.free]
        return math.sqrt(self.comm.allreduce(float(a @ a)))

    def _rhs(self, with_lifting: bool):
        """b <- R with the BC rows set to u - g (lifted on the first iterate)."""
        self.R.copy(self.b)
        if with_lifting:
            with self.lift.localForm() as lf:
                lf.set(0.0)
            fem.petsc.apply_lifting(
                self.lift, [self.a_form], bcs=[self.bcs], x0=[self.u.x.petsc_vec], alpha=-1.0
            )
            self.lift.ghostUpdate(addv=PETSc.InsertMode.ADD, mode=PETSc.ScatterMode.REVERSE)
            self.b.axpy(1.0, self.lift)
        fem.petsc.set_bc(self.b, self.bcs, x0=self.u.x.petsc_vec, alpha=-1.0)

    # ---------------------------------------------------------------------------------------
    # material points
    # ---------------------------------------------------------------------------------------
    def _update_models(self, deps: np.ndarray) -> tuple[bool, str]:
        """deps (cells*nqp, nv) for the owned points; writes sig and C. Returns (finite, who)."""
        nv = self.nv
        sig = self.sig.x.array.reshape(-1, nv)
        C = self.C.x.array.reshape(-1, nv * nv)
        bad = []
        for r in self.regions:
            s, c = r.model.update(np.ascontiguousarray(deps[r.local_points]))
            s, c, fin = check_response(r.name, s, c, r.n_points, nv)
            if not fin:
                why = getattr(r.model, "last_error", "")
                bad.append(f"{r.name} ({why})" if why else r.name)
            sig[r.point_blocks] = s
            C[r.point_blocks] = c.reshape(r.n_points, nv * nv)
        return not bad, ",".join(bad)

    def initial_state(self):
        """Stress/tangent of the committed state of freshly created models (update(0))."""
        zeros = np.zeros((self.n_cells * self.nqp, self.nv))
        ok, who = self._update_models(zeros)
        for r in self.regions:
            r.model.rollback()
        if not self.comm.allreduce(ok, op=MPI.LAND):
            raise ValueError(
                f"the initial state of the material models is not finite "
                f"(regions: {who or 'on another rank'})"
            )
        self.sig.x.scatter_forward()
        self.C.x.scatter_forward()
        self.sig_c = self.sig.x.array.copy()
        self.C_c = self.C.x.array.copy()
        self.C_0 = self.C.x.array.copy()

    def assemble_initial_tangent(self):
        """K <- the tangent of the initial state (solver.tangent = "initial": factorized once)."""
        self.C_mat.x.array[:] = self.C_0
        self._assemble_matrix()

    def residual_at(self, lam: float):
        """R <- f_int(sigma) - f_ext(lam) of the current stress (the recorded initial state)."""
        self.boundary.set_load(lam)
        if self.boundary.has_neumann:
            self.boundary.assemble_external(self.f_ext)
        self._assemble_residual()

    # ---------------------------------------------------------------------------------------
    # the operations of a dynamic-relaxation macro step (femdem.relaxation)
    # ---------------------------------------------------------------------------------------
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
        n = self.n_owned_dofs
        u0 = self.u.x.array.copy()
        self.residual_at(lam1)  # R1 = f_int - f_ext(lam1); the BC rows lifted to u - g(lam1)
        self._rhs(with_lifting=True)
        self.ksp.solve(self.b, self.dx_vec)
        ok = self.ksp.getConvergedReason() >= 0
        d1 = self.dx_vec.array_r[:n].copy()
        self.residual_at(lam0)  # the same at lam0: the difference is the increment's answer alone
        self._rhs(with_lifting=True)
        self.ksp.solve(self.b, self.dx_vec)
        ok = ok and self.ksp.getConvergedReason() >= 0
        d0 = self.dx_vec.array_r[:n].copy()
        self.u.x.array[:] = u0
        return (d0 - d1) if ok else None  # u <- u - dx: the increment of u is dx(lam0) - dx(lam1)

    def reference_force(self) -> float:
        """max(||f_int||, ||f_ext||) of the current state."""
        return max(self.f_int.norm(), self.f_ext.norm() if self.boundary.has_neumann else 0.0)

    def _restore_committed(self):
        self.u.x.array[:] = self.u_c.x.array
        self.sig.x.array[:] = self.sig_c
        self.C.x.array[:] = self.C_c

    # ---------------------------------------------------------------------------------------
    # the operations of a Newton increment (femdem.newton.solve_increment)
    # ---------------------------------------------------------------------------------------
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
        if big > max_strain_correction:
            # dx <- dx - (1 - alpha) dx_R
            self.dx_vec.axpy(-(1.0 - max_strain_correction / big), self._dxR)
            return 1
        return 0

    def set_iterate(self, u_prev, alpha: float):
        """u <- u_prev - alpha dx (u_prev None: the current u)."""
        if u_prev is not None:
            self.u.x.array[:] = u_prev
        self.u.x.petsc_vec.axpy(-alpha, self.dx_vec)
        self.u.x.scatter_forward()

    def max_abs(self, a: np.ndarray) -> float:
        """Largest |entry| of per-rank arrays, over all ranks."""
        return self.comm.allreduce(float(np.max(np.abs(a), initial=0.0)), op=MPI.MAX)

    def strain_increments(self) -> np.ndarray:
        """B (u - u_c) at the owned Gauss points, (points, nv); with solver.nonlocal_length > 0
        its nonlocal average (femdem/fe/nonlocal_average.py; collective)."""
        self.du.x.array[:] = self.u.x.array - self.u_c.x.array
        deps = self._deps_expr.eval(self.msh, self.owned_cells).reshape(-1, self.nv)
        if self.nonlocal_avg is not None:
            deps = self.nonlocal_avg.apply(deps)
        return deps

    def evaluate(self, timers: dict) -> tuple[bool, str]:
        """Strain increment of the current iterate -> models -> residual (self.R)."""
        tf = time.perf_counter()
        deps = self.strain_increments()
        self.last_deps = deps
        timers["fe"] += time.perf_counter() - tf
        tm = time.perf_counter()
        ok, who = self._update_models(deps)
        timers["material"] += time.perf_counter() - tm
        ok = self.comm.allreduce(ok, op=MPI.LAND)
        if ok:
            tf = time.perf_counter()
            self._assemble_residual()
            timers["fe"] += time.perf_counter() - tf
        return ok, who

    def commit(self):
        for r in self.regions:
            r.model.commit()
        self.u_c.x.array[:] = self.u.x.array
        self.sig_c = self.sig.x.array.copy()
        self.C_c = self.C.x.array.copy()

    def rollback(self):
        for r in self.regions:
            r.model.rollback()
        self._restore_committed()

    def cell_fields(self):
        """Voigt cell averages of stress and strain and the diagnostics, owned cells."""
        nv, nc, nqp = self.nv, self.n_cells, self.nqp
        w = self.qp_weights
        vol = np.where(self.cell_volume > 0, self.cell_volume, 1.0)
        sq = self.sig.x.array.reshape(-1, nv)[self.q_blocks]  # (cells, nqp, nv)
        stress = np.einsum("cq,cqv->cv", w, sq) / vol[:, None]
        eq = self._eps_expr.eval(self.msh, self.owned_cells).reshape(nc, nqp, nv)
        strain = np.einsum("cq,cqv->cv", w, eq) / vol[:, None]
        local: dict[str, np.ndarray] = {}
        for r in self.regions:
            d = r.model.diagnostics() or {}
            for key, val in d.items():
                val = np.asarray(val, dtype=float).reshape(-1)
                if val.size != r.n_points:
                    raise ValueError(
                        f"region {r.name!r}: diagnostics()[{key!r}] has {val.size}"
                        f" values, expected {r.n_points}"
                    )
                arr = local.setdefault(key, np.full(nc * nqp, np.nan))
                arr[r.local_points] = val
        names = sorted(set().union(*self.comm.allgather(sorted(local))))
        diags = {}
        for key in names:
            arr = local.get(key, np.full(nc * nqp, np.nan)).reshape(nc, nqp)
            diags[key] = np.einsum("cq,cq->c", w, arr) / vol
        return stress, strain, diags
