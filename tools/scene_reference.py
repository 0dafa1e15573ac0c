"""Write docs/scenes.md, the scene reference, from the validators themselves.

Every scene key, of the FE² scenes and of the RVE scenes alike, is read by a typed reader of
:class:`rve.util.validation.Table`, which knows its type, default and allowed values. With their
``recorder`` switched on, this script validates the example scenes (scenes/*.toml) and one small
scene per variant (every BC type, loading-path kind, grain shape, size distribution) and writes
what the readers recorded; the material parameters come from each model's ``PARAMS`` schema and
the preset columns from :mod:`rve.presets`. So the reference cannot drift from the code:
tests/test_scene_reference.py fails when the committed file differs from a fresh one.

    python tools/scene_reference.py            # print
    python tools/scene_reference.py --write    # rewrite docs/scenes.md
"""

from __future__ import annotations

import copy
import glob
import os
import re
import sys
import tomllib

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, ROOT)

from rve.util.validation import Table  # noqa: E402

DOC = os.path.join(ROOT, "docs", "scenes.md")

#: units of the dimensional keys (SI; any consistent set works, 2D forces are per unit thickness)
UNITS = {
    "mesh.min": "m",
    "mesh.max": "m",
    "bcs[].value.x": "m",
    "bcs[].value.y": "m",
    "bcs[].value.z": "m",
    "bcs[].displacement": "m",
    "bcs[].tangential": "m",
    "bcs[].offset": "m",
    "bcs[].value": "Pa",
    "grains.density": "kg/m^3",
    "grains.sizes.low": "m",
    "grains.sizes.high": "m",
    "grains.sizes.mean": "m",
    "grains.sizes.std": "m",
    "grains.sizes.sizes": "m",
    "contact.kn": "N/m (linear), N/m^2 (volumetric)",
    "contact.kt": "as kn",
    "engine.dt": "s",
    "engine.skin": "m",
    "packing.pressure": "Pa",
    "path[].pressure": "Pa",
    "path[].confining": "Pa",
    "cell.strain_rate": "1/s",
    "cell.max_servo_strain_rate": "1/s",
    "solver.atol": "N",
}
#: preset knob -> the scene key it fills (femdem.scene.expand_presets, rve.scene.expand_rve_preset)
FE2_PRESET_KEYS = {"solver.rtol": "newton_rtol"}
RVE_PRESET_KEYS = {
    "grains.n": "n_grains",
    "grains.templates[].cells_across": "cells_across",
    "grains.templates[].node_spacing_fraction": "max_node_spacing_fraction",
    "engine.dt_safety": "dt_safety",
    "cell.steps_per_increment": "steps_per_increment",
    "cell.relax": "relax",
    "cell.unbalanced_tol": "unbalanced_tol",
    "cell.tangent": "tangent",
}


def _norm(field: str) -> str:
    field = re.sub(r"\[\d+\]", "[]", field)
    return re.sub(r"^materials\.[^.]+", "materials.NAME", field)


def _show(v) -> str:
    if isinstance(v, _Literal):
        return str(v)
    if v is None:
        return ""
    if isinstance(v, float):
        return f"{v:g}"
    if isinstance(v, str):
        return repr(v)
    return str(v).replace("|", "/")


#: the key that tells apart the variants of a table (a key read for some of them only names them)
_KINDS = {
    "bcs": "type",
    "path": "kind",
    "grains.templates": "shape",
    "mesh": "kind",
    "grains.sizes": "kind",
    "regions.where": "type",
}
#: defaults and allowed values that depend on the scene (not constants of the reader)
OVERRIDES = {
    "scene.name": ("the file's stem", None),
    "rve.name": ('the file\'s stem ("rve" for a dict)', None),
    "output.dir": ('"results/<name>"', None),
    "regions[].material": (None, "a key of [materials]"),
    "output.reactions": (
        "every side with a Dirichlet BC",
        "a list of side names or of the mesh's physical groups of facets",
    ),
    "contact.law": ('"linear" (every grain an analytic disc / sphere), else "volumetric"', None),
    "packing.initial_solid_fraction": ("0.5 / 0.3 (2D / 3D discs, spheres), 0.3 / 0.15 otherwise", None),
    "path[].confining": ("packing.pressure", None),
    "contact.kn": ("from contact.stiffness_ratio", None),
    "contact.kt": ("= kn", None),
    "path[].axis": ('"y" in 2D, "z" in 3D', None),
    "bcs[].schedule": (
        '"ramp"',
        '"ramp", "constant" or [[load_factor, multiplier], ...] (load factors increasing)',
    ),
    "mesh.cells": (None, "dim integers >= 1"),
    "mesh.path": (
        None,
        "a mesh file (kind = file): .xdmf; gmsh .msh (its named physical groups select "
        'regions and BCs: where = {type = "group", name = ...}); other meshio formats',
    ),
    "bcs[].gradient": (None, "a dim x dim list of numbers"),
    "bcs[].component": ("the normal of `side`", '"x", "y" or "z" (required with `where`)'),
    "bcs[].side": (None, 'a side name (left, right, bottom, top, back, front) or "boundary"; or `where`'),
    "bcs[].where": (None, "a predicate table {type = ...} (femdem/predicates.py); or `side`"),
    "regions[].where": (None, "a predicate table {type = ...} (femdem/predicates.py)"),
    "materials.NAME": (None, "a table with `model` and the model's parameters (below)"),
}


def _variant(field: str, data: dict) -> tuple[str, str] | None:
    """(group, the discriminating value) of the list item or table ``field`` belongs to."""
    m = re.match(r"^(bcs|path|grains\.templates|regions)\[(\d+)\](\.where)?", field)
    if m:
        group = m.group(1) + (".where" if m.group(3) else "")
        node = data
        for k in m.group(1).split("."):
            node = node.get(k, {}) if isinstance(node, dict) else {}
        try:
            item = node[int(m.group(2))]
        except (IndexError, KeyError, TypeError):
            return None
        if m.group(3):
            item = item.get("where", {}) if isinstance(item, dict) else {}
        if group in _KINDS and isinstance(item, dict):
            return group, str(item.get(_KINDS[group], "sphere" if group == "grains.templates" else ""))
        return None
    for group in ("grains.sizes", "mesh"):
        if field.startswith(group + "."):
            node = data
            for k in group.split("."):
                node = node.get(k, {}) if isinstance(node, dict) else {}
            return group, str(node.get("kind", "uniform")) if isinstance(node, dict) else None
    return None


def _record(loader, variants):
    """{key: (kind, default, allowed, variant note)} from validating each scene of ``variants``."""
    out: dict = {}
    seen: dict = {}  # key -> {discriminating values}
    values: dict = {}  # group -> every value seen
    for _, scene in variants:
        data = scene
        if isinstance(scene, str):
            with open(scene, "rb") as fh:
                data = tomllib.load(fh)
        rec: list = []
        loader.recorder = rec
        try:
            loader.load(scene)
        finally:
            loader.recorder = None
        for field, kind, default, allowed in rec:
            key = _norm(field)
            if key.startswith("materials.NAME."):
                continue  # from the models' PARAMS below
            old = out.get(key)
            if old is None or (old[0] == "value" and kind != "value"):
                out[key] = (kind, default, allowed)
            var = _variant(field, data)
            if var is not None:
                seen.setdefault(key, {}).setdefault(var[0], set()).add(var[1])
                values.setdefault(var[0], set()).add(var[1])
    result = {}
    for key, (kind, default, allowed) in out.items():
        d, a = OVERRIDES.get(key, (None, None))
        note = ""
        for group, vals in seen.get(key, {}).items():
            if vals != values[group] and not key.endswith("." + _KINDS[group]):
                note = f"{_KINDS[group]} = {', '.join(sorted(vals))}"
        result[key] = (kind, default if d is None else _Literal(d), allowed if a is None else a, note)
    return result


class _Literal(str):
    """A default written as it is (no quotes)."""


class _Loader:
    def __init__(self, table_cls, load):
        self.cls, self._load = table_cls, load

    @property
    def recorder(self):
        return self.cls.recorder

    @recorder.setter
    def recorder(self, value):
        self.cls.recorder = value

    def load(self, scene):
        self._load(scene)


def _fe2_variants():
    from femdem.scene import load_scene

    here = os.path.abspath(__file__)
    out = [("", p) for p in sorted(glob.glob(os.path.join(ROOT, "scenes", "fe2_*.toml")))]
    with open(os.path.join(ROOT, "tests", "bad_inputs", "elastic.toml"), "rb") as fh:
        base = tomllib.load(fh)

    def v(label, **patch):
        d = copy.deepcopy(base)
        for k, x in patch.items():
            d[k] = x
        out.append((label, d))

    plat = {"type": "platen", "side": "bottom", "displacement": 0.0}
    v(
        "type = displacement",
        bcs=[
            plat,
            {"type": "displacement", "side": "top", "value": {"y": -1e-3}},
            {
                "type": "displacement",
                "where": {"type": "ball", "center": [0, 0], "radius": 1e-9},
                "nodes": True,
                "value": {"x": 0.0},
            },
        ],
    )
    v(
        "type = platen",
        bcs=[
            plat,
            {
                "type": "platen",
                "side": "top",
                "displacement": -1e-3,
                "rough": True,
                "tangential": [0.0],
                "schedule": [[0.0, 0.0], [1.0, 1.0]],
            },
            {
                "type": "platen",
                "where": {"type": "plane", "point": [0, 0.1], "normal": [0, 1]},
                "component": "y",
                "displacement": 0.0,
            },
        ],
    )
    v("type = affine", bcs=[{"type": "affine", "gradient": [[0, 0], [0, -1e-3]], "offset": [0, 0]}])
    v(
        "type = pressure / traction",
        bcs=[
            plat,
            {"type": "platen", "side": "top", "displacement": -1e-3},
            {"type": "pressure", "side": "left", "value": 1e5, "schedule": "constant"},
            {"type": "traction", "side": "right", "value": [0.0, 0.0]},
        ],
    )
    v("", load={"factors": [0.5, 1.0]})
    v(
        "",
        solver={"degree": 2, "petsc": {"ksp_type": "preonly"}},
        checkpoint={"every": 1, "dir": "ck", "keep": 2},
        output={"dir": "r", "plot_x": "u_top_y", "plot_y": "F_top_y"},
    )
    v(
        "kind = rectangle / box",
        mesh={"kind": "box", "min": [0, 0, 0], "max": [1, 1, 1], "cells": [1, 1, 1]},
        bcs=[{"type": "affine", "gradient": [[0, 0, 0], [0, 0, 0], [0, 0, -1e-3]]}],
    )
    v("kind = file", mesh={"kind": "file", "path": here, "dim": 2, "xdmf_mesh_name": "mesh"})
    groups = os.path.join(ROOT, "tests", "bad_inputs", "groups.msh")  # a gmsh mesh with physical groups
    v(
        "kind = file",
        mesh={"kind": "file", "path": groups, "dim": 2},
        regions=[
            {"name": "upper", "material": "m", "where": {"type": "group", "name": "upper"}},
            {"name": "rest", "material": "m", "where": {"type": "all"}},
        ],
        bcs=[
            {
                "type": "platen",
                "where": {"type": "group", "name": "base"},
                "component": "y",
                "displacement": 0.0,
            },
            {
                "type": "platen",
                "where": {"type": "group", "name": "lid"},
                "component": "y",
                "displacement": -1e-3,
            },
        ],
        output={"dir": "r", "reactions": ["lid", "base"]},
    )
    return _Loader(Table, load_scene), out


def _rve_variants():
    from rve import scene as rs

    out = [("", p) for p in sorted(glob.glob(os.path.join(ROOT, "scenes", "rve_*.toml")))]
    g2 = {"n": 10}

    def v(label, **d):
        out.append((label, d))

    v(
        "",
        rve={"dim": 2, "mode": "box"},
        packing={"shear_free": False, "compaction_mu": "working"},
        engine={"dt": 1e-7, "skin": 1e-4},
        output={"diagnostics": ["peak"]},
    )
    for kind, extra in [
        ("isotropic", {"pressure": 1e5}),
        ("biaxial", {"strain": 0.01}),
        ("simple_shear", {"strain": 0.01, "plane": "xy"}),
        ("pure_shear", {"strain": 0.01}),
        ("undrained", {"strain": 0.01}),
        ("custom", {"strain": {"yy": -0.01}, "stress": [float("nan"), float("nan"), 0.0]}),
    ]:
        v(f"kind = {kind}", grains=g2, path=[{"kind": kind, **extra}])
    v(
        "kind = triaxial / biaxial 3D",
        rve={"dim": 3},
        grains=g2,
        path=[{"kind": "triaxial", "strain": 0.01}, {"kind": "biaxial", "strain": 0.01, "fixed_axis": "x"}],
    )
    for label, sizes in [
        ("sizes kind = uniform", {"kind": "uniform", "low": 1e-3, "high": 2e-3}),
        ("sizes kind = lognormal", {"kind": "lognormal", "mean": 1e-3, "std": 1e-4}),
        ("sizes kind = grading", {"kind": "grading", "sizes": [1e-3, 2e-3], "passing": [0.0, 1.0]}),
    ]:
        v(label, grains={"n": 10, "sizes": sizes})
    shapes2 = [
        {"shape": "disc", "levelset": True, "fraction": 0.2, "name": "d"},
        {"shape": "ellipse", "a": 1.0, "b": 0.7, "fraction": 0.2},
        {"shape": "polygon", "sides": 6, "circumradius": 1.0, "corner_radius": 0.1, "fraction": 0.2},
        {"shape": "polygon", "vertices": [[0, 0], [1, 0], [0, 1]], "fraction": 0.2},
        {
            "shape": "superellipse",
            "a": 1.0,
            "b": 0.8,
            "n": 3.0,
            "fraction": 0.2,
            "cells_across": 20,
            "node_spacing_fraction": 0.1,
        },
    ]
    v("shape (2D)", grains={"n": 10, "templates": shapes2})
    shapes3 = [
        {"shape": "sphere"},
        {"shape": "ellipsoid", "a": 1.0, "b": 0.8, "c": 0.6},
        {"shape": "polyhedron", "vertices": [[1, 1, 1], [1, -1, -1], [-1, 1, -1], [-1, -1, 1]]},
        {"shape": "superquadric", "a": 1.0, "b": 1.0, "c": 1.0, "e1": 0.5, "e2": 0.5},
    ]
    v("shape (3D)", rve={"dim": 3}, grains={"n": 10, "templates": shapes3})
    return _Loader(Table, rs.load_rve_scene), out


def _preset_cells(knob: str) -> str:
    from femdem.presets import PRESETS, apply_preset

    return " / ".join(_show(apply_preset(name)[knob]) for name in PRESETS)


def _table(rows) -> list[str]:
    lines = [
        "| key | type | unit | default | allowed | preset fast / balanced / accurate |",
        "|---|---|---|---|---|---|",
    ]
    lines += [f"| `{k}` | {t} | {u} | {d} | {a} | {p} |" for k, t, u, d, a, p in rows]
    return lines + [""]


def _section(records: dict, presets: dict) -> list[str]:
    from femdem.validate import REQUIRED

    groups: dict = {}
    for key, (kind, default, allowed, labels) in records.items():
        groups.setdefault(key.split(".")[0].split("[")[0], []).append((key, kind, default, allowed, labels))
    lines = []
    for top, items in groups.items():
        table = f"[[{top}]]" if any(k.startswith(top + "[]") for k, *_ in items) else f"[{top}]"
        lines += [f"### `{table}`", ""]
        rows = []
        for key, kind, default, allowed, note in sorted(items, key=lambda r: r[0]):
            if key in (top, f"{top}[]"):
                continue
            d = "required" if default is REQUIRED else _show(default)
            where = f" ({note})" if note else ""
            knob = presets.get(key)
            rows.append(
                (key, kind, UNITS.get(key, ""), d, allowed + where, _preset_cells(knob) if knob else "")
            )
        lines += _table(rows)
    return lines


def _materials() -> list[str]:
    from femdem import materials
    from femdem.scene import DEM_PRESET_KNOBS
    from femdem.validate import REQUIRED

    lines = []
    for name in materials.available():
        f = materials.get(name)
        if not getattr(f, "__module__", "").startswith("femdem."):
            continue  # models registered by tests or user code
        lines += [f'### `model = "{name}"`', "", ((f.__doc__ or "").strip().splitlines() or [""])[0], ""]
        rows = []
        for p in getattr(f, "PARAMS", ()):
            allowed = f"one of {', '.join(map(repr, p.choices))}" if p.choices else ""
            probe = (
                p.check(p.default)
                if p.check is not None and p.default is not REQUIRED and p.default is not None
                else None
            )
            rows.append(
                (
                    f"materials.NAME.{p.name}",
                    p.kind,
                    p.unit,
                    "required" if p.default is REQUIRED else _show(p.default),
                    "; ".join(x for x in (allowed, p.doc, probe or "") if x),
                    _preset_cells(p.name) if name == "dem" and p.name in DEM_PRESET_KNOBS else "",
                )
            )
        lines += _table(rows)
    return lines


STATIC_OUTPUTS = """\
## Outputs

### `femdem run`: `<output.dir>/reactions.csv`

One row per load step (step 0 is the initial state), rewritten atomically after every step, so it
is whole after a crash. Sign convention: tension positive (a top platen pressing down reads
`F_top_y < 0`); `reactions.png` plots compression positive.

{columns}

### `femdem run`: `<output.dir>/fields.xdmf` (ParaView)

One temporal collection, one grid per written step (`output.fields_every`); the **time is the
load factor** lambda, not seconds. Each step's data live in `fields/s<segment>_step<k>.h5` and the
mesh in `fields/s<segment>_mesh.h5`; the index is rewritten atomically after each step, so after a
crash every step it lists reads back, and a restart continues the same series.

| field | where | unit | what |
|---|---|---|---|
| `displacement` | nodes, 3 components | m | P1 displacement (a P2 one is interpolated); z = 0 in 2D |
| `stress` | cells, 3 x 3 tensor | Pa | cell average of the Gauss-point stresses, tension positive |
| `strain` | cells, 3 x 3 tensor | 1 | cell average of the small strain (tensor shear, not engineering) |
| model diagnostics | cells, scalars | model's | e.g. `mean_pressure`, `von_mises`, `stress_zz` (linear elastic), `rve_p`, `rve_q`, `rve_friction_angle`, `rve_void_ratio`, `rve_coordination`, `rve_sliding_fraction`, `rve_unbalanced` (dem) |

**2D tensors carry sigma_zz = 0.** The plane-strain out-of-plane stress is not in `stress`: a
pressure computed by ParaView from `stress` is (s_xx + s_yy) / 3, not the model's p. Use the
diagnostic fields instead (`stress_zz` and `mean_pressure` of the linear-elastic model, `rve_p`
of the DEM RVEs, which is the RVE's own 2D mean stress).

### `femdem rve`: `<output.dir>/rve.csv`

Columns {rve_columns}, then the strain `e_*` and stress `s_*` Voigt components (tension positive,
engineering shear) and the requested diagnostics. `axial_strain` and `volumetric_strain` are
compression positive, `p` and `q` from `rve.homogenize.invariants` (p compression positive).

### ParaView in five steps

1. File > Open `results/<name>/fields.xdmf`, reader "XDMF Reader" (or "Xdmf3 Reader T"); Apply.
2. The time slider steps through the load factors of the written steps.
3. Colour by `stress` (pick a component, e.g. YY) or by a diagnostic (`rve_friction_angle`).
4. Filters > Warp By Vector (`displacement`, scale factor 10-100) to see the deformation.
5. Filters > Plot Over Line, or Cell Data to Point Data first for smooth contours; grains of an
   RVE: open `vtu/grains.pvd` of a `femdem rve` run (or `snapshot_dir` of a `dem` material).
"""


def _loading_paths() -> list[str]:
    """One row per registered loading path (rve.loading): its kind and what it does."""
    from rve.loading import PATHS

    lines = [
        "### Loading paths (`path[].kind`, `rve/loading/paths.py`)",
        "",
        "Controls are tension-positive Voigt components; `strain` (axial compression), `confining` and",
        "`pressure` are positive in compression. Stress targets are ramped linearly from the stress at",
        "the start of the stage to the target over its increments; shear components not named stay",
        "strain-controlled at zero.",
        "",
        "| kind | what it does |",
        "|---|---|",
    ]
    return lines + [f"| `{kind}` | {path.summary} |" for kind, path in PATHS.items()] + [""]


def render() -> str:
    from femdem.io.output import COLUMN_DOCS
    from rve.runner import BASE_COLUMNS

    fe2_loader, fe2 = _fe2_variants()
    rve_loader, rve = _rve_variants()
    lines = [
        "<!-- Generated by tools/scene_reference.py from the validators; do not edit by hand:",
        "     python tools/scene_reference.py --write. tests/test_scene_reference.py keeps it fresh. -->",
        "",
        "# Scene reference",
        "",
        "Every key of the two scene kinds, as the validators read it: type, unit, default, allowed",
        "values and, where a preset (`--preset`, `scene.preset`, `rve.preset`; `rve.presets`)",
        "fills it, the value of each preset. A key that applies to some variants only names them",
        "in parentheses. Units are SI as written; any consistent set works (2D forces and",
        "stiffnesses are per unit thickness). A bad value stops the run before any work with one",
        "message naming the key, the value and what is allowed.",
        "",
        "## FE² scenes (`femdem run`)",
        "",
        "Material points: `[materials.NAME]` with a `model` below; regions and BC predicates",
        "(`where = {type = ...}`): femdem/predicates.py.",
        "",
    ]
    lines += _section(_record(fe2_loader, fe2), FE2_PRESET_KEYS)
    lines += ["## Material models (`[materials.NAME]`)", ""] + _materials()
    lines += ["## RVE scenes (`femdem rve`)", ""] + _section(_record(rve_loader, rve), RVE_PRESET_KEYS)
    lines += _loading_paths()
    cols = "\n".join(f"- `{c}`{f' ({u})' if u else ''}: {d}" for c, u, d in COLUMN_DOCS)
    lines += [STATIC_OUTPUTS.format(columns=cols, rve_columns=", ".join(f"`{c}`" for c in BASE_COLUMNS))]
    return "\n".join(lines).rstrip() + "\n"


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    text = render()
    if "--write" in argv:
        with open(DOC, "w") as fh:
            fh.write(text)
        print(f"wrote {DOC}")
    else:
        sys.stdout.write(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
