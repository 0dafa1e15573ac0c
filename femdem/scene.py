"""FE² scene files (TOML): parsing and validation.

:func:`load_scene` turns a TOML file (or an equivalent dict) into a frozen :class:`Scene`. Every
field is checked here, before any mesh is built or model created; a bad field raises
:class:`~femdem.validate.SceneError` whose message names the field (``bcs[1].side``), the value and
what is allowed. Unknown keys are errors. Pure Python: no DOLFINx.

Schema (defaults in parentheses; see ``scenes/fe2_*.toml`` for complete examples)::

    [scene]            name ("scene" or the file stem), description (""), preset (none; fast,
                       balanced or accurate: fills dem knobs and solver.rtol left unset)
    [mesh]             kind = "rectangle" | "box" | "file"
                       rectangle/box: min, max (lists of dim numbers), cells (dim ints >= 1),
                                      cell_type ("triangle" 2D / "tetrahedron" 3D; also
                                      "quadrilateral", "hexahedron"; aliases tri, quad, tet, hex),
                                      diagonal ("right"; triangles: left, right, crossed,
                                      left/right, right/left)
                       file: path (.xdmf read by DOLFINx; a gmsh .msh with named physical
                             groups read by dolfinx.io.gmsh with its cell and facet tags; any other
                             .msh or meshio format read by meshio on rank 0 and distributed by
                             DOLFINx), dim (2 | 3, required), xdmf_mesh_name ("mesh")
                       tolerance (1e-8, relative to the bounding-box diagonal)
    [materials.NAME]   model = registered model name ("linear_elastic", ...); other keys are the
                       model's parameters, validated by the model's PARAMS schema
    [[regions]]        name, material (a [materials] key), where (predicate, see
                       femdem.predicates); a cell takes the first region whose predicate holds at
                       its midpoint (a `group` predicate: the cells of that physical group).
                       Omitted: one region "all" (needs exactly one material).
    [[bcs]]            type = "displacement" | "platen" | "affine" | "pressure" | "traction";
                       side (named side) or where (predicate on facet vertices, or a physical
                       group of facets: where = {type = "group", name = "footing"});
                       schedule ("ramp" | "constant" | [[load_factor, multiplier], ...])
                       displacement: value = {x = .., y = .., z = ..} (components to prescribe),
                                     nodes (false; true: select dofs whose coordinates satisfy
                                     `where`, e.g. to pin a corner)
                       platen: displacement (normal component along the side's axis), rough
                               (false: smooth, normal component only; true: all components),
                               tangential ([0, ..]: rough platen tangential displacement),
                               component ("x"/"y"/"z", required with `where`)
                       affine: gradient (dim x dim H), offset (zeros): u = s (H x + c); side
                               defaults to "boundary"
                       pressure: value (p > 0 compresses: traction t = -p n)
                       traction: value (dim numbers, traction vector)
    [load]             steps (10) and final (1.0): load factors final * k / steps, k = 1..steps;
                       or factors = [l1, l2, ...] (explicit, consecutive values distinct)
    [solver]           see SolverOptions (degree, quadrature_degree, tangent, atol, rtol, ...);
                       [solver.petsc] PETSc options for the linear solver
    [output]           see OutputSpec (dir, fields, fields_every, reactions, csv, plot, ...)
    [checkpoint]       every (0 = off), dir (<output.dir>/checkpoints), keep (2)
"""

from __future__ import annotations

import os
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from . import materials as _materials
from .groups import physical_groups
from .predicates import SIDES, Predicate, parse_predicate, parse_side, side_axis, side_predicate, sides_for
from .validate import REQUIRED, SceneError, Table, check_matrix, check_vector, fail

__all__ = [
    "Scene",
    "MeshSpec",
    "MaterialSpec",
    "RegionSpec",
    "BCSpec",
    "Schedule",
    "LoadSpec",
    "SolverOptions",
    "OutputSpec",
    "CheckpointSpec",
    "load_scene",
    "SceneError",
    "COMPONENTS",
]

COMPONENTS = ("x", "y", "z")
_CELL_ALIASES = {"tri": "triangle", "quad": "quadrilateral", "tet": "tetrahedron", "hex": "hexahedron"}
_CELLS = {2: ("triangle", "quadrilateral"), 3: ("tetrahedron", "hexahedron")}
_DIAGONALS = ("left", "right", "crossed", "left/right", "right/left")
TOP_LEVEL = ("scene", "mesh", "materials", "regions", "bcs", "load", "solver", "output", "checkpoint")


# ------------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class MeshSpec:
    kind: str
    dim: int
    min: tuple = ()
    max: tuple = ()
    cells: tuple = ()
    cell_type: str = "triangle"
    diagonal: str = "right"
    path: str | None = None
    xdmf_mesh_name: str = "mesh"
    tolerance: float = 1e-8


@dataclass(frozen=True)
class MaterialSpec:
    name: str
    model: str
    params: dict


@dataclass(frozen=True)
class RegionSpec:
    name: str
    material: str
    where: Predicate


@dataclass(frozen=True)
class Schedule:
    """Piecewise-linear multiplier m(load factor); constant beyond the first/last point."""

    points: tuple = ((0.0, 0.0), (1.0, 1.0))
    kind: str = "ramp"

    def __call__(self, lam: float) -> float:
        if self.kind == "ramp":
            return float(lam)
        if self.kind == "constant":
            return 1.0
        xs = [p[0] for p in self.points]
        ys = [p[1] for p in self.points]
        if lam <= xs[0]:
            return ys[0]
        if lam >= xs[-1]:
            return ys[-1]
        for k in range(1, len(xs)):
            if lam <= xs[k]:
                w = (lam - xs[k - 1]) / (xs[k] - xs[k - 1])
                return (1.0 - w) * ys[k - 1] + w * ys[k]
        return ys[-1]  # pragma: no cover


@dataclass(frozen=True)
class BCSpec:
    """One boundary condition (see the module docstring for the scene keys).

    ``values`` maps component index -> prescribed value at multiplier 1 (displacement/platen);
    ``gradient``/``offset`` for affine; ``traction`` (vector) or ``pressure`` for Neumann BCs.
    """

    kind: str
    label: str
    side: str | None = None
    where: Predicate | None = None
    nodes: bool = False
    values: tuple = ()  # ((component, value), ...)
    gradient: tuple | None = None
    offset: tuple | None = None
    traction: tuple | None = None
    pressure: float | None = None
    schedule: Schedule = field(default_factory=Schedule)

    @property
    def is_dirichlet(self) -> bool:
        return self.kind in ("displacement", "platen", "affine")

    @property
    def facet_predicate(self) -> Predicate:
        return side_predicate(self.side) if self.side is not None else self.where


@dataclass(frozen=True)
class LoadSpec:
    factors: tuple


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


@dataclass(frozen=True)
class OutputSpec:
    """Outputs (scene table ``[output]``).

    Attributes:
        dir: output folder (relative to the working directory). Default "results/<scene.name>".
        fields: write XDMF fields (displacement, DG0 stress/strain and diagnostics). True.
        fields_every: write fields every N load steps (and at the last). 1.
        reactions: named sides (or physical groups of facets of a gmsh mesh, e.g. a footing) whose
            reaction force (all components) and mean displacement go into the CSV. Default: every
            side with a Dirichlet BC.
        csv: write ``reactions.csv`` (rewritten after every step). True.
        plot: write ``reactions.png`` at the end. True.
        plot_x, plot_y: CSV columns plotted as they are. Default (neither given): the axial
            strain (%) against the platen force (kN/m in 2D, kN in 3D) and the mean axial or
            deviator stress (kPa) of ``plot_side``, compression positive.
        plot_side: the side of that plot: the first reaction side with a moving platen, else the
            first reaction side (None when plot_x / plot_y are given).
        log_steps: rank 0 logs one line per step (times, imbalance, iterations). True.
    """

    dir: str = "results/scene"
    fields: bool = True
    fields_every: int = 1
    reactions: tuple = ()
    csv: bool = True
    plot: bool = True
    plot_x: str | None = None
    plot_y: str | None = None
    plot_side: str | None = None
    log_steps: bool = True


@dataclass(frozen=True)
class CheckpointSpec:
    every: int = 0
    dir: str | None = None
    keep: int = 2


@dataclass(frozen=True)
class Scene:
    name: str
    description: str
    mesh: MeshSpec
    materials: dict
    regions: tuple
    bcs: tuple
    load: LoadSpec
    solver: SolverOptions
    output: OutputSpec
    checkpoint: CheckpointSpec
    base_dir: str = "."
    long_run: bool = False

    @property
    def dim(self) -> int:
        return self.mesh.dim


# ------------------------------------------------------------------------------------------------
def _mesh(t: Table, base_dir: str) -> MeshSpec:
    kind = t.string("kind", choices=("rectangle", "box", "file"))
    tol = t.number("tolerance", 1e-8, minimum=0.0, exclusive_min=True, maximum=1e-2)
    if kind == "file":
        path = t.string("path")
        dim = t.integer("dim", minimum=2, maximum=3)
        name = t.string("xdmf_mesh_name", "mesh")
        full = path if os.path.isabs(path) else os.path.join(base_dir, path)
        if not os.path.isfile(full):
            raise fail(t.field("path"), path, f"an existing mesh file (looked for {full})")
        try:
            physical_groups(full)
        except (OSError, ValueError) as e:
            raise fail(
                t.field("path"), path, f"a gmsh .msh file whose physical groups can be read ({e})"
            ) from None
        t.done()
        return MeshSpec("file", dim, path=full, xdmf_mesh_name=name, tolerance=tol)
    dim = 2 if kind == "rectangle" else 3
    lo = t.vector("min", length=dim)
    hi = t.vector("max", length=dim)
    if any(b <= a for a, b in zip(lo, hi)):
        raise fail(t.field("max"), hi, f"componentwise > {t.field('min')} = {lo}")
    cells = t.raw("cells")
    if (
        not isinstance(cells, list)
        or len(cells) != dim
        or not all(isinstance(c, int) and not isinstance(c, bool) and c >= 1 for c in cells)
    ):
        raise fail(t.field("cells"), cells, f"a list of {dim} integers >= 1")
    ct = t.string("cell_type", _CELLS[dim][0], choices=_CELLS[dim], aliases=_CELL_ALIASES)
    diag = t.string("diagonal", "right", choices=_DIAGONALS)
    if t.has("diagonal") and ct != "triangle":
        raise fail(t.field("diagonal"), diag, "no diagonal unless cell_type = 'triangle'")
    t.done()
    return MeshSpec(kind, dim, tuple(lo), tuple(hi), tuple(cells), ct, diag, tolerance=tol)


def _schedule(fieldname: str, v: Any) -> Schedule:
    if v == "ramp":
        return Schedule(kind="ramp")
    if v == "constant":
        return Schedule(((0.0, 1.0), (1.0, 1.0)), kind="constant")
    want = "'ramp', 'constant' or a list of [load_factor, multiplier] pairs with increasing load factors"
    if not isinstance(v, list) or len(v) < 1:
        raise fail(fieldname, v, want)
    pts = []
    for p in v:
        try:
            a, b = check_vector(fieldname, p, 2)
        except SceneError:
            raise fail(fieldname, v, want) from None
        pts.append((a, b))
    if any(pts[k][0] >= pts[k + 1][0] for k in range(len(pts) - 1)):
        raise fail(fieldname, v, want)
    return Schedule(tuple(pts), kind="table")


def _component(fieldname: str, v: Any, dim: int) -> int:
    if v not in COMPONENTS[:dim]:
        raise fail(fieldname, v, f"one of {', '.join(map(repr, COMPONENTS[:dim]))}")
    return COMPONENTS.index(v)


def _bc(t: Table, dim: int, index: int, groups: dict | None = None, mesh_path: str | None = None) -> BCSpec:
    kinds = ("displacement", "platen", "affine", "pressure", "traction")
    kind = t.string("type", choices=kinds)
    has_side, has_where = t.has("side"), t.has("where")
    default_side = "boundary" if kind == "affine" else None
    if has_side and has_where:
        raise fail(
            t.field("where"),
            t.data["where"],
            f"either side or where, not both ({t.field('side')} = {t.data['side']!r} is given)",
        )
    side = None
    where = None
    if has_where:
        # a group of facets (one dimension less than the mesh); any lower dimension with nodes = true
        use = "nodes" if kind == "displacement" and t.data.get("nodes") is True else "facets"
        where = parse_predicate(t.raw("where"), t.field("where"), dim, groups, use, mesh_path)
    else:
        side = t.custom("side", default_side if default_side else None, lambda f, v: parse_side(f, v, dim))
        if side is None:
            raise SceneError(
                f"{t.field('side')} is missing: {kind} BCs need `side` (one of "
                f"{', '.join(map(repr, sides_for(dim)))}) or `where` (a predicate)"
            )
    schedule = t.custom("schedule", Schedule(), _schedule)
    label = side if side is not None else f"bc{index}"
    nodes = False
    values: list = []
    gradient = offset = traction = pressure = None
    if kind == "displacement":
        vt = t.table("value")
        for c in COMPONENTS[:dim]:
            if vt.has(c):
                values.append((COMPONENTS.index(c), vt.number(c)))
        vt.done()
        if not values:
            raise fail(
                t.field("value"),
                t.data["value"],
                f"at least one of the components {', '.join(COMPONENTS[:dim])}",
            )
        nodes = t.boolean("nodes", False)
        if nodes and where is None:
            raise fail(t.field("nodes"), True, "false unless `where` selects the nodes")
    elif kind == "platen":
        disp = t.number("displacement")
        rough = t.boolean("rough", False)
        if side is not None:
            if side == "boundary":
                raise fail(t.field("side"), side, "a named side (a platen has one normal)")
            axis = side_axis(side)
            if t.has("component"):
                ax2 = t.custom("component", None, lambda f, v: _component(f, v, dim))
                if ax2 != axis:
                    raise fail(
                        t.field("component"),
                        COMPONENTS[ax2],
                        f"{COMPONENTS[axis]!r} (the normal of side {side!r}) or nothing",
                    )
        else:
            axis = t.custom("component", None, lambda f, v: _component(f, v, dim))
            if axis is None:
                raise SceneError(
                    f"{t.field('component')} is missing: a platen given by `where` "
                    f"needs its normal component ('x', 'y' or 'z')"
                )
        values.append((axis, disp))
        tang = t.vector("tangential", None, length=dim - 1)
        if tang is not None and not rough:
            raise fail(t.field("tangential"), tang, "nothing for a smooth platen (rough = false)")
        if rough:
            others = [c for c in range(dim) if c != axis]
            for c, v in zip(others, tang or [0.0] * (dim - 1)):
                values.append((c, v))
    elif kind == "affine":
        gradient = tuple(
            tuple(r) for r in t.custom("gradient", REQUIRED, lambda f, v: check_matrix(f, v, dim, dim))
        )
        offset = tuple(t.vector("offset", [0.0] * dim, length=dim))
    elif kind == "pressure":
        pressure = t.number("value")
    else:
        traction = tuple(t.vector("value", length=dim))
    t.done()
    return BCSpec(
        kind, label, side, where, nodes, tuple(values), gradient, offset, traction, pressure, schedule
    )


def _load(t: Table | None) -> LoadSpec:
    if t is None:
        return LoadSpec(tuple(k / 10 for k in range(1, 11)))
    if t.has("factors"):
        for k in ("steps", "final"):
            if t.has(k):
                raise fail(t.field(k), t.data[k], "nothing when `factors` is given")
        f = t.vector("factors")
        if not f:
            raise fail(t.field("factors"), f, "a non-empty list of load factors")
        prev = 0.0
        for k, v in enumerate(f):
            if v == prev:
                raise fail(
                    t.field("factors"),
                    f,
                    f"consecutive distinct values (entry {k} = {v} repeats the previous load factor {prev})",
                )
            prev = v
        t.done()
        return LoadSpec(tuple(f))
    n = t.integer("steps", 10, minimum=1, maximum=10_000_000)
    final = t.number("final", 1.0)
    if final == 0.0:
        raise fail(t.field("final"), final, "a non-zero final load factor")
    t.done()
    return LoadSpec(tuple(final * k / n for k in range(1, n + 1)))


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
    )


def _output(
    t: Table | None, name: str, dim: int, bcs: tuple, groups: dict | None = None, mesh_path: str | None = None
) -> OutputSpec:
    t = t if t is not None else Table({}, "output")
    d = t.string("dir", f"results/{name}")
    if not d.strip():
        raise fail(
            t.field("dir"), d, 'a folder path such as "results/run1" (relative to the working directory)'
        )
    fields_ = t.boolean("fields", True)
    every = t.integer("fields_every", 1, minimum=1)
    dirichlet_sides = []
    for b in bcs:
        if b.is_dirichlet and b.side not in (None, "boundary") and b.side not in dirichlet_sides:
            dirichlet_sides.append(b.side)

    facet_groups = [g.name for g in (groups or {}).values() if g.dim == dim - 1 and g.name not in SIDES]

    def _sides(f, v):
        if not isinstance(v, list):
            raise fail(f, v, f"a list of side names ({', '.join(sides_for(dim) + facet_groups)})")
        out = []
        for k, s in enumerate(v):
            if isinstance(s, str) and s in facet_groups:
                out.append(s)  # a physical group of facets (a footing, a wall)
                continue
            if facet_groups and s not in sides_for(dim):
                raise fail(
                    f"{f}[{k}]",
                    s,
                    f"one of {', '.join(map(repr, sides_for(dim)))} (named sides of the "
                    f"{dim}D bounding box) or of the facet groups {', '.join(map(repr, facet_groups))} "
                    f"of mesh.path = {mesh_path!r}",
                )
            out.append(parse_side(f"{f}[{k}]", s, dim, allow_boundary=False))
        if len(set(out)) != len(out):
            raise fail(f, v, "distinct side names")
        return tuple(out)

    reactions = t.custom("reactions", tuple(dirichlet_sides), _sides)
    csv = t.boolean("csv", True)
    plot = t.boolean("plot", True)
    columns = ["load_factor"]
    for s in reactions:
        for c in COMPONENTS[:dim]:
            columns += [f"u_{s}_{c}", f"F_{s}_{c}"]
    px = t.string("plot_x", None)
    py = t.string("plot_y", None)
    for key, v in (("plot_x", px), ("plot_y", py)):
        if plot and v is not None and v not in columns:
            raise fail(t.field(key), v, f"one of the CSV columns {', '.join(columns)}")
    if (px is None) != (py is None):
        missing = "plot_y" if py is None else "plot_x"
        raise SceneError(
            f"{t.field(missing)} is missing: give both plot_x and plot_y, or neither (the "
            "axial strain against the platen force)"
        )
    side = None
    if px is None and reactions:
        platens = [b.side for b in bcs if b.kind == "platen" and b.side in reactions and b.values[0][1] != 0]
        side = platens[0] if platens else reactions[0]
        if side in facet_groups:
            # a group (a footing): its displacement and force along the platen's component, as they are
            comp = next(
                (
                    COMPONENTS[b.values[0][0]]
                    for b in bcs
                    if b.kind == "platen"
                    and b.where is not None
                    and b.where.kind == "group"
                    and b.where.params["name"] == side
                ),
                COMPONENTS[dim - 1],
            )
            px, py, side = f"u_{side}_{comp}", f"F_{side}_{comp}", None
    log_steps = t.boolean("log_steps", True)
    t.done()
    return OutputSpec(
        d,
        fields_,
        every,
        reactions,
        csv,
        plot and bool(reactions),
        px,
        py,
        plot_side=side,
        log_steps=log_steps,
    )


def _checkpoint(t: Table | None) -> CheckpointSpec:
    if t is None:
        return CheckpointSpec()
    every = t.integer("every", 0, minimum=0)
    d = t.string("dir", None)
    if d is not None and not d.strip():
        raise fail(t.field("dir"), d, "a folder path, or no key (<output.dir>/checkpoints)")
    keep = t.integer("keep", 2, minimum=2)
    t.done()
    return CheckpointSpec(every, d, keep)


#: preset knobs (rve.presets) that are parameters of the ``dem`` material-point model
DEM_PRESET_KNOBS = (
    "n_grains",
    "cells_across",
    "dt_safety",
    "steps_per_increment",
    "relax",
    "unbalanced_tol",
    "tangent",
)


def expand_presets(data: dict, preset: str | None = None) -> dict:
    """Fill knobs from a named preset (rve.presets: fast, balanced, accurate); a new dict.

    The preset comes from ``preset`` (the CLI's ``--preset``, which wins), else from
    ``scene.preset``; a ``dem`` material may name its own with ``preset = "..."``. A preset only
    fills what the scene leaves unset: every knob can still be set by hand. It sets the ``dem``
    knobs of DEM_PRESET_KNOBS (a material with an ``rve`` table: that table, by the RVE scenes'
    expander ``rve.scene.schema.expand_rve_preset``) and ``solver.rtol`` (the preset's
    newton_rtol, :mod:`femdem.presets`).
    """
    import copy

    from rve.scene.schema import expand_rve_preset

    from .presets import PRESETS, apply_preset

    out = copy.deepcopy(data)
    meta = out.get("scene") if isinstance(out.get("scene"), dict) else None
    scene_preset = meta.pop("preset", None) if meta is not None else None
    if preset is not None:
        scene_preset = preset
    where = "--preset" if preset is not None else "scene.preset"
    if scene_preset is not None and scene_preset not in PRESETS:
        raise fail(where, scene_preset, f"one of {sorted(PRESETS)}")
    mats = out.get("materials")
    if isinstance(mats, dict):
        for mname, m in mats.items():
            if not isinstance(m, dict):
                continue
            own = m.pop("preset", None)
            if own is not None and own not in PRESETS:
                raise fail(f"materials.{mname}.preset", own, f"one of {sorted(PRESETS)}")
            name = own if own is not None else scene_preset
            if name is None or m.get("model") != "dem":
                if own is not None and m.get("model") != "dem":
                    raise fail(f"materials.{mname}.preset", own, "a preset on a 'dem' material only")
                continue
            if isinstance(m.get("rve"), dict):  # an RVE table: the RVE scenes' expander
                m["rve"] = expand_rve_preset(m["rve"], name)
                continue
            knobs = apply_preset(name)
            for k in DEM_PRESET_KNOBS:
                m.setdefault(k, knobs[k])
    if scene_preset is not None:
        solver = out.setdefault("solver", {})
        if isinstance(solver, dict):
            solver.setdefault("rtol", apply_preset(scene_preset)["newton_rtol"])
    return out


def load_scene(
    source: str | os.PathLike | dict, base_dir: str | None = None, preset: str | None = None
) -> Scene:
    """Read and validate a scene from a TOML path or a dict (same structure).

    Relative mesh paths are resolved against ``base_dir`` (default: the TOML file's folder, or
    the working directory for a dict). ``preset`` (fast, balanced, accurate) fills the knobs the
    scene leaves unset (see :func:`expand_presets`). Raises :class:`SceneError` on the first bad
    field.
    """
    if isinstance(source, (str, os.PathLike)):
        p = Path(source)
        if not p.is_file():
            raise SceneError(f"scene file {str(p)!r} does not exist")
        try:
            data = tomllib.loads(p.read_text())
        except tomllib.TOMLDecodeError as e:
            raise SceneError(f"scene file {str(p)!r} is not valid TOML: {e}") from None
        except UnicodeDecodeError:
            raise SceneError(
                f"scene file {str(p)!r} is not a text file (binary data at some byte); "
                "allowed: a TOML text file (see scenes/*.toml)"
            ) from None
        except OSError as e:
            raise SceneError(f"scene file {str(p)!r} cannot be read ({e.strerror})") from None
        base = base_dir or str(p.resolve().parent)
        default_name = p.stem
    elif isinstance(source, dict):
        data = source
        base = base_dir or os.getcwd()
        default_name = "scene"
    else:
        raise SceneError(f"scene = {type(source).__name__}: expected a TOML path or a dict")

    data = expand_presets(data, preset)
    top = Table(data, "")
    meta = top.table("scene", None)
    if meta is not None:
        name = meta.string("name", default_name)
        desc = meta.string("description", "")
        long_run = meta.boolean("long_run", False)
        meta.done()
    else:
        name, desc, long_run = default_name, "", False
    if not name or any(ch in name for ch in "/\\") or name in (".", ".."):
        raise fail("scene.name", name, "a non-empty name without path separators")

    mesh_spec = _mesh(top.table("mesh"), base)
    dim = mesh_spec.dim
    groups = physical_groups(mesh_spec.path) if mesh_spec.kind == "file" else {}

    mats_t = top.table("materials")
    materials: dict[str, MaterialSpec] = {}
    for mname in list(mats_t.data):
        mt = mats_t.table(mname)
        model = mt.string("model", choices=_materials.available())
        params = {k: v for k, v in mt.data.items() if k != "model"}
        try:
            validated = _materials.validate(model, params, mt.path)
        except ImportError as e:
            raise fail(mt.field("model"), model, f"an importable model ({e})") from None
        materials[mname] = MaterialSpec(mname, model, validated)
    mats_t.done()
    if not materials:
        raise fail("materials", {}, "at least one [materials.NAME] table")

    regions: list[RegionSpec] = []
    if top.has("regions"):
        rlist = top.list_of_tables("regions")
        if not rlist:
            raise fail("regions", [], "at least one [[regions]] entry (or no `regions` key)")
        for rt in rlist:
            rname = rt.string("name")
            if any(r.name == rname for r in regions):
                raise fail(rt.field("name"), rname, "a region name not used before")
            mat = rt.string("material", choices=tuple(materials))
            where = parse_predicate(
                rt.raw("where", {"type": "all"}), rt.field("where"), dim, groups, "cells", mesh_spec.path
            )
            rt.done()
            regions.append(RegionSpec(rname, mat, where))
    else:
        if len(materials) != 1:
            raise SceneError(
                f"regions is missing: with {len(materials)} materials "
                f"({', '.join(materials)}) [[regions]] must say which goes where"
            )
        regions.append(RegionSpec("all", next(iter(materials)), Predicate("all")))

    bcs = tuple(_bc(bt, dim, k, groups, mesh_spec.path) for k, bt in enumerate(top.list_of_tables("bcs", [])))
    if not any(b.is_dirichlet for b in bcs):
        raise fail(
            "bcs",
            [b.kind for b in bcs],
            "at least one displacement, platen or affine BC (a pure traction problem has rigid-body modes)",
        )
    load = _load(top.table("load", None))
    solver = _solver(top.table("solver", None))
    output = _output(top.table("output", None), name, dim, bcs, groups, mesh_spec.path)
    ckpt = _checkpoint(top.table("checkpoint", None))
    top.done()
    return Scene(
        name, desc, mesh_spec, materials, tuple(regions), bcs, load, solver, output, ckpt, base, long_run
    )


def scene_summary(scene: Scene) -> str:
    """One line per section, for logs."""
    m = scene.mesh
    mesh = f"{m.kind} {m.cells} {m.cell_type}" if m.kind != "file" else f"file {m.path}"
    return (
        f"scene {scene.name!r}: {scene.dim}D, mesh {mesh}; regions "
        f"{', '.join(f'{r.name}={r.material}' for r in scene.regions)}; "
        f"{len(scene.bcs)} BCs; {len(scene.load.factors)} load steps; "
        f"tangent {scene.solver.tangent}"
    )
