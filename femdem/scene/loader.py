"""Reading a whole FE² scene: :func:`load_scene` (TOML path or dict -> frozen :class:`Scene`)."""

from __future__ import annotations

import os
from pathlib import Path

from .. import materials as _materials
from ..groups import physical_groups
from ..predicates import Predicate, parse_predicate
from ..validate import SceneError, Table, fail, read_toml
from .parse import _bc, _checkpoint, _load, _mesh, _output
from .presets import expand_presets
from .solver_options import _solver
from .specs import MaterialSpec, RegionSpec, Scene

__all__ = ["load_scene", "scene_summary"]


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
        data = read_toml(p)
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
