"""Quasi-static explicit macro driver: dynamic relaxation (``solver.method = "dynamic_relaxation"``).

Newton needs a tangent that points downhill; past the peak of a softening DEM response it stalls
(issue 13). Dynamic relaxation has no Newton: the macro problem is advanced in pseudo-time with
a fictitious lumped mass and damping, by central differences, and each pseudo-time step runs
every material point once from its committed state and commits it (one RVE update per macro
step, as the explicit MPM x DEM and FEM x DEM codes do). A load step of the scene is ramped over
``relaxation_steps`` macro steps, then relaxed at its final load until ``||R_free|| <=
relaxation_rtol F_ref`` or ``relaxation_max_extra`` more macro steps have run.

With pseudo-time step 1 and ``r = f_ext - f_int`` on the free dofs (Underwood 1983):

    M_ii = (beta / 4) sum_j |K_ij|          (mass scaling: Gershgorin bound, stable for beta > 1)
    v^{n+1/2} = ((2 - c) v^{n-1/2} + 2 M^-1 r^n) / (2 + c),     u^{n+1} = u^n + v^{n+1/2},

Dirichlet dofs set to g(lambda^{n+1}). With ``relaxation_predictor = "tangent"`` each of the
ramp's macro steps also moves the free dofs by du / relaxation_steps, where K du = the load
step's increment (Dirichlet lifting of g(lambda_1) - g(lambda_0) and f_ext(lambda_1) -
f_ext(lambda_0); one linear solve per load step): the interior follows the boundary along the
tangent instead of being pulled after it by the pseudo-dynamics; with ``"extrapolate"`` du is the
last load step's displacement increment scaled to this one (the tangent answer in the first load
step): no tangent past the peak, where the committed one is noisy. K is the committed tangent,
assembled at the first macro step of every load step; the mass never decreases (the elementwise
maximum is kept), so a stiffening tangent cannot destabilize it. Damping (``relaxation_damping``):

- ``"viscous"``: c = 2 zeta omega_0 with zeta = ``relaxation_zeta`` (1: critical) and omega_0
  the adaptive Rayleigh estimate of the lowest frequency, omega_0^2 = (u^T K^n u) / (u^T M u)
  with the diagonal K^n_ii = -(r^n_i - r^{n-1}_i) / v^{n-1/2}_i (Underwood's);
- ``"kinetic"``: c = 0; when the kinetic energy 1/2 v^T M v falls (its peak was passed) the
  motion restarts from rest with the half step v = M^-1 r / 2 (kinetic damping; zeroing the
  velocity alone pumps the modes with omega^2 > 2 of a scaled mass);
- ``"local"``: c = 0, and the out-of-balance force is reduced by ``relaxation_alpha`` |r_i|
  against the velocity, r_i <- r_i - alpha |r_i| sign(v_i) (Cundall's local damping, as the
  RVEs themselves use). Its sign switch destabilizes the modes near the stability limit, so its
  default mass is larger (``relaxation_mass_safety`` 4 instead of 1.2: omega_max <= 1).

A material point that answers a non-finite stress ends the run with a checkpoint of the last
committed macro step and one message (``ConvergenceError``).
"""

from __future__ import annotations

import logging
import math
import time

import numpy as np

__all__ = ["DynamicRelaxation", "lumped_mass", "step_velocity"]

log = logging.getLogger("femdem.solver")


def lumped_mass(abs_row_sums: np.ndarray, beta: float) -> np.ndarray:
    """M_ii = (beta / 4) sum_j |K_ij| (pseudo-time step 1)."""
    return 0.25 * beta * np.asarray(abs_row_sums, dtype=float)


def mass_safety(opts) -> float:
    """beta: ``relaxation_mass_safety``, or its default for the damping (1.2; 4 for "local")."""
    if opts.relaxation_mass_safety is not None:
        return opts.relaxation_mass_safety
    return 4.0 if opts.relaxation_damping == "local" else 1.2


def step_velocity(v: np.ndarray, r: np.ndarray, mass: np.ndarray, c: float) -> np.ndarray:
    """Central differences with mass-proportional damping c (pseudo-time step 1)."""
    return ((2.0 - c) * v + 2.0 * r / mass) / (2.0 + c)


class DynamicRelaxation:
    """Advances an :class:`~femdem.fe.problem.FE2Problem` over load steps by dynamic relaxation."""

    def __init__(self, problem, opts):
        self.pb = problem
        self.o = opts
        n = problem.n_owned_dofs
        self.free = problem.free
        self.v = np.zeros(n)  # velocities of the owned dofs (free entries used)
        self.mass = None  # lumped mass of the owned dofs
        self.r_prev = None  # previous out-of-balance force (viscous damping)
        self.ke_prev = 0.0  # previous kinetic energy (kinetic damping)
        self.omega0 = 0.0
        self.last_increment = None  # the last load step's displacement increment per unit load factor
        self.lam_committed = 0.0  # load factor of the last committed macro step (or piece of one)
        self.splits = 0  # pieces a refusing point cost (relaxation_max_splits), over the run

    # state for checkpoints (velocities and mass belong to the committed state)
    def state(self) -> dict[str, np.ndarray]:
        st = {"dr::v": self.v.copy(), "dr::scalars": np.array([self.ke_prev, self.omega0])}
        if self.last_increment is not None:
            st["dr::last_increment"] = self.last_increment.copy()
        if self.mass is not None:
            st["dr::mass"] = self.mass.copy()
        if self.r_prev is not None:
            st["dr::r_prev"] = self.r_prev.copy()
        return st

    def load_state(self, arrays: dict) -> None:
        if "dr::v" in arrays:
            self.v = np.asarray(arrays["dr::v"], dtype=float).copy()
            self.ke_prev, self.omega0 = (float(x) for x in arrays["dr::scalars"])
            self.mass = arrays["dr::mass"].copy() if "dr::mass" in arrays else None
            self.r_prev = arrays["dr::r_prev"].copy() if "dr::r_prev" in arrays else None
            inc = arrays.get("dr::last_increment")
            self.last_increment = inc.copy() if inc is not None else None

    def _update_mass(self):
        sums = self.pb.tangent_abs_row_sums()
        m = lumped_mass(sums, mass_safety(self.o))
        free = self.free
        pos = m[free] > 0
        fill = float(np.mean(m[free][pos])) if np.any(pos) else 1.0
        fill = self.pb.comm.allreduce(fill, op=_max())
        m = np.where(m > 0, m, fill)
        self.mass = m if self.mass is None else np.maximum(self.mass, m)

    def _damping(self, r: np.ndarray) -> float:
        o, free = self.o, self.free
        if o.relaxation_damping != "viscous":
            return 0.0
        pb = self.pb
        if self.r_prev is not None:
            vf = self.v[free]
            dr = r[free] - self.r_prev[free]
            ok = np.abs(vf) > 0
            kdiag = np.zeros_like(vf)
            kdiag[ok] = -dr[ok] / vf[ok]
            u = pb.u.x.array[: pb.n_owned_dofs][free]
            num = pb.comm.allreduce(float(np.sum(u * kdiag * u)))
            den = pb.comm.allreduce(float(np.sum(u * self.mass[free] * u)))
            w2 = num / den if den > 0 else 0.0
            self.omega0 = math.sqrt(min(max(w2, 0.0), 4.0))
        return 2.0 * o.relaxation_zeta * self.omega0

    def macro_step(
        self, lam: float, timers: dict, shift: np.ndarray | None = None
    ) -> tuple[bool, str, float]:
        """One pseudo-time step to load factor ``lam`` from the last committed one: velocities,
        displacements (plus ``shift``, the predictor's share of this step, on the free dofs), one
        model update at every point (more where a point refused, see ``relaxation_max_splits``),
        commit. Returns (finite, who, ||R_free||)."""
        pb, o, free = self.pb, self.o, self.free
        tf = time.perf_counter()
        n = pb.n_owned_dofs
        r = -pb.R.array_r[:n].copy()  # out-of-balance force at the committed state (R = f_int - f_ext)
        c = self._damping(r)
        rf = r[free]
        if o.relaxation_damping == "local":
            rf = rf - o.relaxation_alpha * np.abs(rf) * np.sign(self.v[free])
        vnew = self.v.copy()
        vnew[free] = step_velocity(self.v[free], rf, self.mass[free], c)
        if o.relaxation_damping == "kinetic":
            ke = pb.comm.allreduce(float(0.5 * np.sum(self.mass[free] * vnew[free] ** 2)))
            if ke < self.ke_prev:
                # past a peak of the kinetic energy: restart from rest with the half step
                vnew[free] = 0.5 * rf / self.mass[free]
                ke = pb.comm.allreduce(float(0.5 * np.sum(self.mass[free] * vnew[free] ** 2)))
            self.ke_prev = ke
        self.r_prev = r
        self.v = vnew
        step = vnew if shift is None else vnew + shift
        timers["fe"] += time.perf_counter() - tf
        # the step v reaches the points in pieces: all of it at once, and after a point refused
        # (non-finite answer) the rest from the last committed piece in halves, at most
        # relaxation_max_splits times; the macro scheme (v, shift, lam) is unchanged
        lam0 = self.lam_committed
        done, piece, cuts = 0.0, 1.0, 0
        while done < 1.0:
            f = min(piece, 1.0 - done)
            lam_f = lam if done + f >= 1.0 else lam0 + (lam - lam0) * (done + f)
            tf = time.perf_counter()
            pb.advance(step * f if f < 1.0 else step, lam_f)
            timers["fe"] += time.perf_counter() - tf
            ok, who = pb.evaluate(timers)
            if not ok:
                if cuts >= o.relaxation_max_splits:
                    return False, who, math.inf
                pb.rollback()  # back to the last committed piece
                piece, cuts = f / 2, cuts + 1
                log.info("macro step to load factor %.6g: a point refused; piece %g of the step", lam, piece)
                continue
            tm = time.perf_counter()
            pb.commit()
            self.lam_committed = lam_f
            timers["material"] += time.perf_counter() - tm
            done += f
        self.splits += cuts
        return True, who, pb.residual_norm()

    def load_step(self, lam0: float, lam1: float, timers: dict, step: int) -> dict:
        """Ramp the load from lam0 to lam1 over relaxation_steps macro steps, then relax. Returns
        the step's stats (``substeps``: macro steps; ``residual_ratio``: final ||R_free|| / F_ref)
        or raises a ``ValueError`` subclass-free failure through the caller (``ok`` False)."""
        o, pb = self.o, self.pb
        self.lam_committed = lam0
        tf = time.perf_counter()
        pb.residual_at(lam0)  # the committed state's residual (after a restart too)
        pb.assemble_committed_tangent()
        self._update_mass()
        n = o.relaxation_steps
        shift = None
        n_owned = pb.n_owned_dofs
        u_start = pb.u.x.array[:n_owned].copy() if o.relaxation_predictor == "extrapolate" else None
        if o.relaxation_predictor == "extrapolate" and self.last_increment is not None:
            shift = self.last_increment * (lam1 - lam0) / n  # the last step's pattern, scaled
        elif o.relaxation_predictor in ("tangent", "extrapolate"):
            du = pb.boundary_predictor(lam0, lam1)
            if du is None:
                log.warning("relaxation_predictor: the linear solve failed; load step %d without it", step)
            else:
                shift = du / n
        timers["fe"] += time.perf_counter() - tf
        k = 0
        res = []
        ratio = 0.0
        while True:
            lam = lam0 + (lam1 - lam0) * min(k + 1, n) / n
            ok, who, r = self.macro_step(lam, timers, shift if k < n else None)
            k += 1
            if not ok:
                return {"ok": False, "who": who, "substeps": k, "lam_committed": self.lam_committed}
            res.append(r)
            if k >= n:
                f_ref = pb.reference_force()
                ratio = r / f_ref if f_ref > 0 else 0.0
                if ratio <= o.relaxation_rtol or k >= n + o.relaxation_max_extra:
                    break
        if o.relaxation_predictor == "extrapolate" and lam1 != lam0:
            inc = pb.u.x.array[:n_owned] - u_start
            inc[~self.free] = 0.0  # the Dirichlet dofs follow g(lambda) by themselves
            self.last_increment = inc / (lam1 - lam0)
        return {
            "ok": True,
            "substeps": k,
            "iterations": k,
            "residuals": [res],
            "residual_ratio": ratio,
            "noise_substeps": 0,
            "cuts": 0,
            "backtracks": 0,
            "trust_cuts": 0,
        }


def _max():
    from ._fenics import MPI

    return MPI.MAX
