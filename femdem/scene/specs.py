"""The frozen value objects of a validated FE² scene (:class:`Scene` and its parts) and the
scene's fixed vocabularies. Pure Python."""

from __future__ import annotations

from dataclasses import dataclass, field

from ..predicates import Predicate, side_predicate
from .solver_options import SolverOptions

__all__ = [
    "COMPONENTS",
    "TOP_LEVEL",
    "MeshSpec",
    "MaterialSpec",
    "RegionSpec",
    "Schedule",
    "BCSpec",
    "LoadSpec",
    "SolverOptions",
    "OutputSpec",
    "CheckpointSpec",
    "Scene",
]

COMPONENTS = ("x", "y", "z")
_CELL_ALIASES = {"tri": "triangle", "quad": "quadrilateral", "tet": "tetrahedron", "hex": "hexahedron"}
_CELLS = {2: ("triangle", "quadrilateral"), 3: ("tetrahedron", "hexahedron")}
_DIAGONALS = ("left", "right", "crossed", "left/right", "right/left")
TOP_LEVEL = ("scene", "mesh", "materials", "regions", "bcs", "load", "solver", "output", "checkpoint")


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
