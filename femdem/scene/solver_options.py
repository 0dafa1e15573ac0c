"""The macroscale solver's knobs: :class:`SolverOptions` (scene table ``[solver]``) and their
reader."""

from __future__ import annotations

from dataclasses import dataclass, field

from ..validate import Table, fail

__all__ = ["SolverOptions"]


@dataclass(frozen=True)
class SolverOptions:
    """Macroscale solver knobs (scene table ``[solver]``).

    Attributes:
        degree: Lagrange degree of the displacement (1 or 2). Default 1.
        quadrature_degree: degree of the Gauss rule that carries stress and tangent (each point is
            one material point, so one RVE in FE²). Default (None): 2 (degree - 1) on simplices
            (1 point per P1 triangle/tet, exact stiffness for affine cells), 2 degree on
            quadrilaterals/hexahedra (full Gauss integration).
        tangent: "full" (Newton-Raphson, tangent reassembled every iterate), "modified"
            (tangent of the committed state, assembled once per (sub)step), "initial" (the tangent
            of the initial state, assembled and factorized once). Default "full".
        atol: absolute residual tolerance (force units, Euclidean norm over free dofs). 1e-12.
        rtol: relative tolerance: converged when ||R_free|| <= max(atol, rtol * F_ref) with
            F_ref = max(||predictor residual||, ||f_int||, ||f_ext||) of the step. 1e-8.
        max_iterations: Newton iterations per (sub)step before it counts as diverged. 25.
        divergence_factor: diverged when ||R|| > divergence_factor * F_ref. 1e6.
        growth_limit: diverged after this many consecutive iterations in which ||R|| grew. 3.
        cut_factor: load-increment multiplier after a divergence (0 < c < 1). 0.5.
        growth_factor: increment multiplier after a converged substep (>= 1), capped by what is
            left of the load step. 2.0.
        min_load_increment: smallest load-factor increment tried before giving up (after
            writing a checkpoint). 1e-6.
        petsc_options: options of the linear solver (prefix-free PETSc option names). Default
            direct LU (MUMPS when PETSc has it).
        noise_rtol: noise-floor tolerance for material models whose stress carries noise (DEM
            RVEs: a chaotic packing answers neighbouring strains with stresses that differ by
            more than round-off, so Newton stalls at a floor instead of converging). 0 (off) or
            >= rtol. When an attempt stalls (see stagnation_ratio) or fails by growth or
            max_iterations, but its best iterate reached ||R|| <= noise_rtol F_ref, that iterate
            is re-evaluated (the models are deterministic) and accepted. Such substeps are
            counted in the ``noise_substeps`` column: they are accepted at the looser tolerance,
            never reported as converged at rtol. Default 0.
        stagnation_ratio: with noise_rtol > 0, an iterate whose residual is above
            stagnation_ratio x the previous one (Newton no longer contracts) ends the attempt as
            stalled, once the best iterate is inside the noise tolerance. In (0, 1]. 0.7.
        line_search: backtracking line search from the second Newton iterate on: a correction
            that does not lower ||R|| is halved (each halving is one more model update). False.
        line_search_max: most halvings per iterate (0-20). 4.
        max_strain_correction: trust region: a Newton correction that would change some Gauss
            point's strain (any Voigt component) by more than this is scaled down to it; on the
            first iterate only the part correcting the committed out-of-balance force (the
            Dirichlet lifting is applied whole). 0 (off).
        method: macro driver. "newton" (the Newton-Raphson substeps above) or
            "dynamic_relaxation" (femdem/relaxation.py: explicit central differences in
            pseudo-time with a lumped, scaled mass and damping, one RVE update per macro step and
            no Newton to stall past a peak; the Newton knobs are then unused). Default "newton".
        relaxation_steps: dynamic relaxation: macro steps over which each load step's load is
            ramped (each is one update of every material point). 20.
        relaxation_damping: "viscous" (mass-proportional, relaxation_zeta of the critical damping
            of the adaptive lowest-frequency estimate), "kinetic" (velocities zeroed at each peak
            of the kinetic energy) or "local" (Cundall: the out-of-balance force reduced by
            relaxation_alpha of its size against the velocity). Default "viscous".
        relaxation_zeta: fraction of critical damping of "viscous" (> 0). 1.0.
        relaxation_alpha: local damping coefficient of "local", in (0, 1). 0.7.
        relaxation_mass_safety: beta of the scaled mass M_ii = beta / 4 sum_j |K_ij| (pseudo-time
            step 1; > 1 keeps central differences stable by Gershgorin's bound). Default 1.2, and
            4 with relaxation_damping = "local" (its sign switch needs omega_max <= 1).
        relaxation_rtol: after the ramp, macro steps at the step's final load continue until
            ||R_free|| <= relaxation_rtol F_ref (F_ref = max(||f_int||, ||f_ext||)), at most
            relaxation_max_extra of them; the step's residual_ratio column records where it ended.
            0.05.
        relaxation_max_extra: most extra macro steps per load step (0: the ramp only). 20.
        relaxation_predictor: how the free dofs follow a load step's boundary increment during
            its ramp. "none": only through the pseudo-dynamics (the boundary moves, the interior
            is pulled along by the out-of-balance force, so the material next to a moving platen
            is strained first and, with path-dependent RVEs, stays ahead: docs/localization.md);
            "tangent": each ramp macro step also moves the free dofs by 1/relaxation_steps of the
            committed tangent's answer to the step's Dirichlet and traction increment (one linear
            solve per load step), and the pseudo-dynamics relax what that predictor leaves out of
            balance; "extrapolate": the same with the last load step's displacement increment,
            scaled to this one's load increment, as the predictor (the tangent's in the first
            load step): past a peak the committed tangent is noisy and its answer can overlap
            the grains of an RVE, the last increment cannot be far off. Default "none".
        relaxation_max_splits: a macro step whose update a material point refuses (a non-finite
            answer, e.g. an RVE OverlapError) hands the rest of its displacement step to the points
            again in halves, from the last committed piece, at most this many times before the run
            stops (the macro scheme is unchanged; a run no point refuses is unchanged). 0.
        nonlocal_length: internal length l (m) of the nonlocal average of the strain increment
            handed to the material points (femdem/fe/nonlocal_average.py; a localization limiter,
            docs/localization.md): each point gets the volume average of its neighbours' increments
            weighted by exp(-r^2 / (2 l^2)), normalized. 0 (off: the local increment).
    """

    degree: int = 1
    quadrature_degree: int | None = None
    tangent: str = "full"
    atol: float = 1e-12
    rtol: float = 1e-8
    max_iterations: int = 25
    divergence_factor: float = 1e6
    growth_limit: int = 3
    cut_factor: float = 0.5
    growth_factor: float = 2.0
    min_load_increment: float = 1e-6
    petsc_options: dict = field(default_factory=dict)
    noise_rtol: float = 0.0
    stagnation_ratio: float = 0.7
    line_search: bool = False
    line_search_max: int = 4
    max_strain_correction: float = 0.0
    method: str = "newton"
    relaxation_steps: int = 20
    relaxation_damping: str = "viscous"
    relaxation_zeta: float = 1.0
    relaxation_alpha: float = 0.7
    relaxation_mass_safety: float | None = None
    relaxation_rtol: float = 0.05
    relaxation_max_extra: int = 20
    nonlocal_length: float = 0.0
    relaxation_predictor: str = "none"
    relaxation_max_splits: int = 0


def _solver(t: Table | None) -> SolverOptions:
    if t is None:
        return SolverOptions()
    degree = t.integer("degree", 1, minimum=1, maximum=2)
    qd = t.integer("quadrature_degree", None, minimum=0, maximum=12)
    tangent = t.string("tangent", "full", choices=("full", "modified", "initial"))
    atol = t.number("atol", 1e-12, minimum=0.0)
    rtol = t.number("rtol", 1e-8, minimum=0.0, maximum=1.0, exclusive_max=True)
    if atol == 0.0 and rtol == 0.0:
        raise fail(t.field("rtol"), rtol, f"> 0 when {t.field('atol')} = 0")
    maxit = t.integer("max_iterations", 25, minimum=1, maximum=10_000)
    divf = t.number("divergence_factor", 1e6, minimum=1.0, exclusive_min=True)
    glim = t.integer("growth_limit", 3, minimum=1, maximum=10_000)
    cut = t.number("cut_factor", 0.5, minimum=0.0, maximum=1.0, exclusive_min=True, exclusive_max=True)
    grow = t.number("growth_factor", 2.0, minimum=1.0)
    mininc = t.number("min_load_increment", 1e-6, minimum=0.0, exclusive_min=True)
    noise = t.number("noise_rtol", 0.0, minimum=0.0, maximum=1.0, exclusive_max=True)
    if 0.0 < noise < rtol:
        raise fail(t.field("noise_rtol"), noise, f"0 (off) or >= {t.field('rtol')} = {rtol:g}")
    stag = t.number("stagnation_ratio", 0.7, minimum=0.0, maximum=1.0, exclusive_min=True)
    ls = t.boolean("line_search", False)
    lsmax = t.integer("line_search_max", 4, minimum=0, maximum=20)
    trust = t.number("max_strain_correction", 0.0, minimum=0.0)
    method = t.string("method", "newton", choices=("newton", "dynamic_relaxation"))
    dr_steps = t.integer("relaxation_steps", 20, minimum=1, maximum=1_000_000)
    dr_damp = t.string("relaxation_damping", "viscous", choices=("viscous", "kinetic", "local"))
    dr_zeta = t.number("relaxation_zeta", 1.0, minimum=0.0, exclusive_min=True, maximum=10.0)
    dr_alpha = t.number(
        "relaxation_alpha", 0.7, minimum=0.0, maximum=1.0, exclusive_min=True, exclusive_max=True
    )
    dr_beta = t.number("relaxation_mass_safety", None, minimum=1.0, exclusive_min=True, maximum=100.0)
    dr_rtol = t.number("relaxation_rtol", 0.05, minimum=0.0, maximum=1.0)
    dr_extra = t.integer("relaxation_max_extra", 20, minimum=0, maximum=1_000_000)
    nl_len = t.number("nonlocal_length", 0.0, minimum=0.0)
    dr_pred = t.string("relaxation_predictor", "none", choices=("none", "tangent", "extrapolate"))
    dr_splits = t.integer("relaxation_max_splits", 0, minimum=0, maximum=30)
    popt = {}
    pt = t.table("petsc", None)
    if pt is not None:
        for k in list(pt.data):
            v = pt.raw(k)
            if not isinstance(v, (str, int, float, bool)):
                raise fail(pt.field(k), v, "a string, number or boolean PETSc option value")
            popt[k.lstrip("-")] = v
        pt.done()
    t.done()
    return SolverOptions(
        degree,
        qd,
        tangent,
        atol,
        rtol,
        maxit,
        divf,
        glim,
        cut,
        grow,
        mininc,
        popt,
        noise,
        stag,
        ls,
        lsmax,
        trust,
        method,
        dr_steps,
        dr_damp,
        dr_zeta,
        dr_alpha,
        dr_beta,
        dr_rtol,
        dr_extra,
        nl_len,
        dr_pred,
        dr_splits,
    )
