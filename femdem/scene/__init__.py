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

Modules: :mod:`~femdem.scene.specs` (the frozen specs), :mod:`~femdem.scene.parse` (mesh, BCs,
load, output, checkpoint tables), :mod:`~femdem.scene.solver_options` (``[solver]``),
:mod:`~femdem.scene.presets` (named presets), :mod:`~femdem.scene.loader` (:func:`load_scene`).
"""

from ..validate import SceneError
from .loader import load_scene, scene_summary
from .presets import DEM_PRESET_KNOBS, expand_presets
from .solver_options import SolverOptions
from .specs import (
    COMPONENTS,
    TOP_LEVEL,
    BCSpec,
    CheckpointSpec,
    LoadSpec,
    MaterialSpec,
    MeshSpec,
    OutputSpec,
    RegionSpec,
    Scene,
    Schedule,
)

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
