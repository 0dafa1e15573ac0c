"""Macroscale FE² solver: small-strain quasi-static equilibrium with material-point models.

Problem (plane strain in 2D, or 3D). Find u with u = g(lambda) on Gamma_D such that for all v,

    R(u; v) = int_Omega sigma(eps(u)) : eps(v) dx - sum_k int_{Gamma_k} t_k(lambda) . v ds = 0,

with ``sigma`` returned by the material-point model of each region at the Gauss points. In Voigt
form (:mod:`femdem.voigt`) ``sigma : eps(v) = sigma_v . B v`` and the consistent Jacobian is

    J(u; du, v) = int_Omega (D_q B du) . (B v) dx,       D_q = d sigma_v / d eps_v at the points.

Stress ``sigma_q`` and tangent ``D_q`` live in quadrature spaces (``basix.ufl.quadrature_element``)
whose points are exactly the integration points of ``dx`` (degree ``quadrature_degree``); the
strain increment at the points is evaluated with ``fem.Expression(B (u - u_c), points)`` on the
rank's owned cells only.

Newton-Raphson per load (sub)step lambda_n -> lambda_{n+1} (u_c, models: last committed state):

    u^0 = u_c;  solve  K du = R(u^k)  with du = u^k - g(lambda_{n+1}) on Gamma_D  (lifting);
    u^{k+1} = u^k - du;  d_eps = B (u^{k+1} - u_c) -> model.update(d_eps) -> sigma_q, D_q.

K is the tangent ``full`` (D_q of the iterate), ``modified`` (committed D_q, once per substep) or
``initial`` (D_q of the initial state, factorized once). Converged when ||R_free|| <= max(atol,
rtol F_ref); F_ref = max(||predictor residual||, ||f_int(u_c)||, ||f_ext||). Diverged on a
non-finite stress/tangent/residual, ||R|| > divergence_factor F_ref, or max_iterations: every model
``rollback()``s, the load increment is multiplied by ``cut_factor`` and retried; below
``min_load_increment`` a checkpoint is written and :class:`ConvergenceError` raised. After a
converged substep every model ``commit()``s and the increment grows by ``growth_factor``.

Noise floor (``noise_rtol`` > 0). A DEM RVE's stress is a deterministic but non-smooth function of
its strain increment (a small packing rearranges chaotically), so past the peak Newton stalls at
a residual floor of order (stress noise / stress) F_ref instead of converging. When an attempt
stalls (an iterate above ``stagnation_ratio`` x its predecessor) or fails by growth or the
iteration limit, but its best iterate had ||R|| <= noise_rtol F_ref, the models are re-evaluated
at that iterate (same input, same output) and the substep is accepted. It is counted in the
``noise_substeps`` column, and ``residual_ratio`` records the worst accepted ||R|| / F_ref of
the step: a step accepted at the noise floor is never reported as converged at ``rtol``.

Line search (``line_search = true``): from the second iterate on, a correction that does not lower
||R|| is halved up to ``line_search_max`` times (each halving costs one model update). It guards
against tangents that are too soft in some direction (sliding contacts dropped at the peak).
Trust region (``max_strain_correction`` > 0): a correction that would change some point's strain
by more than that is scaled down to it (``trust_cuts`` column), so one bad tangent cannot throw
an RVE far from its committed state. On the first iterate only the part that corrects the
committed out-of-balance force is scaled; the Dirichlet lifting is applied whole.
"""

from __future__ import annotations

import json
import logging
import math
import os
import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ._fenics import MPI, PETSc, fem, ufl
from . import materials as _materials
from .boundary import Boundary, ReactionProbe, check_bc_sizes
from .io.checkpoint import CheckpointError, flatten_state, load_checkpoint, save_checkpoint, \
    unflatten_state
from .io.collective import on_rank0
from .io.restart import check_restart, physics_hash, scene_physics
from .materials.base import PointContext, Region, check_response
from .meshing import bounding_geometry, build_mesh, cell_mask
from .scene import Scene, SolverOptions, load_scene, scene_summary
from .validate import SceneError
from .voigt import voigt_size

import basix  # noqa: E402  (after _fenics, which prepares the PyPI wheel's libraries)
import basix.ufl  # noqa: E402

__all__ = ["FE2Solver", "RunResult", "ConvergenceError", "run_scene", "strain_voigt",
           "default_quadrature_degree", "SolverOptions"]

log = logging.getLogger("femdem.solver")


class ConvergenceError(RuntimeError):
    """A load step could not be completed even with the smallest allowed increment (every rank)."""

    collective = True


def strain_voigt(u, dim: int):
    """UFL Voigt strain of ``u`` (engineering shear), ordering of :mod:`femdem.voigt`."""
    e = ufl.sym(ufl.grad(u))
    if dim == 2:
        return ufl.as_vector([e[0, 0], e[1, 1], 2 * e[0, 1]])
    return ufl.as_vector([e[0, 0], e[1, 1], e[2, 2], 2 * e[1, 2], 2 * e[0, 2], 2 * e[0, 1]])


def default_quadrature_degree(degree: int, simplex: bool) -> int:
    """2 (p - 1) on simplices (exact stiffness on affine cells), 2 p on quads/hexes."""
    return 2 * (degree - 1) if simplex else 2 * degree


@dataclass
class RunResult:
    """What :func:`run_scene` returns.

    ``history``: one dict per load step (step 0 is the initial state) with ``load_factor``,
    ``u_<side>_<c>`` (mean displacement), ``F_<side>_<c>`` (reaction), ``substeps``,
    ``iterations``, ``residuals`` (per substep, the residual norms of every iterate), ``t_material``
    and ``t_fe`` (rank-max seconds), ``imbalance`` (max/mean of per-rank material time).
    """

    scene: str
    history: list[dict]
    columns: list[str]
    output_dir: str | None = None
    csv_path: str | None = None
    plot_path: str | None = None
    xdmf_path: str | None = None
    checkpoint_dir: str | None = None

    def column(self, name: str) -> np.ndarray:
        return np.array([r[name] for r in self.history], dtype=float)

    @property
    def load_factors(self) -> np.ndarray:
        return self.column("load_factor")

    def reaction(self, side: str, component: str) -> np.ndarray:
        return self.column(f"F_{side}_{component}")

    def displacement(self, side: str, component: str) -> np.ndarray:
        return self.column(f"u_{side}_{component}")


@dataclass
class _Attempt:
    ok: bool
    reason: str = ""
    residuals: list = field(default_factory=list)
    iterations: int = 0
    noise: bool = False       # accepted at the noise floor (noise_rtol), not at rtol
    ratio: float = 0.0        # final |R| / F_ref


class FE2Solver:
    """The macroscale solver of one scene on one communicator.

    ``FE2Solver(scene, comm)`` builds the mesh, spaces, regions (creating their models through the
    registry), BCs and forms; :meth:`run` does the load stepping. Models can be reached through
    ``solver.regions[i].model``.
    """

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
        self.qdeg = (self.opts.quadrature_degree if self.opts.quadrature_degree is not None
                     else default_quadrature_degree(self.opts.degree, simplex))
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
        self.q_blocks = self.Qs.dofmap.list[: self.n_cells].astype(np.int64)   # (cells, nqp)
        if not np.array_equal(self.q_blocks, self.Qt.dofmap.list[: self.n_cells]):
            raise RuntimeError("stress and tangent quadrature spaces number points differently")
        if self.q_blocks.size and self.q_blocks.max() >= self.Qs.dofmap.index_map.size_local:
            raise RuntimeError("owned cells reference ghost quadrature points")

        # -- Gauss point geometry (owned cells) ----------------------------------------------
        x_expr = fem.Expression(ufl.SpatialCoordinate(msh), pts)
        j_expr = fem.Expression(abs(ufl.JacobianDeterminant(msh)), pts)
        xq = x_expr.eval(msh, self.owned_cells).reshape(self.n_cells, nqp, dim)
        detj = j_expr.eval(msh, self.owned_cells).reshape(self.n_cells, nqp)
        self.qp_weights = detj * wts[None, :]                        # (cells, nqp)
        self.cell_volume = self.qp_weights.sum(axis=1)
        self.qp_coords = np.zeros((self.n_cells, nqp, 3))
        self.qp_coords[:, :, :dim] = xq
        self._deps_expr = fem.Expression(strain_voigt(self.du, dim), pts)
        self._eps_expr = fem.Expression(strain_voigt(self.u, dim), pts)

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
            ufl.inner(ufl.dot(self.C_mat, strain_voigt(w, dim)), strain_voigt(v, dim)) * dxq)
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

        self.probes = [ReactionProbe(self.V, s, self.geo) for s in scene.output.reactions]
        self.columns = ["step", "load_factor"]
        for p in self.probes:
            for c in p.components:
                self.columns += [f"u_{p.side}_{c}", f"F_{p.side}_{c}"]
        self.columns += ["substeps", "iterations", "backtracks", "trust_cuts", "noise_substeps",
                         "residual_ratio", "t_material", "t_fe", "imbalance"]

        # -- state ------------------------------------------------------------------------------
        self.lam = 0.0            # committed load factor
        self.step = 0             # completed load steps
        self.sub = None           # current load-increment magnitude (None: the step's nominal)
        self.backtracks = 0       # line-search halvings so far (this run)
        self.trust_cuts = 0       # corrections shortened by max_strain_correction (this run)
        self._bR = self._dxR = None  # work vectors of the first-iterate trust region
        self.sig_c = self.sig.x.array.copy()
        self.C_c = self.C.x.array.copy()
        self.C_0 = self.C.x.array.copy()
        self.history: list[dict] = []
        self._initialized = False
        self.t_setup = time.perf_counter() - t0

    # ---------------------------------------------------------------------------------------
    # setup helpers
    # ---------------------------------------------------------------------------------------
    def _build_regions(self) -> list[Region]:
        msh, nqp = self.msh, self.nqp
        tdim = msh.topology.dim
        from ._fenics import mesh as _mesh

        mids = _mesh.compute_midpoints(msh, tdim, self.owned_cells)   # (cells, 3)
        self.cell_centroids = mids[:, :msh.geometry.dim].copy()    # owned cells' midpoints (post-processing)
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
            raise SceneError(f"regions: {missing_total} cells belong to no region (e.g. the cell "
                             f"at {exs[0]}); add a last region with where = {{type = \"all\"}}")
        orig = np.asarray(msh.topology.original_cell_index[: self.n_cells], dtype=np.int64)
        for k, rs in enumerate(self.scene.regions):
            cells = np.flatnonzero(owner == k).astype(np.int32)
            mat = self.scene.materials[rs.material]
            reg = Region(rs.name, rs.where, rs.material, dict(mat.params), mat.model)
            reg.cells = cells
            reg.point_blocks = self.q_blocks[cells].ravel()
            reg.local_points = (cells[:, None].astype(np.int64) * nqp
                                + np.arange(nqp)[None, :]).ravel()
            gids = (orig[cells][:, None] * nqp + np.arange(nqp)[None, :]).ravel()
            ctx = PointContext(rs.name, self.qp_coords[cells].reshape(-1, 3),
                               self.qp_weights[cells].ravel(), gids, self.comm, nqp)
            reg.model = _materials.create(mat.model, self.dim, reg.n_points, mat.params, ctx)
            if int(getattr(reg.model, "n_points", reg.n_points)) != reg.n_points:
                raise ValueError(f"region {rs.name!r}: model {mat.model!r} reports n_points = "
                                 f"{reg.model.n_points}, expected {reg.n_points}")
            regions.append(reg)
        counts = self.comm.allreduce(np.array([r.n_points for r in regions], dtype=np.int64))
        for r, n in zip(regions, counts):
            if n == 0:
                raise SceneError(f"regions: region {r.name!r} contains no cell midpoint; check "
                                 f"its `where` predicate ({r.predicate.describe()})")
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
            raise SceneError(f"solver.petsc = {user!r}: PETSc refused these options (error {error.ierr}: "
                             f"{str(error).strip().splitlines()[-1][:120]}); allowed: valid KSP / PC options "
                             f"and values, e.g. ksp_type = \"preonly\", pc_type = \"lu\"")
        if unused:
            raise SceneError(f"solver.petsc.{unused[0]} = {user[unused[0]]!r}: PETSc did not use this option "
                             "(misspelt, or not an option of the chosen solver); allowed: KSP / PC options such "
                             "as ksp_type, pc_type, pc_factor_mat_solver_type, ksp_rtol")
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
            fem.petsc.apply_lifting(self.lift, [self.a_form], bcs=[self.bcs],
                                    x0=[self.u.x.petsc_vec], alpha=-1.0)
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

    def _initial_state(self):
        """Stress/tangent of the committed state of freshly created models (update(0))."""
        zeros = np.zeros((self.n_cells * self.nqp, self.nv))
        ok, who = self._update_models(zeros)
        for r in self.regions:
            r.model.rollback()
        if not self.comm.allreduce(ok, op=MPI.LAND):
            raise ValueError(f"the initial state of the material models is not finite "
                             f"(regions: {who or 'on another rank'})")
        self.sig.x.scatter_forward()
        self.C.x.scatter_forward()
        self.sig_c = self.sig.x.array.copy()
        self.C_c = self.C.x.array.copy()
        self.C_0 = self.C.x.array.copy()

    def _restore_committed(self):
        self.u.x.array[:] = self.u_c.x.array
        self.sig.x.array[:] = self.sig_c
        self.C.x.array[:] = self.C_c

    # ---------------------------------------------------------------------------------------
    # one load increment
    # ---------------------------------------------------------------------------------------
    def _attempt(self, lam_new: float, timers: dict) -> _Attempt:
        o = self.opts
        tf = time.perf_counter()
        self.boundary.set_load(lam_new)
        if self.boundary.has_neumann:
            self.boundary.assemble_external(self.f_ext)
        self._restore_committed()
        self._last_deps = np.zeros((self.n_cells * self.nqp, self.nv))
        if o.tangent == "full" or o.tangent == "modified":
            self.C_mat.x.array[:] = self.C_c
            self._assemble_matrix()
        self._assemble_residual()
        self._rhs(with_lifting=True)
        r0 = self._norm_free(self.b)
        f_ref = max(r0, self.f_int.norm(), self.f_ext.norm() if self.boundary.has_neumann else 0.0)
        tol = max(o.atol, o.rtol * f_ref)
        noise_tol = max(tol, o.noise_rtol * f_ref) if o.noise_rtol > 0 else tol
        res = [r0]
        best = (math.inf, None)          # (|R|, u) of the best iterate, for the noise floor
        growing = 0
        timers["fe"] += time.perf_counter() - tf

        def ratio(r):
            return r / f_ref if f_ref > 0 else 0.0

        def fail(reason, k):
            if best[0] <= noise_tol and o.noise_rtol > 0:
                return self._accept_best(best, noise_tol, ratio, res, k, reason, timers)
            return _Attempt(False, reason, res, k, ratio=ratio(res[-1]))

        for k in range(1, o.max_iterations + 1):
            tf = time.perf_counter()
            self.ksp.solve(self.b, self.dx_vec)
            reason = self.ksp.getConvergedReason()
            if reason < 0:
                timers["fe"] += time.perf_counter() - tf
                return fail(f"linear solver failed (KSP reason {reason})", k)
            guarded = k > 1 and (o.line_search or o.max_strain_correction > 0)
            u_prev = self.u.x.array.copy() if guarded else None
            if k == 1 and o.max_strain_correction > 0:
                self._limit_first_correction()
            self._set_iterate(None, 1.0)
            alpha = 1.0
            if u_prev is not None and o.max_strain_correction > 0:
                # trust region: no point's strain may change by more than max_strain_correction
                # in one correction (the first iterate: _limit_first_correction)
                big = self._max_abs(self._strain_increments() - self._last_deps)
                if big > o.max_strain_correction:
                    alpha = o.max_strain_correction / big
                    self._set_iterate(u_prev, alpha)
                    self.trust_cuts += 1
            timers["fe"] += time.perf_counter() - tf
            ok, who = self._evaluate(timers)
            r = self._norm_free(self.R) if ok else math.inf
            # backtracking line search (from the second iterate on, as above)
            back = 0
            if not o.line_search:
                u_prev = None
            while u_prev is not None and not (r < res[-1]) and back < o.line_search_max:
                alpha *= 0.5
                back += 1
                self._set_iterate(u_prev, alpha)
                ok, who = self._evaluate(timers)
                r = self._norm_free(self.R) if ok else math.inf
            self.backtracks += back
            if not ok:
                return fail("non-finite stress or tangent from the material model"
                            f"{' of region(s) ' + who if who else ' (on another rank)'}", k)
            tf = time.perf_counter()
            res.append(r)
            if not math.isfinite(r):
                timers["fe"] += time.perf_counter() - tf
                return fail("non-finite residual", k)
            if o.noise_rtol > 0 and r < best[0]:
                best = (r, self.u.x.array.copy())
            if r <= tol:
                timers["fe"] += time.perf_counter() - tf
                return _Attempt(True, "", res, k, ratio=ratio(r))
            if r > o.divergence_factor * f_ref:
                timers["fe"] += time.perf_counter() - tf
                return fail(f"residual growth (|R| = {r:.3e} > divergence_factor x "
                            f"F_ref = {o.divergence_factor * f_ref:.3e})", k)
            if o.noise_rtol > 0 and best[0] <= noise_tol and r > o.stagnation_ratio * res[-2]:
                timers["fe"] += time.perf_counter() - tf
                return fail(f"stalled (|R| = {r:.3e} > stagnation_ratio x previous)", k)
            growing = growing + 1 if r > res[-2] else 0
            if growing >= o.growth_limit:
                timers["fe"] += time.perf_counter() - tf
                return fail(f"residual grew in {growing} consecutive iterations "
                            f"(growth_limit; |R| = {r:.3e}, tolerance {tol:.3e})", k)
            if o.tangent == "full":
                self.C_mat.x.array[:] = self.C.x.array
                self._assemble_matrix()
            self._rhs(with_lifting=False)
            timers["fe"] += time.perf_counter() - tf
        return fail(f"no convergence in max_iterations = {o.max_iterations} "
                    f"(|R| = {res[-1]:.3e}, tolerance {tol:.3e})", o.max_iterations)

    def _limit_first_correction(self):
        """Trust region for the first iterate, whose correction dx = dx_L + dx_R carries the
        Dirichlet lifting dx_L (applied whole: the BCs must hold) and the correction dx_R of the
        committed state's out-of-balance force (scaled so that no point's strain changes by more
        than max_strain_correction). Rewrites self.dx_vec; u is the committed u on entry."""
        o = self.opts
        if self._bR is None:
            self._bR = self.b.duplicate()
            self._dxR = self.dx_vec.duplicate()
        self.R.copy(self._bR)
        fem.petsc.set_bc(self._bR, self.bcs, x0=self.u.x.petsc_vec, alpha=0.0)
        self.ksp.solve(self._bR, self._dxR)
        if self.ksp.getConvergedReason() < 0:
            return
        u0 = self.u.x.array.copy()
        self.u.x.petsc_vec.axpy(-1.0, self._dxR)
        self.u.x.scatter_forward()
        big = self._max_abs(self._strain_increments())
        self.u.x.array[:] = u0
        if big > o.max_strain_correction:
            # dx <- dx - (1 - alpha) dx_R
            self.dx_vec.axpy(-(1.0 - o.max_strain_correction / big), self._dxR)
            self.trust_cuts += 1

    def _set_iterate(self, u_prev, alpha: float):
        """u <- u_prev - alpha dx (u_prev None: the current u)."""
        if u_prev is not None:
            self.u.x.array[:] = u_prev
        self.u.x.petsc_vec.axpy(-alpha, self.dx_vec)
        self.u.x.scatter_forward()

    def _max_abs(self, a: np.ndarray) -> float:
        """Largest |entry| of per-rank arrays, over all ranks."""
        return self.comm.allreduce(float(np.max(np.abs(a), initial=0.0)), op=MPI.MAX)

    def _strain_increments(self) -> np.ndarray:
        """B (u - u_c) at the owned Gauss points, (points, nv)."""
        self.du.x.array[:] = self.u.x.array - self.u_c.x.array
        return self._deps_expr.eval(self.msh, self.owned_cells).reshape(-1, self.nv)

    def _evaluate(self, timers: dict) -> tuple[bool, str]:
        """Strain increment of the current iterate -> models -> residual (self.R)."""
        tf = time.perf_counter()
        deps = self._strain_increments()
        self._last_deps = deps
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

    def _accept_best(self, best, noise_tol, ratio, res, k, why, timers) -> _Attempt:
        """Noise floor: re-evaluate the best iterate (deterministic models) and accept it."""
        r_best, u_best = best
        if not np.array_equal(u_best, self.u.x.array):
            self.u.x.array[:] = u_best
            ok, _ = self._evaluate(timers)
            r = self._norm_free(self.R) if ok else math.inf
            k += 1
            if not (r <= noise_tol):
                return _Attempt(False, f"{why}; the best iterate (|R| = {r_best:.3e}) re-evaluated "
                                f"to |R| = {r:.3e} > noise tolerance {noise_tol:.3e}", res + [r], k,
                                ratio=ratio(r))
            res = res + [r]
        else:
            r = r_best
        if self.comm.rank == 0:
            log.info("step %d: accepted at the noise floor (|R|/F_ref = %.3g; %s)",
                     self.step + 1, ratio(r), why)
        return _Attempt(True, why, res, k, noise=True, ratio=ratio(r))

    def _commit(self):
        for r in self.regions:
            r.model.commit()
        self.u_c.x.array[:] = self.u.x.array
        self.sig_c = self.sig.x.array.copy()
        self.C_c = self.C.x.array.copy()

    def _rollback(self):
        for r in self.regions:
            r.model.rollback()
        self._restore_committed()

    def _load_step(self, lam_target: float, timers: dict) -> dict:
        """Advance the committed state from self.lam to lam_target (with cuts). Returns stats."""
        o = self.opts
        nominal = abs(lam_target - self.lam)
        sub = nominal if self.sub is None else min(self.sub, nominal)
        substeps = iterations = noisy = 0
        back0, trust0 = self.backtracks, self.trust_cuts
        worst = 0.0
        residuals = []
        failures = []
        while True:
            remaining = lam_target - self.lam
            if abs(remaining) <= 1e-14 * max(1.0, abs(lam_target)):
                break
            last = abs(remaining) <= sub * (1.0 + 1e-12)
            lam_new = lam_target if last else self.lam + math.copysign(sub, remaining)
            att = self._attempt(lam_new, timers)
            iterations += att.iterations
            if att.ok:
                tm = time.perf_counter()
                self._commit()
                timers["material"] += time.perf_counter() - tm
                self.lam = lam_new
                substeps += 1
                noisy += int(att.noise)
                worst = max(worst, att.ratio)
                residuals.append(att.residuals)
                sub = sub * o.growth_factor
                self.sub = sub
                continue
            failures.append((self.lam, lam_new, att.reason, att.residuals))
            tm = time.perf_counter()
            self._rollback()
            timers["material"] += time.perf_counter() - tm
            new_sub = sub * o.cut_factor
            if self.comm.rank == 0:
                log.info("step %d: increment %.3g -> %.3g failed (%s); cutting to %.3g",
                         self.step + 1, self.lam, lam_new, att.reason, new_sub)
            if new_sub < o.min_load_increment:
                ck = self._failure_checkpoint()
                lines = "\n".join(f"  {a:.6g} -> {b:.6g}: {why}; residuals {_short(rr)}"
                                  for a, b, why, rr in failures[-3:])
                raise ConvergenceError(
                    f"load step {self.step + 1} (load factor {self.lam:.6g} -> {lam_target:.6g}) "
                    f"did not converge: the increment would drop to {new_sub:.3g} < "
                    f"solver.min_load_increment = {o.min_load_increment:g}. Last attempts:\n"
                    f"{lines}\nCommitted state (load factor {self.lam:.6g}) saved to {ck}; "
                    f"change the solver knobs and run again with --restart (restart=True) to continue.")
            sub = new_sub
            self.sub = sub
        return {"substeps": substeps, "iterations": iterations, "residuals": residuals,
                "cuts": len(failures), "noise_substeps": noisy, "residual_ratio": worst,
                "backtracks": self.backtracks - back0, "trust_cuts": self.trust_cuts - trust0}

    # ---------------------------------------------------------------------------------------
    # measurements and outputs
    # ---------------------------------------------------------------------------------------
    def _record(self, stats: dict, timers: dict) -> dict:
        row: dict[str, Any] = {"step": self.step, "load_factor": self.lam}
        for p in self.probes:
            forces, disps = p.measure(self.R, self.u)
            for c, f, d in zip(p.components, forces, disps):
                row[f"u_{p.side}_{c}"] = d
                row[f"F_{p.side}_{c}"] = f
        tmat = self.comm.allgather(timers["material"])
        tfe = self.comm.allreduce(timers["fe"], op=MPI.MAX)
        mean = sum(tmat) / len(tmat)
        row.update({"substeps": stats.get("substeps", 0), "iterations": stats.get("iterations", 0),
                    "cuts": stats.get("cuts", 0), "residuals": stats.get("residuals", []),
                    "noise_substeps": stats.get("noise_substeps", 0),
                    "backtracks": stats.get("backtracks", 0),
                    "trust_cuts": stats.get("trust_cuts", 0),
                    "residual_ratio": stats.get("residual_ratio", 0.0),
                    "t_material": max(tmat), "t_fe": tfe,
                    "imbalance": (max(tmat) / mean) if mean > 0 else 1.0})
        return row

    def _cell_fields(self):
        """Voigt cell averages of stress and strain and the diagnostics, owned cells."""
        nv, nc, nqp = self.nv, self.n_cells, self.nqp
        w = self.qp_weights
        vol = np.where(self.cell_volume > 0, self.cell_volume, 1.0)
        sq = self.sig.x.array.reshape(-1, nv)[self.q_blocks]            # (cells, nqp, nv)
        stress = np.einsum("cq,cqv->cv", w, sq) / vol[:, None]
        eq = self._eps_expr.eval(self.msh, self.owned_cells).reshape(nc, nqp, nv)
        strain = np.einsum("cq,cqv->cv", w, eq) / vol[:, None]
        local: dict[str, np.ndarray] = {}
        for r in self.regions:
            d = r.model.diagnostics() or {}
            for key, val in d.items():
                val = np.asarray(val, dtype=float).reshape(-1)
                if val.size != r.n_points:
                    raise ValueError(f"region {r.name!r}: diagnostics()[{key!r}] has {val.size}"
                                     f" values, expected {r.n_points}")
                arr = local.setdefault(key, np.full(nc * nqp, np.nan))
                arr[r.local_points] = val
        names = sorted(set().union(*self.comm.allgather(sorted(local))))
        diags = {}
        for key in names:
            arr = local.get(key, np.full(nc * nqp, np.nan)).reshape(nc, nqp)
            diags[key] = np.einsum("cq,cq->c", w, arr) / vol
        return stress, strain, diags

    # ---------------------------------------------------------------------------------------
    # checkpoints
    # ---------------------------------------------------------------------------------------
    @property
    def checkpoint_dir(self) -> str:
        c = self.scene.checkpoint
        return c.dir if c.dir else os.path.join(self.scene.output.dir, "checkpoints")

    def _layout(self) -> dict[str, np.ndarray]:
        n = self.V.dofmap.index_map.size_local
        return {"layout::dof_coords": self.V.tabulate_dof_coordinates()[:n].copy(),
                "layout::cell_ids": np.asarray(
                    self.msh.topology.original_cell_index[: self.n_cells], dtype=np.int64),
                "layout::region_points": np.array([r.n_points for r in self.regions])}

    def save_checkpoint(self, tag: str | None = None) -> str:
        """Write the committed state (collective). Returns the folder."""
        arrays = self._layout()
        arrays["u"] = self.u_c.x.array[: self.n_owned_dofs].copy()
        nq = self.Qs.dofmap.index_map.size_local
        arrays["sig_c"] = self.sig_c.reshape(-1, self.nv)[:nq].copy()
        arrays["C_c"] = self.C_c.reshape(-1, self.nv ** 2)[:nq].copy()
        arrays["C_0"] = self.C_0.reshape(-1, self.nv ** 2)[:nq].copy()
        for r in self.regions:
            for k, v in flatten_state(r.model.state_dict() or {}).items():
                arrays[f"model::{r.name}::{k}"] = v
        from . import __version__

        physics = scene_physics(self.scene)
        meta = {"step": self.step, "lam": self.lam, "sub": self.sub,
                "history": _jsonable(self.history), "scene": self.scene.name,
                "regions": [r.name for r in self.regions], "version": 2,
                "femdem_version": __version__, "physics": _jsonable(physics),
                "physics_hash": physics_hash(json.loads(json.dumps(_jsonable(physics), default=repr))),
                "factors": [float(f) for f in self.scene.load.factors[: self.step]]}
        tag = tag or f"step{self.step:07d}"
        save_checkpoint(self.checkpoint_dir, tag, arrays, meta, self.comm,
                        keep=self.scene.checkpoint.keep)
        return self.checkpoint_dir

    def _failure_checkpoint(self) -> str:
        try:
            return self.save_checkpoint(tag=f"step{self.step:07d}_partial")
        except Exception as e:  # noqa: BLE001 - the convergence error is the one to report
            return f"(checkpoint failed: {e})"

    def load_checkpoint(self) -> None:
        from . import __version__

        arrays, meta = load_checkpoint(self.checkpoint_dir, self.comm)
        notes = meta.get("notes", []) + check_restart(meta, self.scene, int(meta["step"]), __version__)
        if self.comm.rank == 0:
            for note in notes:
                log.warning("restart: %s", note)
        mine = self._layout()
        ok = all(k in arrays and arrays[k].shape == v.shape and np.allclose(arrays[k], v,
                 rtol=0, atol=1e-12 * (1 + np.abs(v).max(initial=0)))
                 for k, v in mine.items())
        if not self.comm.allreduce(ok, op=MPI.LAND):
            raise CheckpointError(f"checkpoint in {self.checkpoint_dir!r} was written for a "
                                  f"different mesh, partition or region layout; restart with the same "
                                  f"scene and rank count, or run without --restart to start again")
        n = self.n_owned_dofs
        self.u_c.x.array[:n] = arrays["u"]
        self.u_c.x.scatter_forward()
        self.u.x.array[:] = self.u_c.x.array
        nq = self.Qs.dofmap.index_map.size_local
        for name in ("sig_c", "C_c", "C_0"):
            width = self.nv if name == "sig_c" else self.nv ** 2
            fn = self.sig if name == "sig_c" else self.C
            full = fn.x.array.copy().reshape(-1, width)
            full[:nq] = arrays[name]
            setattr(self, name, full.ravel())
        for r in self.regions:
            pre = f"model::{r.name}::"
            state = unflatten_state({k[len(pre):]: v for k, v in arrays.items()
                                     if k.startswith(pre)})
            r.model.load_state_dict(state)
        self.sig.x.array[:] = self.sig_c
        self.C.x.array[:] = self.C_c
        self.step = int(meta["step"])
        self.lam = float(meta["lam"])
        self.sub = meta["sub"]
        self.history = meta["history"]
        self._initialized = True

    # ---------------------------------------------------------------------------------------
    # driver
    # ---------------------------------------------------------------------------------------
    def run(self, restart: bool = False, progress: bool = True) -> RunResult:
        sc = self.scene
        out = sc.output
        rank0 = self.comm.rank == 0
        factors = list(sc.load.factors)
        n_steps = len(factors)
        restarted = False
        if restart:
            self.load_checkpoint()
            restarted = True
        elif not self._initialized:
            self._initial_state()
            self._initialized = True
        else:
            restarted = self.step > 0   # a solver that loaded a checkpoint itself
        if self.opts.tangent == "initial":
            self.C_mat.x.array[:] = self.C_0
            self._assemble_matrix()
        def prepare():
            from .io.fields import remove_temporaries

            os.makedirs(out.dir, exist_ok=True)
            remove_temporaries(out.dir)

        on_rank0(self.comm, prepare, out.dir, "the output folder")
        summary = self.summary()   # collective counts
        if rank0:
            log.info("%s", summary)
        self.comm.barrier()
        writer = None
        if out.fields:
            from .io.fields import FieldWriter

            writer = FieldWriter(out.dir, self.u, keep_until=self.step if restarted else None)
        csv_path = os.path.join(out.dir, "reactions.csv") if out.csv else None

        if not self.history:       # the initial state as step 0
            self.boundary.set_load(self.lam)
            if self.boundary.has_neumann:
                self.boundary.assemble_external(self.f_ext)
            self._assemble_residual()
            self.history.append(self._record({}, {"material": 0.0, "fe": 0.0}))
        if writer is not None and not restarted:
            self._write_fields(writer)

        bar = None
        if progress and rank0:
            from tqdm import tqdm

            bar = tqdm(total=n_steps, initial=self.step, desc=f"fe2 {sc.name}", unit="step")
        try:
            while self.step < n_steps:
                target = factors[self.step]
                timers = {"material": 0.0, "fe": 0.0}
                tw = time.perf_counter()
                stats = self._load_step(target, timers)
                self.step += 1
                row = self._record(stats, timers)
                row["t_wall"] = self.comm.allreduce(time.perf_counter() - tw, op=MPI.MAX)
                self.history.append(row)
                if writer is not None and (self.step % out.fields_every == 0
                                           or self.step == n_steps):
                    self._write_fields(writer)
                if csv_path:
                    self._write_csv(csv_path)
                if sc.checkpoint.every and self.step % sc.checkpoint.every == 0:
                    self.save_checkpoint()
                if rank0:
                    res = stats.get("residuals") or [[0.0]]
                    line = (f"step {self.step}/{n_steps} lambda={self.lam:.4g} substeps="
                            f"{row['substeps']} cuts={row['cuts']} its={row['iterations']} "
                            f"|R|={res[-1][-1]:.3e} |R|/F_ref={row['residual_ratio']:.2e} "
                            f"t={row['t_wall']:.3g}s t_material={row['t_material']:.3g}s "
                            f"t_fe={row['t_fe']:.3g}s imbalance={row['imbalance']:.2f}")
                    if bar is not None:
                        bar.update(1)
                        bar.set_postfix_str(f"its={row['iterations']} "
                                            f"mat={row['t_material']:.2g}s "
                                            f"fe={row['t_fe']:.2g}s imb={row['imbalance']:.2f}")
                        if out.log_steps:
                            bar.write(line)
                    else:   # no bar (batch job): always one line per step
                        log.info("%s", line)
        finally:
            if bar is not None:
                bar.close()
            if writer is not None:
                writer.close()
        plot_path = None
        if csv_path:
            self._write_csv(csv_path)
        if out.plot:
            plot_path = os.path.join(out.dir, "reactions.png")
            on_rank0(self.comm, lambda: self._plot(plot_path), plot_path, "the reaction plot")
        self.comm.barrier()
        return RunResult(sc.name, self.history, self.columns, out.dir, csv_path, plot_path,
                         writer.path if writer is not None else None,
                         self.checkpoint_dir if sc.checkpoint.every else None)

    def summary(self) -> str:
        """The start-up log line: mesh, material points, RVEs and grains, load steps (collective
        counts; call on every rank)."""
        sc = self.scene
        cells = self.comm.allreduce(self.n_cells)
        parts = [scene_summary(sc), f"{cells} cells x {self.nqp} Gauss point(s) on {self.comm.size} rank(s)"]
        for r in self.regions:
            n = self.comm.allreduce(r.n_points)
            mat = sc.materials[r.material]
            if mat.model == "dem":
                p = mat.params
                parts.append(f"region {r.name}: {n} RVEs of {p['n_grains']} {p['grains']} grains, "
                             f"{p['steps_per_increment']} DEM steps per increment, tangent {p['tangent']}")
            else:
                parts.append(f"region {r.name}: {n} points, {mat.model}")
        return "; ".join(parts)

    def _write_csv(self, path: str) -> None:
        from .io.output import write_csv

        on_rank0(self.comm, lambda: write_csv(path, self.columns, self.history), path, "the reaction CSV")

    def _plot(self, path: str) -> None:
        from .io.output import plot_reactions

        sc, out = self.scene, self.scene.output
        kw = {}
        if out.plot_side is not None:
            from .predicates import side_axis

            ax = side_axis(out.plot_side)
            ext = self.geo.hi - self.geo.lo
            others = [ext[k] for k in range(self.dim) if k != ax]
            conf = [b.pressure for b in sc.bcs if b.kind == "pressure" and b.schedule.kind == "constant"
                    and b.side is not None and side_axis(b.side) != ax]
            kw = dict(side=out.plot_side, length=float(ext[ax]), width=float(np.prod(others)),
                      confining=conf[0] if conf and len(set(conf)) == 1 else None)
        plot_reactions(path, self.history, out.plot_x, out.plot_y, sc.name, dim=self.dim, **kw)

    def _write_fields(self, writer):
        stress, strain, diags = self._cell_fields()
        writer.write(self.step, self.lam, stress, strain, diags)


def _short(res: list) -> str:
    vals = [f"{x:.2e}" for x in res]
    return ", ".join(vals if len(vals) <= 8 else vals[:3] + ["..."] + vals[-4:])


def _jsonable(obj):
    if isinstance(obj, dict):
        return {k: _jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_jsonable(v) for v in obj]
    if isinstance(obj, (np.floating, np.integer)):
        return obj.item()
    return obj


def run_scene(scene: str | os.PathLike | dict | Scene, restart: bool = False,
              progress: bool = True, comm=None, preset: str | None = None) -> RunResult:
    """Validate ``scene`` (TOML path, dict or :class:`Scene`), solve it, return the history.

    Collective over ``comm`` (default ``MPI.COMM_WORLD``), so it runs unchanged under
    ``mpiexec -n N python -c "from femdem.solver import run_scene; run_scene('s.toml')"``.
    ``restart=True`` continues from the latest checkpoint of the scene. ``preset`` (fast,
    balanced, accurate) fills the knobs the scene leaves unset (femdem.scene.expand_presets).
    """
    if isinstance(scene, Scene):
        if preset is not None:
            raise ValueError("preset: give it with a TOML path or dict, not an already built Scene")
        sc = scene
    else:
        sc = load_scene(scene, preset=preset)
    solver = FE2Solver(sc, comm)
    return solver.run(restart=restart, progress=progress)



def main(argv: list[str] | None = None) -> int:
    """``python -m femdem.solver SCENE.toml [--restart] [--no-progress]``: ``femdem run`` (also under
    mpiexec)."""
    import sys

    from .cli import main as cli_main

    return cli_main(["run", *(sys.argv[1:] if argv is None else argv)])


if __name__ == "__main__":
    raise SystemExit(main())
