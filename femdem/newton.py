"""One Newton increment of the FE² problem, and the decisions that steer it.

The decisions are pure functions of numbers (the residual history of an attempt, its tolerances,
the solver knobs), so they are tested without DOLFINx (tests/femdem/test_newton_decisions.py):

- :func:`tolerances`: F_ref = max(||predictor residual||, ||f_int(u_c)||, ||f_ext||), the
  convergence tolerance max(atol, rtol F_ref) and the noise tolerance max(tol, noise_rtol F_ref);
- :func:`after_iterate`: after iterate k with history ``res = [r_0, ..., r_k]``: ``converged``
  (r_k <= tol), ``continue``, or a failure (non-finite, growth beyond divergence_factor F_ref,
  stalled at the noise floor, growth_limit consecutive increases, max_iterations), each failure
  passed through :func:`on_failure`;
- :func:`on_failure`: a failed attempt whose best iterate is inside the noise tolerance is
  accepted at the noise floor (``noise``), otherwise it ``fail``s;
- :func:`first_increment`, :func:`next_load`, :func:`after_attempt`: the load-increment
  control of a load step (grow after a converged substep, cut after a failed one, give up below
  min_load_increment).
- :func:`keeps_previous`, :func:`trust_scale`, :func:`backtrack`: the safeguards of one
  iterate (keep the iterate before the correction, shorten it to the trust region, halve it
  again in the line search);
- :func:`is_new_best`, :func:`accepts_best`: the noise floor's best iterate and its acceptance
  after re-evaluation.

Newton-Raphson per load (sub)step lambda_n -> lambda_{n+1} (u_c, models: last committed state):

    u^0 = u_c;  solve  K du = R(u^k)  with du = u^k - g(lambda_{n+1}) on Gamma_D  (lifting);
    u^{k+1} = u^k - du;  d_eps = B (u^{k+1} - u_c) -> model.update(d_eps) -> sigma_q, D_q.

K is the tangent ``full`` (D_q of the iterate), ``modified`` (committed D_q, once per substep) or
``initial`` (D_q of the initial state, factorized once). Converged when ||R_free|| <= max(atol,
rtol F_ref); F_ref = max(||predictor residual||, ||f_int(u_c)||, ||f_ext||). Diverged on a
non-finite stress/tangent/residual, ||R|| > divergence_factor F_ref, or max_iterations: every model
``rollback()``s, the load increment is multiplied by ``cut_factor`` and retried; below
``min_load_increment`` a checkpoint is written and :class:`femdem.solver.ConvergenceError` raised. After a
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

:func:`solve_increment` is the Newton loop itself (line search, trust region, noise floor): apart
from which safeguards are switched on and whether the linear solve failed, its branches are these
decisions. It talks to DOLFINx only through
the problem object it is given (:class:`femdem.fe.problem.FE2Problem`), so this module imports no
DOLFINx.
"""

from __future__ import annotations

import logging
import math
import time
from dataclasses import dataclass, field

import numpy as np

__all__ = [
    "Attempt",
    "Decision",
    "Tolerances",
    "accepts_best",
    "after_attempt",
    "after_iterate",
    "backtrack",
    "best_residual",
    "first_increment",
    "is_new_best",
    "keeps_previous",
    "next_load",
    "on_failure",
    "solve_increment",
    "tolerances",
    "trailing_growth",
    "trust_scale",
]

log = logging.getLogger("femdem.solver")


@dataclass(frozen=True)
class Tolerances:
    f_ref: float
    tol: float
    noise_tol: float

    def ratio(self, r: float) -> float:
        return r / self.f_ref if self.f_ref > 0 else 0.0


@dataclass(frozen=True)
class Decision:
    """``action``: "continue", "converged", "noise" (accept the best iterate) or "fail"."""

    action: str
    reason: str = ""


@dataclass
class Attempt:
    ok: bool
    reason: str = ""
    residuals: list = field(default_factory=list)
    iterations: int = 0
    noise: bool = False  # accepted at the noise floor (noise_rtol), not at rtol
    ratio: float = 0.0  # final |R| / F_ref
    backtracks: int = 0  # line-search halvings in this attempt
    trust_cuts: int = 0  # corrections shortened by max_strain_correction in this attempt


def tolerances(r0: float, f_int_norm: float, f_ext_norm: float, opts) -> Tolerances:
    """F_ref and the two tolerances of an attempt (``opts``: atol, rtol, noise_rtol)."""
    f_ref = max(r0, f_int_norm, f_ext_norm)
    tol = max(opts.atol, opts.rtol * f_ref)
    noise_tol = max(tol, opts.noise_rtol * f_ref) if opts.noise_rtol > 0 else tol
    return Tolerances(f_ref, tol, noise_tol)


def best_residual(res) -> float:
    """Smallest finite residual among the iterates res[1:] (r_0 is the predictor's), inf if none."""
    finite = [r for r in res[1:] if math.isfinite(r)]
    return min(finite) if finite else math.inf


def trailing_growth(res) -> int:
    """How many of the last iterates each raised the residual over its predecessor."""
    n = 0
    for k in range(len(res) - 1, 0, -1):
        if res[k] > res[k - 1]:
            n += 1
        else:
            break
    return n


def on_failure(res, tols: Tolerances, opts, reason: str) -> Decision:
    """A failed attempt: accepted at the noise floor when its best iterate is within noise_tol."""
    if opts.noise_rtol > 0 and best_residual(res) <= tols.noise_tol:
        return Decision("noise", reason)
    return Decision("fail", reason)


def after_iterate(res, tols: Tolerances, opts) -> Decision:
    """The decision after iterate k = len(res) - 1 (``opts``: divergence_factor, noise_rtol,
    stagnation_ratio, growth_limit, max_iterations)."""
    r, k = res[-1], len(res) - 1
    if not math.isfinite(r):
        return on_failure(res, tols, opts, "non-finite residual")
    if r <= tols.tol:
        return Decision("converged")
    if r > opts.divergence_factor * tols.f_ref:
        return on_failure(
            res,
            tols,
            opts,
            f"residual growth (|R| = {r:.3e} > divergence_factor x "
            f"F_ref = {opts.divergence_factor * tols.f_ref:.3e})",
        )
    if opts.noise_rtol > 0 and best_residual(res) <= tols.noise_tol and r > opts.stagnation_ratio * res[-2]:
        return on_failure(res, tols, opts, f"stalled (|R| = {r:.3e} > stagnation_ratio x previous)")
    growing = trailing_growth(res)
    if growing >= opts.growth_limit:
        return on_failure(
            res,
            tols,
            opts,
            f"residual grew in {growing} consecutive iterations "
            f"(growth_limit; |R| = {r:.3e}, tolerance {tols.tol:.3e})",
        )
    if k >= opts.max_iterations:
        return on_failure(
            res,
            tols,
            opts,
            f"no convergence in max_iterations = {opts.max_iterations} "
            f"(|R| = {r:.3e}, tolerance {tols.tol:.3e})",
        )
    return Decision("continue")


def first_increment(sub: float | None, nominal: float) -> float:
    """The first increment tried in a load step: the last one used, capped by the step's size."""
    return nominal if sub is None else min(sub, nominal)


def next_load(lam: float, lam_target: float, sub: float) -> float | None:
    """The next substep's load factor from the committed ``lam`` (None: the step is done)."""
    remaining = lam_target - lam
    if abs(remaining) <= 1e-14 * max(1.0, abs(lam_target)):
        return None
    last = abs(remaining) <= sub * (1.0 + 1e-12)
    return lam_target if last else lam + math.copysign(sub, remaining)


def after_attempt(sub: float, ok: bool, opts) -> tuple[float, bool]:
    """(next increment, give up): grow by growth_factor after a converged substep, cut by
    cut_factor after a failed one; give up when the cut increment is below min_load_increment."""
    if ok:
        return sub * opts.growth_factor, False
    new_sub = sub * opts.cut_factor
    return new_sub, new_sub < opts.min_load_increment


def keeps_previous(k: int, opts) -> bool:
    """Whether iterate k's correction starts from a copy of the iterate before it: from the second
    iterate on, when a line search or the trust region may shorten the correction."""
    return k > 1 and (opts.line_search or opts.max_strain_correction > 0)


def trust_scale(big: float, limit: float) -> float | None:
    """The trust region (``max_strain_correction`` = ``limit``): a correction that changes some
    point's strain by ``big`` is scaled by limit / big when big > limit; None: it is inside."""
    return limit / big if big > limit else None


def backtrack(r: float, r_prev: float, halvings: int, opts) -> bool:
    """Line search: halve the correction again when its residual ``r`` (non-finite included) did
    not fall below the previous iterate's ``r_prev`` and fewer than line_search_max halvings
    were made."""
    return not (r < r_prev) and halvings < opts.line_search_max


def is_new_best(r: float, r_best: float, opts) -> bool:
    """Noise floor (noise_rtol > 0): whether iterate residual ``r`` is the attempt's best so far."""
    return opts.noise_rtol > 0 and r < r_best


def accepts_best(r: float, tols: Tolerances) -> bool:
    """Noise floor: the best iterate, re-evaluated to residual ``r``, is accepted when r <=
    noise_tol (a non-finite r is not)."""
    return r <= tols.noise_tol


def solve_increment(problem, lam_new: float, opts, timers: dict, step: int) -> Attempt:
    """Newton from the committed state to load factor ``lam_new`` (the models end at the last
    iterate evaluated; the caller commits or rolls back). ``step``: the 1-based load step, for
    the log."""
    tf = time.perf_counter()
    r0, f_int_norm, f_ext_norm = problem.begin_increment(
        lam_new, assemble=opts.tangent in ("full", "modified")
    )
    tols = tolerances(r0, f_int_norm, f_ext_norm, opts)
    res = [r0]
    best_r, best_u = math.inf, None  # the best iterate, for the noise floor
    counts = {"backtracks": 0, "trust_cuts": 0}
    timers["fe"] += time.perf_counter() - tf

    def finish(dec: Decision, k: int) -> Attempt:
        if dec.action == "noise":
            return _accept_best(problem, best_r, best_u, tols, res, k, dec.reason, timers, step, counts)
        return Attempt(False, dec.reason, res, k, ratio=tols.ratio(res[-1]), **counts)

    for k in range(1, opts.max_iterations + 1):
        tf = time.perf_counter()
        reason = problem.solve_correction()
        if reason < 0:
            timers["fe"] += time.perf_counter() - tf
            return finish(on_failure(res, tols, opts, f"linear solver failed (KSP reason {reason})"), k)
        u_prev = problem.u_copy() if keeps_previous(k, opts) else None
        if k == 1 and opts.max_strain_correction > 0:
            counts["trust_cuts"] += problem.limit_first_correction(opts.max_strain_correction)
        problem.set_iterate(None, 1.0)
        alpha = 1.0
        if u_prev is not None and opts.max_strain_correction > 0:
            # trust region: no point's strain may change by more than max_strain_correction
            # in one correction (the first iterate: limit_first_correction)
            big = problem.max_abs(problem.strain_increments() - problem.last_deps)
            scale = trust_scale(big, opts.max_strain_correction)
            if scale is not None:
                alpha = scale
                problem.set_iterate(u_prev, alpha)
                counts["trust_cuts"] += 1
        timers["fe"] += time.perf_counter() - tf
        ok, who = problem.evaluate(timers)
        r = problem.residual_norm() if ok else math.inf
        # backtracking line search (from the second iterate on, as above)
        back = 0
        if not opts.line_search:
            u_prev = None
        while u_prev is not None and backtrack(r, res[-1], back, opts):
            alpha *= 0.5
            back += 1
            problem.set_iterate(u_prev, alpha)
            ok, who = problem.evaluate(timers)
            r = problem.residual_norm() if ok else math.inf
        counts["backtracks"] += back
        if not ok:
            return finish(
                on_failure(
                    res,
                    tols,
                    opts,
                    "non-finite stress or tangent from the material "
                    f"model{' of region(s) ' + who if who else ' (on another rank)'}",
                ),
                k,
            )
        tf = time.perf_counter()
        res.append(r)
        if is_new_best(r, best_r, opts):
            best_r, best_u = r, problem.u_copy()
        dec = after_iterate(res, tols, opts)
        if dec.action == "converged":
            timers["fe"] += time.perf_counter() - tf
            return Attempt(True, "", res, k, ratio=tols.ratio(r), **counts)
        if dec.action != "continue":
            timers["fe"] += time.perf_counter() - tf
            return finish(dec, k)
        if opts.tangent == "full":
            problem.assemble_tangent()
        problem.rhs(with_lifting=False)
        timers["fe"] += time.perf_counter() - tf
    raise AssertionError("after_iterate ends every attempt by max_iterations")  # pragma: no cover


def _accept_best(problem, r_best, u_best, tols: Tolerances, res, k, why, timers, step, counts) -> Attempt:
    """Noise floor: re-evaluate the best iterate (deterministic models) and accept it."""
    if not np.array_equal(u_best, problem.u_copy()):
        problem.set_u(u_best)
        ok, _ = problem.evaluate(timers)
        r = problem.residual_norm() if ok else math.inf
        k += 1
        if not accepts_best(r, tols):
            return Attempt(
                False,
                f"{why}; the best iterate (|R| = {r_best:.3e}) re-evaluated "
                f"to |R| = {r:.3e} > noise tolerance {tols.noise_tol:.3e}",
                res + [r],
                k,
                ratio=tols.ratio(r),
                **counts,
            )
        res = res + [r]
    else:
        r = r_best
    if problem.comm.rank == 0:
        log.info("step %d: accepted at the noise floor (|R|/F_ref = %.3g; %s)", step, tols.ratio(r), why)
    return Attempt(True, why, res, k, noise=True, ratio=tols.ratio(r), **counts)
