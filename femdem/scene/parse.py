"""Readers of the scene tables (``[mesh]``, ``[[bcs]]`` with their schedules, ``[load]``,
``[output]``, ``[checkpoint]``): each turns a :class:`femdem.validate.Table` into its frozen spec,
every field checked (one plain :class:`SceneError` naming it). ``[solver]``:
:mod:`femdem.scene.solver_options`; the whole file: :func:`femdem.scene.load_scene`."""

from __future__ import annotations

import os
from typing import Any

from ..groups import physical_groups
from ..predicates import SIDES, parse_predicate, parse_side, side_axis, sides_for
from ..validate import REQUIRED, SceneError, Table, check_matrix, check_vector, fail
from .specs import (
    _CELL_ALIASES,
    _CELLS,
    _DIAGONALS,
    COMPONENTS,
    BCSpec,
    CheckpointSpec,
    LoadSpec,
    MeshSpec,
    OutputSpec,
    Schedule,
)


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
