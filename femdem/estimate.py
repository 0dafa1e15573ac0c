"""Cost and memory of an FE² scene, estimated from the validated scene before any mesh is built.

cells x points per cell = material points; a ``dem`` point is one RVE of ``n_grains`` grains,
stepped ``steps_per_increment`` times per model update, about ``UPDATES_PER_STEP`` updates per
load step under Newton (its iterates) and ``solver.relaxation_steps`` under dynamic relaxation
(one update per macro step of the ramp; the extra macro steps after it are not counted), plus
its consolidation. The FE side costs ``FE_BYTES_PER_DOF`` per
displacement dof (matrix, direct-solver fill, vectors). Rates and sizes: :mod:`rve.util.cost`.
"""

from __future__ import annotations

import math

from rve.util.cost import PACKING_STEPS, Estimate, rve_cost

__all__ = ["estimate_scene", "UPDATES_PER_STEP", "FE_BYTES_PER_DOF", "FE_SECONDS_PER_DOF"]

#: model updates per load step (Newton iterates, cut-backs): a typical count, not a bound
UPDATES_PER_STEP = 4
#: memory of the macroscale problem per displacement dof (sparse matrix with LU fill, vectors)
FE_BYTES_PER_DOF = 2_000
#: time of one assembly + direct solve per dof (an order of magnitude for small meshes)
FE_SECONDS_PER_DOF = 2.0e-6

_CELLS_PER_BLOCK = {"triangle": 2, "quadrilateral": 1, "tetrahedron": 6, "hexahedron": 1}


def _points_per_cell(cell_type: str, dim: int, degree: int, qdeg: int | None) -> int:
    simplex = cell_type in ("triangle", "tetrahedron")
    q = qdeg if qdeg is not None else (2 * (degree - 1) if simplex else 2 * degree)
    if simplex:
        return 1 if q <= 1 else (dim + 1 if q == 2 else math.ceil((q + 2) / 2) ** dim)
    return max(1, math.ceil((q + 1) / 2)) ** dim


def estimate_scene(scene, n_cells: int | None = None) -> Estimate:
    """An :class:`rve.util.cost.Estimate` of ``scene`` (a validated :class:`femdem.scene.Scene`).

    ``n_cells``: the mesh's cell count where it is known (a file mesh once read); otherwise it
    comes from ``mesh.cells``, and a file mesh is costed per cell only."""
    m, o = scene.mesh, scene.solver
    dim = scene.dim
    if n_cells is None and m.kind != "file":
        blocks = math.prod(m.cells)
        per = _CELLS_PER_BLOCK[m.cell_type] * (
            2 if m.cell_type == "triangle" and m.diagonal == "crossed" else 1
        )
        n_cells = blocks * per
        vertices = math.prod(c + 1 for c in m.cells) + (blocks if m.diagonal == "crossed" else 0)
    else:
        vertices = n_cells / (2 if dim == 2 else 5) if n_cells else 0
    ct = m.cell_type if m.kind != "file" else ("triangle" if dim == 2 else "tetrahedron")
    ppc = _points_per_cell(ct, dim, o.degree, o.quadrature_degree)
    steps = len(scene.load.factors)
    updates = o.relaxation_steps if o.method == "dynamic_relaxation" else UPDATES_PER_STEP
    dofs = dim * vertices * (2**dim if o.degree == 2 else 1)
    est = Estimate()
    if n_cells is None:
        est.lines.append(f"mesh {m.path} ({dim}D, cells counted once read)")
        return est
    points = n_cells * ppc
    est.lines.append(
        f"mesh {n_cells} cells x {ppc} point(s) = {points} material points, about "
        f"{int(dofs)} dofs, {steps} load steps"
    )
    est.bytes += dofs * FE_BYTES_PER_DOF
    est.seconds += dofs * FE_SECONDS_PER_DOF * steps * updates
    share = points / max(1, len(scene.regions))
    for r in scene.regions:
        mat = scene.materials[r.material]
        if mat.model != "dem":
            est.bytes += share * 2_000
            continue
        p = mat.params
        from .materials.dem import rve_spec

        spec = rve_spec(p, dim)
        ls = not spec.all_analytic
        n = spec.n
        b, s = rve_cost(dim, n, spec.knobs.steps_per_increment * updates * steps, ls)
        packings = share if p["variation"] == "seed" else 1
        _, s_pack = rve_cost(dim, n, PACKING_STEPS, ls)
        est.bytes += 2 * share * b  # committed and trial cells
        est.seconds += share * s + packings * s_pack
        est.lines.append(
            f"region {r.name}: about {int(share)} RVEs of {n} "
            f"{'level-set grains' if ls else ('discs' if dim == 2 else 'spheres')}"
        )
    return est
