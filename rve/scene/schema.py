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

import dataclasses
import math
import os
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ..engine import laws as _laws
from ..loading import AXES, PATHS, VOIGT_NAMES, PathContext, StageSpec, kinds
from ..loading.base import read_axis
from ..util.validation import MISSING, SceneError, TableReader, fail, is_number, show
from .grain_specs import read_grains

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
#: the engine's contact laws (rve.engine.laws.TABLE): a new law file is a new scene value
LAWS = tuple(_laws.TABLE)
SECTIONS = ("rve", "grains", "contact", "engine", "packing", "cell", "path", "output")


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
class RVEScene:
    """A validated standalone RVE scene (see the module docstring for the fields)."""

    name: str
    description: str
    units: str
    dim: int
    mode: str
    seed: int
    templates: tuple
    sizes: Any  # rve.packing.SizeDistribution
    n: int
    density: float
    law: Any  # rve.contact.ContactLaw
    stiffness_ratio: float
    engine: dict
    packing: dict
    knobs: Any  # rve.cell.CellKnobs
    path: tuple
    output: OutputSpec
    source: str | None = None
    raw: dict = field(default_factory=dict, repr=False, compare=False)
    long_run: bool = False

    @property
    def nv(self) -> int:
        return 3 if self.dim == 2 else 6

    @property
    def all_analytic(self) -> bool:
        return all(not t.levelset for t in self.templates)

    def packing_spec(self):
        from ..packing import PackingSpec

        p = self.packing
        fr = None if self.templates[0].fraction is None else tuple(t.fraction for t in self.templates)
        return PackingSpec(
            n=self.n,
            sizes=self.sizes,
            fractions=fr,
            initial_solid_fraction=p["initial_solid_fraction"],
            aspect=p["aspect"],
            seed=self.seed,
            random_orientation=p["random_orientation"],
        )


def expand_rve_preset(data: dict, preset: str | None = None) -> dict:
    """Fill the knobs a scene leaves unset from a named preset (:mod:`rve.presets`); a new dict.

    ``preset`` (the CLI's ``--preset``) wins over ``rve.preset``. Mapping: n_grains ->
    grains.n; cells_across and max_node_spacing_fraction -> every level-set template's
    cells_across and node_spacing_fraction; dt_safety -> engine.dt_safety (unless engine.dt is
    given); steps_per_increment, relax, unbalanced_tol, tangent -> [cell]. The FE² knob
    newton_rtol and levelset_dtype (float32 grids are a library option) do not apply here.
    """
    import copy

    from ..presets import PRESETS, apply_preset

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
    k = apply_preset(name)
    grains = out.setdefault("grains", {})
    if isinstance(grains, dict):
        grains.setdefault("n", k["n_grains"])
        for tpl in grains.get("templates", []) or []:
            if isinstance(tpl, dict) and (
                tpl.get("shape") not in ("disc", "sphere", "library", "image", None) or tpl.get("levelset")
            ):
                tpl.setdefault("cells_across", k["cells_across"])
                tpl.setdefault("node_spacing_fraction", k["max_node_spacing_fraction"])
    eng = out.setdefault("engine", {})
    if isinstance(eng, dict) and "dt" not in eng:
        eng.setdefault("dt_safety", k["dt_safety"])
    cell = out.setdefault("cell", {})
    if isinstance(cell, dict):
        for key in ("steps_per_increment", "relax", "unbalanced_tol", "tangent"):
            cell.setdefault(key, k[key])
    return out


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
    packing = _packing_section(top.get("packing", {}), dim, mode)  # first: its pressure sets the stiffness
    grains = read_grains(top.get("grains", {}), dim, base)
    if packing["initial_solid_fraction"] is None:
        # placement uses bounding circles / spheres: elongated or angular grains need more room
        round_ = all(tp.shape in ("disc", "sphere") for tp in grains["templates"])
        packing["initial_solid_fraction"] = (
            (0.5 if dim == 2 else 0.3) if round_ else (0.3 if dim == 2 else 0.15)
        )
    law, ratio = _contact_section(top.get("contact", {}), dim, packing["pressure"], grains)
    levelset = any(tp.levelset for tp in grains["templates"])
    engine = _engine_section(top.get("engine", {}), dim, law, levelset)
    knobs = _cell_knobs(top.get("cell", {}))
    stages = _path(top.get("path", []), dim, mode, packing["pressure"])
    output = _output(top.get("output", {}), rve["name"], dim)
    return RVEScene(
        name=rve["name"],
        description=rve["description"],
        units=rve["units"],
        dim=dim,
        mode=mode,
        seed=rve["seed"],
        templates=tuple(grains["templates"]),
        sizes=grains["sizes"],
        n=grains["n"],
        density=grains["density"],
        law=law,
        stiffness_ratio=ratio,
        engine=engine,
        packing=packing,
        knobs=knobs,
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
        if not p.is_file():
            raise SceneError(f"scene = {str(p)!r}; allowed: an existing TOML file")
        try:
            with open(p, "rb") as fh:
                data = tomllib.load(fh)
        except tomllib.TOMLDecodeError as exc:
            raise SceneError(f"scene = {str(p)!r}: not valid TOML ({exc}); allowed: a TOML file") from None
        except UnicodeDecodeError:
            raise SceneError(
                f"scene = {str(p)!r}: not a text file (binary data); allowed: a TOML text file "
                "(see scenes/rve_*.toml)"
            ) from None
        except OSError as exc:
            raise SceneError(f"scene = {str(p)!r} cannot be read ({exc.strerror})") from None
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


def _packing_section(raw, dim, mode) -> dict:
    t = TableReader(raw, "packing")
    pressure = t.num("pressure", 100.0e3, lo=0, lo_open=True)
    cm = t.get("compaction_mu", 0.1)
    if cm == "working":
        compaction_mu = None
    elif is_number(cm) and math.isfinite(cm) and cm >= 0:
        compaction_mu = float(cm)
    else:
        raise fail("packing.compaction_mu", cm, 'a finite number >= 0, or "working" (keep contact.mu)')
    packing = {
        "pressure": pressure,
        "compaction_mu": compaction_mu,
        "initial_solid_fraction": t.num(
            "initial_solid_fraction", None, lo=0, hi=0.6, lo_open=True, hi_open=True
        ),
        "tol": t.num("tol", 0.01, lo=0, lo_open=True, hi=1),
        "unbalanced_tol": t.num("unbalanced_tol", 0.02, lo=0, lo_open=True),
        "max_steps": t.int("max_steps", 400000, lo=1),
        "check_every": t.int("check_every", 200, lo=1),
        "aspect": _tuple(t.vector("aspect", None, length=dim, positive=True)),
        "random_orientation": t.bool("random_orientation", True),
        "shear_free": t.bool("shear_free", mode == "periodic"),
        "servo_gain": t.num("servo_gain", 0.1, lo=0, hi=1, lo_open=True, hi_open=True),
    }
    if packing["shear_free"] and mode == "box":
        raise fail("packing.shear_free", True, "false in rve.mode = 'box' (the walls carry no shear)")
    t.done()
    return packing


def _contact_section(raw, dim, pressure, grains):
    """(ContactLaw, stiffness_ratio): the law defaults to "linear" when every grain is an analytic
    disc / sphere, else "volumetric"; kn to stiffness_ratio x pressure scaled by the mean diameter."""
    from ..contact import ContactLaw

    analytic = all(not tp.levelset for tp in grains["templates"])
    d_mean = grains["d_mean"]
    t = TableReader(raw, "contact")
    law_name = t.str("law", "linear" if analytic else "volumetric", LAWS)
    if not _laws.TABLE[law_name].LEVELSET and not analytic:
        allowed = " or ".join(repr(n) for n, m in _laws.TABLE.items() if m.LEVELSET)
        raise fail(
            "contact.law",
            law_name,
            f"{allowed} for level-set grains ({law_name!r} is for analytic discs / spheres only)",
        )
    ratio = t.num("stiffness_ratio", 1000.0, lo=0, lo_open=True)
    if law_name == "volumetric":
        auto_kn = ratio * pressure / d_mean  # k_n d / p = ratio (force per volume / area)
    elif law_name == "hertz":
        auto_kn = ratio * pressure  # the modulus E / (1 - nu^2) = ratio x p
    else:
        auto_kn = ratio * pressure * d_mean ** (dim - 2)  # k_n / (p d^(dim-2)) = ratio
    kn = t.num("kn", auto_kn, lo=0, lo_open=True)
    kt = t.num("kt", kn, lo=0, lo_open=True)
    mu = t.num("mu", 0.5, lo=0)
    restitution = t.num("restitution", 0.5, lo=0, lo_open=True, hi=1)
    t.done()
    return ContactLaw(law_name, kn=kn, kt=kt, mu=mu, restitution=restitution), ratio


def _engine_section(raw, dim, law, levelset) -> dict:
    t = TableReader(raw, "engine")
    engine = {
        "dt": t.num("dt", None, lo=0, lo_open=True),
        "dt_safety": t.num("dt_safety", 0.2, lo=0, lo_open=True, hi=1),
        "local_damping": t.num("local_damping", 0.3, lo=0, hi=1, hi_open=True),
        "global_damping": t.num("global_damping", 0.0, lo=0),
        "skin": t.num("skin", None, lo=0, lo_open=True),
        "max_overlap": t.num("max_overlap", 0.25, lo=0, lo_open=True, hi=1),
    }
    if engine["dt"] is None:
        limit = max_dt_safety(dim, engine["local_damping"], law, levelset)
        if engine["dt_safety"] > limit:
            raise fail(
                "engine.dt_safety" + ("" if t.has("dt_safety") else " (the default)"),
                engine["dt_safety"],
                f"0 < value <= {limit:g}, the packing stability limit dt_stable / dt_critical "
                f"(rve.integrate.stable_timestep) for {dim}D grains at local_damping "
                f"{engine['local_damping']:g} and restitution {law.restitution:g}; above it the time "
                "integration can gain energy without any error (docs/tradeoffs.md, 'Safe envelope'). "
                "Lower engine.dt_safety, or raise contact.restitution / lower engine.local_damping",
            )
    t.done()
    return engine


def max_dt_safety(dim: int, local_damping: float, law, levelset: bool = False) -> float:
    """The largest engine.dt_safety accepted: the packing stability limit dt_stable / dt_critical
    (:func:`rve.integrate.stable_timestep`, without global damping, which only lowers it) rounded
    down to 0.001, as ``rve.engine.Simulation.max_dt_safety``; ``law`` a ContactLaw (restitution),
    whose damping ratio is the engine's for this dimension and grain kind
    (``ContactLaw.damping_ratio_for``)."""
    from ..integrate import max_dt_safety as _limit
    from ..integrate import stable_timestep

    zeta = law.damping_ratio_for(dim, levelset)
    return _limit(stable_timestep(1.0, dim, local_damping=local_damping, damping_ratio=zeta), 1.0)


#: bounds of [cell] numbers beyond "> 0" / ">= 0" (the same as rve.cell.CellKnobs checks)
_CELL_BOUNDS = {
    "servo_gain": dict(lo=0, lo_open=True, hi=1, hi_open=True),
    "max_servo_strain": dict(lo=0, lo_open=True, hi=0.5, hi_open=True),
    "unbalanced_tol": dict(lo=0, lo_open=True),
    "perturbation": dict(lo=0, lo_open=True),
}


def _cell_knobs(raw):
    from ..cell import CellKnobs

    t = TableReader(raw, "cell")
    kw = {}
    for f in dataclasses.fields(CellKnobs):
        if not t.has(f.name):
            t.get(f.name, None)
            continue
        d = f.default
        if f.name in _CELL_BOUNDS:
            kw[f.name] = t.num(f.name, **_CELL_BOUNDS[f.name])
        elif isinstance(d, bool):
            kw[f.name] = t.bool(f.name)
        elif isinstance(d, int):
            kw[f.name] = t.int(f.name, lo=1)
        elif isinstance(d, str):
            kw[f.name] = t.str(f.name)
        else:  # float or None (an optional positive number)
            kw[f.name] = t.num(f.name, lo=0, lo_open=d is None)
    t.done()
    try:
        return CellKnobs(**kw)
    except ValueError as exc:
        msg = str(exc)
        key = msg.split(":")[0].strip()
        raise SceneError(f"cell.{key} = {show(kw.get(key))}; {msg.split(';', 1)[-1].strip()}") from None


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
