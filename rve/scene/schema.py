"""RVE scenes (TOML): the validated scene and the sections' readers.

:func:`load_rve_scene` reads a TOML file (or an equivalent dict) into a frozen :class:`RVEScene`.
Every field is checked here, before any grain is built: a bad value raises
:class:`rve.util.validation.SceneError` whose message names the field as a dotted path
(``path[1].confining``), the value given and what is allowed; unknown keys are errors. The keys,
types, defaults and allowed values are generated into docs/scenes.md from these readers; units,
sign conventions, grain shapes and what the defaults mean are in docs/rve_scenes.md. The grains
section is read by :mod:`rve.scene.grain_specs`, the ``[[path]]`` stages by the loading paths of
:mod:`rve.loading`; :mod:`rve.scene.runner` executes the scene.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path

from ..loading import AXES, PATHS, VOIGT_NAMES, PathContext, StageSpec, kinds
from ..loading.base import read_axis
from ..util.validation import MISSING, SceneError, TableReader, fail, read_toml, show
from .spec import LAWS, SPEC_SECTIONS, RVESpec, max_dt_safety, spec_fields

__all__ = [
    "RVEScene",
    "OutputSpec",
    "load_rve_scene",
    "expand_rve_preset",
    "max_dt_safety",
    "KINDS",
    "LAWS",
    "SECTIONS",
    "VOIGT_NAMES",
    "AXES",
]

#: the loading-path kinds registered when this module was imported (rve.loading.kinds() is live)
KINDS = kinds()
SECTIONS = ("rve", *SPEC_SECTIONS, "path", "output")


@dataclass(frozen=True)
class OutputSpec:
    dir: str
    every: int = 1
    csv: bool = True
    plots: bool = True
    vtu: bool = True
    vtu_every: int = 0
    vtu_surface: str = "hull"
    disc_segments: int = 32
    sphere_points: int = 64
    diagnostics: tuple = ()
    checkpoint: bool = True


@dataclass(frozen=True)
class RVEScene(RVESpec):
    """A validated standalone RVE scene: an :class:`~rve.scene.spec.RVESpec` (the RVE) plus its
    name, loading path and outputs (see the module docstring for the fields)."""

    name: str = ""
    description: str = ""
    units: str = "SI"
    path: tuple = ()
    output: OutputSpec | None = None
    source: str | None = None
    raw: dict = field(default_factory=dict, repr=False, compare=False)
    long_run: bool = False


def expand_rve_preset(data: dict, preset: str | None = None) -> dict:
    """Fill the knobs a scene leaves unset from a named preset; a new dict.

    ``preset`` (the CLI's ``--preset``) wins over ``rve.preset``. The knobs are filled by the one
    preset expander, :func:`rve.presets.expand_rve_table` (its ``TABLE_KEYS``: n_grains ->
    grains.n; cells_across and max_node_spacing_fraction -> every level-set template's
    cells_across and node_spacing_fraction; dt_safety -> engine.dt_safety unless engine.dt is
    given; steps_per_increment, relax, unbalanced_tol, tangent -> [cell]). The FE² knob
    newton_rtol and levelset_dtype (float32 grids are a library option) do not apply here.
    """
    import copy

    from ..presets import PRESETS, expand_rve_table

    out = copy.deepcopy(data)
    rv = out.get("rve") if isinstance(out.get("rve"), dict) else None
    name = rv.pop("preset", None) if rv is not None else None
    where = "rve.preset"
    if preset is not None:
        name, where = preset, "--preset"
    if name is None:
        return out
    if name not in PRESETS:
        raise fail(where, name, f"one of {sorted(PRESETS)}")
    return expand_rve_table(out, name)


def load_rve_scene(scene, base_dir=None, preset: str | None = None) -> RVEScene:
    """Validate a scene: a TOML path, or a dict of the same structure. Raises :class:`SceneError`.

    ``preset`` (fast, balanced, accurate) fills the knobs the scene leaves unset
    (:func:`expand_rve_preset`; also ``rve.preset`` in the scene).

    Relative ``file`` paths of templates are taken from the scene file's folder (a dict: from
    ``base_dir`` or the working directory); ``output.dir`` from the working directory.
    """
    data, source, base, default_name = _read_source(scene, base_dir)
    data = expand_rve_preset(data, preset)
    top = TableReader(data, "")
    unknown = [k for k in data if k not in SECTIONS]
    if unknown:
        raise SceneError(
            f"{unknown[0]}: unknown section {unknown[0]!r}; allowed sections: {', '.join(SECTIONS)}"
        )
    rve = _rve_section(top.get("rve", {}), default_name)
    dim, mode = rve["dim"], rve["mode"]
    spec = spec_fields(top, dim, mode, base)  # the RVE: packing, grains, contact, engine, cell
    stages = _path(top.get("path", []), dim, mode, spec["packing"]["pressure"])
    output = _output(top.get("output", {}), rve["name"], dim)
    return RVEScene(
        **spec,
        name=rve["name"],
        description=rve["description"],
        units=rve["units"],
        seed=rve["seed"],
        path=tuple(stages),
        output=output,
        source=source,
        raw=data,
        long_run=rve["long_run"],
    )


def _read_source(scene, base_dir):
    """(data, source file or None, base folder of relative files, default name) of a path or dict."""
    source = None
    if isinstance(scene, (str, os.PathLike)):
        p = Path(scene)
        data = read_toml(p, "scenes/rve_*.toml")
        if not data:
            raise SceneError(
                f"scene = {str(p)!r} is empty; allowed: a scene with at least a [grains] table "
                "or a [[path]] stage (see scenes/rve_*.toml and docs/scenes.md)"
            )
        source = str(p)
        base = p.parent if base_dir is None else Path(base_dir)
        default_name = p.stem
    elif isinstance(scene, dict):
        data = scene
        base = Path(base_dir) if base_dir is not None else Path.cwd()
        default_name = "rve"
    else:
        raise SceneError(f"scene = {show(scene)}; allowed: a TOML file path or a dict")
    return data, source, base, default_name


def _rve_section(raw, default_name) -> dict:
    t = TableReader(raw, "rve")
    dim = t.int("dim", 2)
    if dim not in (2, 3):
        raise fail("rve.dim", dim, "2 or 3")
    mode = t.str("mode", "periodic", ("periodic", "box"))
    seed = t.int("seed", 0, lo=0)
    name = t.str("name", default_name)
    if not name or any(c in name for c in "/\\"):
        raise fail("rve.name", name, "a non-empty name without path separators")
    description = t.str("description", "")
    units = t.str("units", "SI")
    long_run = t.bool("long_run", False)
    t.done()
    return {
        "dim": dim,
        "mode": mode,
        "seed": seed,
        "name": name,
        "description": description,
        "units": units,
        "long_run": long_run,
    }


def _path(raw, dim, mode, pressure) -> list:
    """The ``[[path]]`` stages: the keys every stage has, then its kind's own (rve.loading)."""
    if isinstance(raw, dict):
        raw = [raw]
    if not isinstance(raw, list):
        raise fail("path", raw, "a list of tables ([[path]])")
    stages = []
    names = set()
    for i, r in enumerate(raw):
        p = f"path[{i}]"
        t = TableReader(r, p)
        kind = t.str("kind", MISSING, kinds())
        name = t.str("name", f"stage{i}")
        if name in names:
            raise fail(f"{p}.name", name, "a name not used by another stage")
        names.add(name)
        inc = t.int("increments", 10, lo=1)
        spi = t.int("steps_per_increment", None, lo=1)
        axis = read_axis(t, "axis", AXES[dim - 1], dim)
        kw = PATHS[kind].parse(
            t, PathContext(dim=dim, mode=mode, pressure=pressure, axis=axis, where=p, raw=r)
        )
        t.done()
        stages.append(
            StageSpec(index=i, name=name, kind=kind, increments=inc, axis=axis, steps_per_increment=spi, **kw)
        )
    return stages


def _tuple(v):
    return None if v is None else tuple(v)


def _nonempty(t: TableReader, key: str, v: str) -> str:
    if not v.strip():
        raise fail(t.f(key), v, 'a folder path such as "results/run1" (relative to the working directory)')
    return v


def _output(raw, name, dim) -> OutputSpec:
    t = TableReader(raw, "output")
    out = dict(
        dir=_nonempty(t, "dir", t.str("dir", os.path.join("results", name))),
        every=t.int("every", 1, lo=1),
        csv=t.bool("csv", True),
        plots=t.bool("plots", True),
        vtu=t.bool("vtu", True),
        vtu_every=t.int("vtu_every", 0, lo=0),
        vtu_surface=t.str("vtu_surface", "hull", ("hull", "points")),
        disc_segments=t.int("disc_segments", 32, lo=3),
        sphere_points=t.int("sphere_points", 64, lo=8),
        checkpoint=t.bool("checkpoint", True),
    )
    diag = t.get("diagnostics", [])
    if not isinstance(diag, list) or not all(isinstance(x, str) for x in diag):
        raise fail("output.diagnostics", diag, "a list of diagnostic names")
    if diag:
        from .. import diagnostics as _d

        known = _d.names()
        for j, x in enumerate(diag):
            if x not in known:
                raise fail(f"output.diagnostics[{j}]", x, "one of " + ", ".join(map(repr, known)))
        if len(set(diag)) != len(diag):
            raise fail("output.diagnostics", diag, "names without repeats")
        try:  # the tracker knows which names exist in this dimension
            _d.DiagnosticsTracker(list(diag), dim)
        except ValueError as exc:
            raise fail("output.diagnostics", diag, f"names available in {dim}D ({exc})") from None
    out["diagnostics"] = tuple(diag)
    t.done()
    return OutputSpec(**out)
