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

:class:`FE2Problem` owns these objects and the committed state (u_c, sigma_c, D_c, D_0): the
residual, the strain increments at the points, the models' evaluation at an iterate, commit and
roll back. Around it, each in its own module:

- :mod:`femdem.fe.regions`: the cells of each region and their material-point models;
- :mod:`femdem.fe.linear_solver`: the PETSc KSP and its ``solver.petsc`` options;
- :mod:`femdem.fe.operations`: what the macro drivers ask of the problem, as mixins: the steps of
  a Newton increment (:mod:`femdem.newton`: begin an increment at a load factor, solve a
  correction, set an iterate) and of a dynamic-relaxation macro step (:mod:`femdem.relaxation`);
- :mod:`femdem.io.cell_fields`: the cell averages the outputs write.

The load stepping is :mod:`femdem.solver`.
"""

from __future__ import annotations

import math
import time

import numpy as np

from .._fenics import MPI, PETSc, basix, fem, ufl
from ..boundary import Boundary, check_bc_sizes
from ..io.cell_fields import cell_fields
from ..materials.base import check_response
from ..meshing import bounding_geometry, build_mesh
from ..scene import Scene, SolverOptions
from ..voigt import voigt_size
from .linear_solver import make_ksp
from .operations import NewtonOperations, RelaxationOperations
from .regions import build_regions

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


class FE2Problem(NewtonOperations, RelaxationOperations):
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
        self.regions = build_regions(self)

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
        self.ksp = make_ksp(self.A, self.comm, self.opts.petsc_options, f"femdem_fe2_{id(self)}_")
        self.n_owned_dofs = self.V.dofmap.index_map.size_local * self.V.dofmap.index_map_bs

        # -- committed state ------------------------------------------------------------------
        self._bR = self._dxR = None  # work vectors of the first-iterate trust region
        self.last_deps = None  # strain increments of the last evaluated iterate
        self.sig_c = self.sig.x.array.copy()
        self.C_c = self.C.x.array.copy()
        self.C_0 = self.C.x.array.copy()
        self.t_setup = time.perf_counter() - t0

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

    def _restore_committed(self):
        self.u.x.array[:] = self.u_c.x.array
        self.sig.x.array[:] = self.sig_c
        self.C.x.array[:] = self.C_c

    # ---------------------------------------------------------------------------------------
    # strain increments, model evaluation, commit / rollback
    # ---------------------------------------------------------------------------------------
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
        """Voigt cell averages of stress and strain and the diagnostics, owned cells
        (:func:`femdem.io.cell_fields.cell_fields`; collective)."""
        return cell_fields(self)
