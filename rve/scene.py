"""Standalone RVE test scenes (TOML): schema and validation.

:func:`load_rve_scene` reads a TOML file (or an equivalent dict) into a frozen
:class:`RVEScene`. Every field is checked here, before any grain is built: a bad value raises
:class:`SceneError` (a ``ValueError``) whose message names the field as a dotted path
(``path[1].confining``), the value given and what is allowed. Unknown keys are errors, so a
misspelt knob is never silently replaced by its default. :mod:`rve.runner` executes the scene.

Units
-----
Any consistent set. The defaults are SI-like (m, kg/m^3, Pa, s): millimetre grains at 100 kPa.
A scene in other units (the thesis' Chapter 2: d ~ 0.6, k_n = 7.5e4, p = 100) sets every
dimensional field itself and may say so in ``rve.units`` (a free label, written to the output).
In 2D every quantity is per unit thickness (stress = force / length).

Sign conventions
----------------
The cell and the CSV use tension-positive stresses and engineering shear strains in Voigt order
(2D xx, yy, xy; 3D xx, yy, zz, yz, xz, xy). The loading-path shortcuts use the geomechanics
convention instead: ``strain`` (axial compression), ``confining`` and ``pressure`` are positive
in compression. ``kind = "custom"`` takes raw Voigt components, tension positive.

Schema (defaults in parentheses)
--------------------------------
``[rve]``
    dim (2) | 2 or 3;  mode ("periodic") | "periodic" (periodic cell, any strain path) or "box"
    (2 dim frictionless walls: normal components only); seed (0) for the packing;
    name (file stem, or "rve"); description (""); units ("SI", a label); preset (none; fast,
    balanced or accurate from :mod:`rve.presets`: fills the knobs left unset, see
    :func:`expand_rve_preset`).
``[grains]``
    n (100) grains; density (2650);
    sizes (``{kind = "uniform", low = 0.8e-3, high = 1.2e-3}``) equivalent diameters:
    ``{kind = "uniform", low, high}``, ``{kind = "lognormal", mean, std}`` or
    ``{kind = "grading", sizes = [...], passing = [...]}`` (mass passing, ascending, ends at 1);
    ``[[grains.templates]]`` (one disc in 2D / sphere in 3D), each with ``shape`` and
    ``fraction`` (number probability; omitted on every template = equal shares; otherwise on all,
    summing to 1), ``name`` and, for level-set shapes, ``cells_across`` (40) and
    ``node_spacing_fraction`` (0.08 of the equivalent diameter). A template's absolute size does
    not matter (each grain is scaled to its sampled diameter); its proportions do. Shapes:

    ==============  ==== ===========================================================
    disc / sphere   2/3  ``levelset`` (false: exact analytic grain; true: a level-set
                         template, the node-based laws apply)
    ellipse         2    semi-axes ``a``, ``b``
    ellipsoid       3    semi-axes ``a``, ``b``, ``c``
    polygon         2    ``vertices`` [[x, y], ...] or ``sides`` (>= 3, regular, circumradius
                         1); ``corner_radius`` (0)
    polyhedron      3    ``vertices`` [[x, y, z], ...] (convex hull, >= 4); ``corner_radius`` (0)
    superellipse    2    ``a``, ``b``, ``n`` (>= 1)
    superquadric    3    ``a``, ``b``, ``c``, ``e1``, ``e2`` (in (0, 2])
    image           2/3  ``file`` (.npy / .npz binary or labelled mask, relative to the scene
                         file), ``key`` (.npz array), ``label`` (all non-zero voxels),
                         ``spacing`` (1), ``smooth`` (1.5 voxels)
    library         2/3  ``file``: a clone library (:mod:`rve.clonelib`, .npz) as ``femdem
                         clone`` writes it; ``count`` (all): the first ``count`` grains, each a
                         template with an equal share of ``fraction``
    ==============  ==== ===========================================================
``[contact]``
    law ("linear" when every grain is an analytic disc / sphere, else "volumetric") | "linear" |
    "volumetric" | "node"; kn (``stiffness_ratio`` x pressure x d^(dim-2) for the linear and node
    laws, ``stiffness_ratio`` x pressure / d for the volumetric law, d the mean diameter,
    pressure the packing pressure); kt (= kn); mu (0.5); restitution (0.5);
    stiffness_ratio (1000; only used when kn is omitted; faceted 3D level-set grains need several
    thousand: a corner sinks as (F / kn)^(1/3) under the volumetric law, docs/tradeoffs.md).
``[engine]``
    dt (dt_safety x critical step); dt_safety (0.2; used when dt is omitted): 0 < dt_safety <=
    the packing stability limit dt_stable / dt_critical of :func:`rve.integrate.stable_timestep`
    (rounded down to 0.001, as ``rve.engine.Simulation.max_dt_safety``), which depends on dim,
    local_damping and restitution: 0.31 in 2D and 0.259 in 3D at the defaults (local damping 0.3,
    restitution 0.5), lower for stronger damping (restitution 0.1: 0.148 / 0.121, so the default
    0.2 is refused there); refused here before any grain is built (global_damping lowers the limit
    further, which the engine checks once the grains' critical step is known); local_damping
    (0.3, Cundall's alpha: quasi-static tests; the engine's own default is 0); global_damping (0);
    skin (0.1 x the smallest bounding radius); max_overlap (0.25 of the smaller radius).
``[packing]``
    pressure (100e3, isotropic consolidation target, compression positive); compaction_mu (0.1;
    friction while compressing, low = dense; "working" keeps mu); initial_solid_fraction (discs /
    spheres: 0.5 in 2D, 0.3 in 3D; other shapes: 0.3 in 2D, 0.15 in 3D, as grains are placed by
    their bounding circles / spheres); tol (0.01, relative stress error); unbalanced_tol
    (0.02); max_steps (400000); check_every (200); aspect (square / cube: dim side ratios);
    random_orientation (true); servo_gain (0.1): the cell's stress-servo gain while
    consolidating (the [cell] value applies to the loading path; 0.2 was found to oscillate on
    widely graded small packings); shear_free (true in periodic mode): after the consolidation,
    servo the shear stresses to zero as well, to the same tolerances (a small packing holds
    shear stresses of 10-30 % of p when only its normal stresses are controlled).
``[cell]``
    the fields of :class:`rve.cell.CellKnobs` with its defaults, for the loading path:
    steps_per_increment (200), strain_rate (none), min_steps (10), relax (false), unbalanced_tol
    (0.01), max_relax_steps (20000), relax_check_every (50), servo_gain (0.2, per servo time
    max(dt, 0.2 dt_critical): below the default time step the servo's rate per unit time does not
    depend on dt, so it needs no scaling with dt_safety), max_servo_strain_rate (none: cap on the
    servo's strain rate, 1/s), max_servo_strain (3e-2, 0 < value < 0.5: the default cap, the
    servo's largest strain per servo time, used when max_servo_strain_rate is none; it stops a
    stress target far from the current stress from overshooting into an OverlapError or a
    collapsed cell, and leaves ordinary runs, which ask for <= 0.028, untouched), tangent
    ("contact"), perturbation (1e-5).
``[[path]]`` (none: pack only)
    One table per loading stage: name ("stage<i>"), kind, increments (10), steps_per_increment
    ([cell] value), axis (axial axis: "y" in 2D, "z" in 3D), and by kind:

    ============ ==================================================================================
    isotropic    ``pressure`` (target, ramped over the increments) or ``strain`` (compression of
                 every axis)
    biaxial      ``strain`` axial compression; ``confining`` (packing pressure) held on the lateral
                 axis. 3D: plane strain, zero strain along ``fixed_axis`` (the remaining axis of
                 highest index)
    triaxial     3D only: ``strain``; ``confining`` on both lateral axes (drained triaxial)
    simple_shear ``strain`` = engineering shear gamma in ``plane`` ("xy", or "xz", "yz" in 3D);
                 ``confining`` (packing pressure) held on the plane's second axis, other
                 components at zero strain. The cell's velocity gradient is that of simple
                 shear, u_i = gamma x_j: the strain rate plus its spin (``stage_spin``), so the
                 principal axes rotate as in a simple-shear apparatus. Periodic only.
    pure_shear   ``strain``: -strain on ``axis``, +strain on the first other axis (isochoric)
    undrained    ``strain``: constant volume, -strain on ``axis``, +strain/(dim-1) on the others
    custom       ``strain`` (total over the stage) and ``stress`` (targets), tension positive,
                 each a table by component ({yy = -0.01, xy = 0.002}) or a list of nv numbers
                 (``nan`` in a stress list = not controlled); a component with a stress target
                 is stress-controlled, the rest strain-controlled (missing strain = 0)
    ============ ==================================================================================

    Stress targets are ramped linearly from the stress at the start of the stage to the target
    over the increments (a constant target when they are equal); shear components not named are
    strain-controlled at zero.
``[output]``
    dir ("results/<name>", relative to the working directory); every (1): a CSV row every N
    increments (and at each stage end); csv (true); plots (true); vtu (true): grain snapshots
    after packing and at each stage end; vtu_every (0): also every N increments; vtu_surface
    ("hull" | "points", 3D); disc_segments (32); sphere_points (64); diagnostics ([]): names
    from ``rve.diagnostics.NAMES`` (e.g. "peak", "critical_state", "dilation_angle", "fabric"),
    evaluated after every increment by a ``DiagnosticsTracker``; their outputs become CSV
    columns (``diag_<key>`` where a key repeats a base column); checkpoint (true): ``Cell.save``
    (and the tracker's state) after packing and at the end of each stage.
"""

from __future__ import annotations

import dataclasses
import math
import os
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["SceneError", "RVEScene", "TemplateSpec", "StageSpec", "OutputSpec", "load_rve_scene",
           "max_dt_safety", "stage_controls", "stage_spin", "library_info", "read_library", "read_mask", "SHAPES",
           "KINDS", "VOIGT_NAMES"]

SHAPES = {2: ("disc", "ellipse", "polygon", "superellipse", "image", "library"),
          3: ("sphere", "ellipsoid", "polyhedron", "superquadric", "image", "library")}
ALL_SHAPES = ("disc", "sphere", "ellipse", "ellipsoid", "polygon", "polyhedron", "superellipse",
              "superquadric", "image", "library")
KINDS = ("isotropic", "biaxial", "triaxial", "simple_shear", "pure_shear", "undrained", "custom")
LAWS = ("linear", "volumetric", "node")
VOIGT_NAMES = {2: ("xx", "yy", "xy"), 3: ("xx", "yy", "zz", "yz", "xz", "xy")}
AXES = ("x", "y", "z")
SECTIONS = ("rve", "grains", "contact", "engine", "packing", "cell", "path", "output")
_MISSING = object()


class SceneError(ValueError):
    """A scene field has a bad value; the message names the field, the value and what is allowed."""

    collective = True


def _show(v: Any) -> str:
    s = repr(v)
    return s if len(s) <= 100 else s[:97] + "..."


def _fail(fld: str, value: Any, allowed: str) -> SceneError:
    return SceneError(f"{fld} = {_show(value)}; allowed: {allowed}")


def _is_num(v) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


class _Table:
    """Reads one table field by field; ``done()`` rejects the keys nobody read."""

    #: when a list, every typed read appends (field, kind, default, allowed) to it: the scene
    #: reference (tools/scene_reference.py, docs/scenes.md) is built from these records
    recorder: list | None = None

    def __init__(self, data, path: str):
        if not isinstance(data, dict):
            raise _fail(path, data, "a table")
        self.d, self.path, self.seen = data, path, set()

    def note(self, key, kind, default, allowed=""):
        if _Table.recorder is not None:
            _Table.recorder.append((self.f(key), kind, None if default is _MISSING else default, allowed))

    def f(self, key: str) -> str:
        return f"{self.path}.{key}" if self.path else key

    def has(self, key: str) -> bool:
        return key in self.d

    def get(self, key: str, default=_MISSING):
        self.note(key, "value", default)
        self.seen.add(key)
        if key in self.d:
            return self.d[key]
        if default is _MISSING:
            raise SceneError(f"{self.f(key)} is missing; allowed: it is required here")
        return default

    def num(self, key, default=_MISSING, lo=None, hi=None, lo_open=False, hi_open=False):
        want = "a finite number"
        if lo is not None:
            want += f" {'>' if lo_open else '>='} {lo}"
        if hi is not None:
            want += f"{' and' if lo is not None else ''} {'<' if hi_open else '<='} {hi}"
        self.note(key, "number", default, want)
        v = self.get(key, default)
        if v is default and not self.has(key):
            return v
        if not _is_num(v) or not math.isfinite(v):
            raise _fail(self.f(key), v, want)
        if lo is not None and (v < lo or (lo_open and v == lo)):
            raise _fail(self.f(key), v, want)
        if hi is not None and (v > hi or (hi_open and v == hi)):
            raise _fail(self.f(key), v, want)
        return float(v)

    def int(self, key, default=_MISSING, lo=None, hi=None):
        want = "an integer" + (f" >= {lo}" if lo is not None else "") + (f" <= {hi}" if hi is not None else "")
        self.note(key, "integer", default, want)
        v = self.get(key, default)
        if v is default and not self.has(key):
            return v
        if not isinstance(v, int) or isinstance(v, bool) or (lo is not None and v < lo) or (hi is not None and v > hi):
            raise _fail(self.f(key), v, want)
        return int(v)

    def bool(self, key, default=_MISSING):
        self.note(key, "boolean", default, "true or false")
        v = self.get(key, default)
        if not isinstance(v, bool):
            raise _fail(self.f(key), v, "true or false")
        return v

    def str(self, key, default=_MISSING, choices=None):
        self.note(key, "string", default, "one of " + ", ".join(map(repr, choices)) if choices else "a string")
        v = self.get(key, default)
        if v is default and not self.has(key):
            return v
        if not isinstance(v, str) or (choices is not None and v not in choices):
            raise _fail(self.f(key), v, "one of " + ", ".join(map(repr, choices)) if choices else "a string")
        return v

    def vector(self, key, length=None, default=_MISSING, positive=False):
        want = "a list of " + (f"{length} " if length else "") + ("positive " if positive else "") + "finite numbers"
        self.note(key, "list of numbers", default, want)
        v = self.get(key, default)
        if v is default and not self.has(key):
            return v
        if not isinstance(v, list) or not all(_is_num(x) and math.isfinite(x) for x in v) or \
                (length is not None and len(v) != length) or (positive and not all(x > 0 for x in v)):
            raise _fail(self.f(key), v, want)
        return tuple(float(x) for x in v)

    def points(self, key, dim, min_n):
        want = f"a list of >= {min_n} points, each a list of {dim} finite numbers"
        self.note(key, "list of points", _MISSING, want)
        v = self.get(key)
        if not isinstance(v, list) or len(v) < min_n or not all(
                isinstance(p, list) and len(p) == dim and all(_is_num(x) and math.isfinite(x) for x in p) for p in v):
            raise _fail(self.f(key), v, want)
        return tuple(tuple(float(x) for x in p) for p in v)

    def done(self):
        unknown = sorted(set(self.d) - self.seen)
        if unknown:
            extra = f" (also {', '.join(map(repr, unknown[1:]))})" if unknown[1:] else ""
            raise SceneError(f"{self.f(unknown[0])}: unknown key {unknown[0]!r}{extra}; allowed keys here: "
                             f"{', '.join(sorted(self.seen)) or '(none)'}")


# ------------------------------------------------------------------------------------------------
# the validated scene
# ------------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class TemplateSpec:
    """One grain template: shape, its parameters (validated), fraction, level-set resolution."""

    shape: str
    params: dict
    fraction: float | None
    name: str
    cells_across: int = 40
    node_spacing_fraction: float = 0.08
    levelset: bool = True  # False only for analytic discs / spheres
    file: str | None = None  # resolved path (image, library)
    where: str = ""  # the scene field it came from, for messages


@dataclass(frozen=True)
class StageSpec:
    """One loading stage; ``stage_controls`` turns it into a strain increment and stress targets."""

    index: int
    name: str
    kind: str
    increments: int
    axis: int
    strain: float | None = None
    confining: float | None = None
    pressure: float | None = None
    fixed_axis: int | None = None
    plane: tuple | None = None
    strain_vector: tuple | None = None  # custom: (nv,) total strain
    stress_vector: tuple | None = None  # custom: (nv,) targets, nan = strain-controlled
    steps_per_increment: int | None = None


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
        from .packing import PackingSpec

        p = self.packing
        fr = None if self.templates[0].fraction is None else tuple(t.fraction for t in self.templates)
        return PackingSpec(n=self.n, sizes=self.sizes, fractions=fr,
                           initial_solid_fraction=p["initial_solid_fraction"], aspect=p["aspect"],
                           seed=self.seed, random_orientation=p["random_orientation"])


# ------------------------------------------------------------------------------------------------
# clone libraries (rve.clonelib .npz: written by `femdem clone`, read by shape = "library")
# ------------------------------------------------------------------------------------------------
def library_info(path) -> dict:
    """Format, version, dim and count of a clone library, from its header only."""
    import json

    try:
        from .clonelib import FORMAT, VERSION
    except ImportError as exc:
        raise ValueError(f"rve.clonelib is not available in this installation ({exc})") from None
    try:
        with np.load(path, allow_pickle=False) as z:
            a = json.loads(bytes(z["meta"]).decode())
    except (OSError, ValueError, KeyError) as exc:
        raise ValueError(f"not a clone library (.npz) ({exc})") from None
    fmt = a.get("format")
    if fmt != FORMAT:
        raise ValueError(f"format {fmt!r}, not {FORMAT!r}")
    version = int(a.get("version", -1))
    if version != VERSION:
        raise ValueError(f"clone-library version {version}; this reader supports {VERSION}")
    return {"format": fmt, "version": version, "dim": int(a["dim"]), "count": int(a["count"])}


def read_library(path, count: int | None = None) -> list:
    """The level sets of a clone library (:func:`rve.clonelib.load_library`), the first ``count``."""
    from .clonelib import load_library

    ls = list(load_library(path).levelsets)
    return ls if count is None else ls[:count]


def _read_mask_meta(path: str, key: str | None):
    """(ndim, shape) of an image file without loading it all (npy: memory map)."""
    ext = os.path.splitext(path)[1].lower()
    if ext == ".npy":
        a = np.load(path, mmap_mode="r", allow_pickle=False)
        return a.ndim, a.shape
    if ext == ".npz":
        with np.load(path, allow_pickle=False) as z:
            names = list(z.files)
            if key is None:
                if not names:
                    raise ValueError("no arrays in the file")
                key = names[0]
            if key not in names:
                raise KeyError(key)
            a = z[key]
            return a.ndim, a.shape
    raise ValueError(f"extension {ext!r}")


def read_mask(path: str, key: str | None = None, label: int | None = None) -> np.ndarray:
    """Boolean mask of an image file (.npy / .npz): ``== label`` or non-zero."""
    ext = os.path.splitext(path)[1].lower()
    if ext == ".npy":
        a = np.load(path, allow_pickle=False)
    else:
        with np.load(path, allow_pickle=False) as z:
            a = z[key or z.files[0]]
    return (a == label) if label is not None else (a != 0)


# ------------------------------------------------------------------------------------------------
# parsing
# ------------------------------------------------------------------------------------------------
def expand_rve_preset(data: dict, preset: str | None = None) -> dict:
    """Fill the knobs a scene leaves unset from a named preset (:mod:`rve.presets`); a new dict.

    ``preset`` (the CLI's ``--preset``) wins over ``rve.preset``. Mapping: n_grains ->
    grains.n; cells_across and max_node_spacing_fraction -> every level-set template's
    cells_across and node_spacing_fraction; dt_safety -> engine.dt_safety (unless engine.dt is
    given); steps_per_increment, relax, unbalanced_tol, tangent -> [cell]. The FE² knob
    newton_rtol and levelset_dtype (float32 grids are a library option) do not apply here.
    """
    import copy

    from .presets import PRESETS, apply_preset

    out = copy.deepcopy(data)
    rv = out.get("rve") if isinstance(out.get("rve"), dict) else None
    name = rv.pop("preset", None) if rv is not None else None
    where = "rve.preset"
    if preset is not None:
        name, where = preset, "--preset"
    if name is None:
        return out
    if name not in PRESETS:
        raise _fail(where, name, f"one of {sorted(PRESETS)}")
    k = apply_preset(name)
    grains = out.setdefault("grains", {})
    if isinstance(grains, dict):
        grains.setdefault("n", k["n_grains"])
        for tpl in grains.get("templates", []) or []:
            if isinstance(tpl, dict) and (tpl.get("shape") not in ("disc", "sphere", "library", "image", None)
                                          or tpl.get("levelset")):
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
            raise SceneError(f"scene = {str(p)!r}: not a text file (binary data); allowed: a TOML text file "
                             "(see scenes/rve_*.toml)") from None
        except OSError as exc:
            raise SceneError(f"scene = {str(p)!r} cannot be read ({exc.strerror})") from None
        if not data:
            raise SceneError(f"scene = {str(p)!r} is empty; allowed: a scene with at least a [grains] table "
                             "or a [[path]] stage (see scenes/rve_*.toml and docs/scenes.md)")
        source = str(p)
        base = p.parent if base_dir is None else Path(base_dir)
        default_name = p.stem
    elif isinstance(scene, dict):
        data = scene
        base = Path(base_dir) if base_dir is not None else Path.cwd()
        default_name = "rve"
    else:
        raise SceneError(f"scene = {_show(scene)}; allowed: a TOML file path or a dict")
    data = expand_rve_preset(data, preset)
    top = _Table(data, "")
    unknown = [k for k in data if k not in SECTIONS]
    if unknown:
        raise SceneError(f"{unknown[0]}: unknown section {unknown[0]!r}; allowed sections: {', '.join(SECTIONS)}")

    # [rve]
    t = _Table(top.get("rve", {}), "rve")
    dim = t.int("dim", 2)
    if dim not in (2, 3):
        raise _fail("rve.dim", dim, "2 or 3")
    mode = t.str("mode", "periodic", ("periodic", "box"))
    seed = t.int("seed", 0, lo=0)
    name = t.str("name", default_name)
    if not name or any(c in name for c in "/\\"):
        raise _fail("rve.name", name, "a non-empty name without path separators")
    description = t.str("description", "")
    units = t.str("units", "SI")
    long_run = t.bool("long_run", False)
    t.done()
    nv = 3 if dim == 2 else 6

    # [packing] first: its pressure sets the default stiffness
    t = _Table(top.get("packing", {}), "packing")
    pressure = t.num("pressure", 100.0e3, lo=0, lo_open=True)
    cm = t.get("compaction_mu", 0.1)
    if cm == "working":
        compaction_mu = None
    elif _is_num(cm) and math.isfinite(cm) and cm >= 0:
        compaction_mu = float(cm)
    else:
        raise _fail("packing.compaction_mu", cm, "a finite number >= 0, or \"working\" (keep contact.mu)")
    packing = {
        "pressure": pressure, "compaction_mu": compaction_mu,
        "initial_solid_fraction": t.num("initial_solid_fraction", None, lo=0, hi=0.6,
                                        lo_open=True, hi_open=True),
        "tol": t.num("tol", 0.01, lo=0, lo_open=True, hi=1),
        "unbalanced_tol": t.num("unbalanced_tol", 0.02, lo=0, lo_open=True),
        "max_steps": t.int("max_steps", 400000, lo=1),
        "check_every": t.int("check_every", 200, lo=1),
        "aspect": t.vector("aspect", dim, None, positive=True),
        "random_orientation": t.bool("random_orientation", True),
        "shear_free": t.bool("shear_free", mode == "periodic"),
        "servo_gain": t.num("servo_gain", 0.1, lo=0, hi=1, lo_open=True, hi_open=True),
    }
    if packing["shear_free"] and mode == "box":
        raise _fail("packing.shear_free", True, "false in rve.mode = 'box' (the walls carry no shear)")
    t.done()

    # [grains]
    t = _Table(top.get("grains", {}), "grains")
    n = t.int("n", 100, lo=2)
    density = t.num("density", 2650.0, lo=0, lo_open=True)
    sizes, d_mean = _sizes(t.get("sizes", {"kind": "uniform", "low": 0.8e-3, "high": 1.2e-3}), "grains.sizes")
    raw_t = t.get("templates", [{"shape": "disc" if dim == 2 else "sphere"}])
    if not isinstance(raw_t, list) or not raw_t:
        raise _fail("grains.templates", raw_t, "a non-empty list of tables ([[grains.templates]])")
    templates = []
    for i, rt in enumerate(raw_t):
        templates.extend(_template(rt, f"grains.templates[{i}]", dim, base))
    t.done()
    fr = [tp.fraction for tp in templates]
    if any(f is not None for f in fr):
        if any(f is None for f in fr):
            raise _fail("grains.templates", [f for f in fr], "a fraction on every template or on none")
        if not math.isclose(sum(fr), 1.0, rel_tol=0, abs_tol=1e-6):
            raise _fail("grains.templates[*].fraction", fr, "fractions summing to 1")
    analytic = all(not tp.levelset for tp in templates)
    if packing["initial_solid_fraction"] is None:
        # placement uses bounding circles / spheres: elongated or angular grains need more room
        round_ = all(tp.shape in ("disc", "sphere") for tp in templates)
        packing["initial_solid_fraction"] = (0.5 if dim == 2 else 0.3) if round_ else (0.3 if dim == 2 else 0.15)

    # [contact]
    t = _Table(top.get("contact", {}), "contact")
    law_name = t.str("law", "linear" if analytic else "volumetric", LAWS)
    if law_name == "linear" and not analytic:
        raise _fail("contact.law", law_name, "'volumetric' or 'node' for level-set grains ('linear' is for "
                    "analytic discs / spheres only)")
    ratio = t.num("stiffness_ratio", 1000.0, lo=0, lo_open=True)
    auto_kn = ratio * pressure / d_mean if law_name == "volumetric" else ratio * pressure * d_mean ** (dim - 2)
    kn = t.num("kn", auto_kn, lo=0, lo_open=True)
    kt = t.num("kt", kn, lo=0, lo_open=True)
    mu = t.num("mu", 0.5, lo=0)
    restitution = t.num("restitution", 0.5, lo=0, lo_open=True, hi=1)
    t.done()
    from .contact import ContactLaw

    law = ContactLaw(law_name, kn=kn, kt=kt, mu=mu, restitution=restitution)

    # [engine]
    t = _Table(top.get("engine", {}), "engine")
    engine = {
        "dt": t.num("dt", None, lo=0, lo_open=True),
        "dt_safety": t.num("dt_safety", 0.2, lo=0, lo_open=True, hi=1),
        "local_damping": t.num("local_damping", 0.3, lo=0, hi=1, hi_open=True),
        "global_damping": t.num("global_damping", 0.0, lo=0),
        "skin": t.num("skin", None, lo=0, lo_open=True),
        "max_overlap": t.num("max_overlap", 0.25, lo=0, lo_open=True, hi=1),
    }
    if engine["dt"] is None:
        limit = max_dt_safety(dim, engine["local_damping"], law)
        if engine["dt_safety"] > limit:
            raise _fail("engine.dt_safety" + ("" if t.has("dt_safety") else " (the default)"), engine["dt_safety"],
                        f"0 < value <= {limit:g}, the packing stability limit dt_stable / dt_critical "
                        f"(rve.integrate.stable_timestep) for {dim}D grains at local_damping "
                        f"{engine['local_damping']:g} and restitution {law.restitution:g}; above it the time "
                        "integration can gain energy without any error (docs/tradeoffs.md, 'Safe envelope'). "
                        "Lower engine.dt_safety, or raise contact.restitution / lower engine.local_damping")
    t.done()

    knobs = _cell_knobs(top.get("cell", {}))
    stages = _path(top.get("path", []), dim, mode, pressure)
    output = _output(top.get("output", {}), name, dim)

    return RVEScene(name=name, description=description, units=units, dim=dim, mode=mode, seed=seed,
                    templates=tuple(templates), sizes=sizes, n=n, density=density, law=law,
                    stiffness_ratio=ratio, engine=engine, packing=packing, knobs=knobs, path=tuple(stages),
                    output=output, source=source, raw=data, long_run=long_run)


def max_dt_safety(dim: int, local_damping: float, law) -> float:
    """The largest engine.dt_safety accepted: the packing stability limit dt_stable / dt_critical
    (:func:`rve.integrate.stable_timestep`, without global damping, which only lowers it) rounded
    down to 0.001, as ``rve.engine.Simulation.max_dt_safety``; ``law`` a ContactLaw (restitution)."""
    from .integrate import max_dt_safety as _limit, stable_timestep

    return _limit(stable_timestep(1.0, dim, local_damping=local_damping, damping_ratio=law.damping_ratio), 1.0)


def _sizes(raw, path):
    from .packing import SizeDistribution

    t = _Table(raw, path)
    kind = t.str("kind", _MISSING, ("uniform", "lognormal", "grading"))
    if kind == "uniform":
        low = t.num("low", lo=0, lo_open=True)
        high = t.num("high", lo=0, lo_open=True)
        if high < low:
            raise _fail(f"{path}.high", high, f">= low ({low})")
        sd, d = SizeDistribution("uniform", low=low, high=high), 0.5 * (low + high)
    elif kind == "lognormal":
        mean = t.num("mean", lo=0, lo_open=True)
        std = t.num("std", lo=0)
        sd, d = SizeDistribution("lognormal", mean=mean, std=std), mean
    else:
        s = t.vector("sizes", positive=True)
        p = t.vector("passing")
        if len(s) < 2 or any(b <= a for a, b in zip(s, s[1:])):
            raise _fail(f"{path}.sizes", list(s), ">= 2 ascending sizes > 0")
        if len(p) != len(s) or any(b < a for a, b in zip(p, p[1:])) or p[0] < 0 or p[-1] != 1:
            raise _fail(f"{path}.passing", list(p), f"{len(s)} non-decreasing fractions in [0, 1] ending at 1")
        sd, d = SizeDistribution("grading", sizes=s, passing=p), float(np.interp(0.5, p, s))
    t.done()
    return sd, d


_SHAPE_PARAMS = {
    "ellipse": ("a", "b"), "ellipsoid": ("a", "b", "c"), "superellipse": ("a", "b", "n"),
    "superquadric": ("a", "b", "c", "e1", "e2"),
}


def _template(raw, path, dim, base) -> list:
    t = _Table(raw, path)
    shape = t.str("shape", _MISSING)
    if shape not in ALL_SHAPES:
        raise _fail(f"{path}.shape", shape, "one of " + ", ".join(map(repr, SHAPES[dim])))
    if shape not in SHAPES[dim]:
        raise _fail(f"{path}.shape", shape, f"for dim {dim}: " + ", ".join(map(repr, SHAPES[dim])))
    fraction = t.num("fraction", None, lo=0, hi=1)
    name = t.str("name", shape)
    params: dict = {}
    levelset = True
    fpath = None
    cells = t.int("cells_across", 40, lo=8)
    nsf = t.num("node_spacing_fraction", 0.08, lo=0.005, hi=0.5)
    if shape in ("disc", "sphere"):
        levelset = t.bool("levelset", False)
    elif shape in _SHAPE_PARAMS:
        for k in _SHAPE_PARAMS[shape]:
            params[k] = t.num(k, lo=0, lo_open=True)
        if shape == "superellipse" and params["n"] < 1:
            raise _fail(f"{path}.n", params["n"], "a finite number >= 1 (convex superellipse)")
        if shape == "superquadric":
            for k in ("e1", "e2"):
                if params[k] > 2:
                    raise _fail(f"{path}.{k}", params[k], "0 < value <= 2 (convex superquadric)")
    elif shape == "polygon":
        if t.has("vertices") and t.has("sides"):
            raise _fail(f"{path}.sides", t.d["sides"], "either vertices or sides, not both")
        if t.has("sides"):
            params["sides"] = t.int("sides", lo=3)
            params["circumradius"] = t.num("circumradius", 1.0, lo=0, lo_open=True)
        elif t.has("vertices"):
            params["vertices"] = t.points("vertices", 2, 3)
        else:
            raise SceneError(f"{path}.vertices is missing; allowed: vertices = [[x, y], ...] or sides = n")
        params["corner_radius"] = t.num("corner_radius", 0.0, lo=0)
    elif shape == "polyhedron":
        params["vertices"] = t.points("vertices", 3, 4)
        params["corner_radius"] = t.num("corner_radius", 0.0, lo=0)
    elif shape in ("image", "library"):
        f = t.str("file", _MISSING)
        fpath = str(Path(f) if os.path.isabs(f) else Path(base) / f)
        if not os.path.isfile(fpath):
            raise _fail(f"{path}.file", f, f"an existing file (looked for {fpath})")
        if shape == "image":
            key = t.str("key", None)
            params["key"] = key
            lab = t.get("label", None)
            if lab is not None and (not isinstance(lab, int) or isinstance(lab, bool)):
                raise _fail(f"{path}.label", lab, "an integer label")
            params["label"] = lab
            params["spacing"] = t.num("spacing", 1.0, lo=0, lo_open=True)
            params["smooth"] = t.num("smooth", 1.5, lo=0)
            try:
                nd, _shape = _read_mask_meta(fpath, key)
            except KeyError:
                raise _fail(f"{path}.key", key, "the name of an array in the .npz file") from None
            except Exception as exc:  # noqa: BLE001
                raise _fail(f"{path}.file", f, f"a .npy or .npz image ({exc})") from None
            if nd != dim:
                raise _fail(f"{path}.file", f, f"a {dim}D mask for rve.dim = {dim} (the file holds {nd}D)")
        else:
            count = t.int("count", None, lo=1)
            try:
                meta = library_info(fpath)
            except ValueError as exc:
                raise _fail(f"{path}.file", f, f"a clone library (rve.clonelib) as `femdem clone` writes ({exc})") \
                    from None
            if meta["dim"] != dim:
                raise _fail(f"{path}.file", f, f"a {dim}D library for rve.dim = {dim} (it is {meta['dim']}D)")
            total = meta["count"]
            k = total if count is None else min(count, total)
            t.done()
            share = None if fraction is None else fraction / k
            return [TemplateSpec(shape="library", params={"index": i}, fraction=share, name=f"{name}[{i}]",
                                 cells_across=cells, node_spacing_fraction=nsf, levelset=True, file=fpath,
                                 where=path) for i in range(k)]
    t.done()
    return [TemplateSpec(shape=shape, params=params, fraction=fraction, name=name, cells_across=cells,
                         node_spacing_fraction=nsf, levelset=levelset, file=fpath, where=path)]


#: bounds of [cell] numbers beyond "> 0" / ">= 0" (the same as rve.cell.CellKnobs checks)
_CELL_BOUNDS = {
    "servo_gain": dict(lo=0, lo_open=True, hi=1, hi_open=True),
    "max_servo_strain": dict(lo=0, lo_open=True, hi=0.5, hi_open=True),
    "unbalanced_tol": dict(lo=0, lo_open=True),
    "perturbation": dict(lo=0, lo_open=True),
}


def _cell_knobs(raw):
    from .cell import CellKnobs

    t = _Table(raw, "cell")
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
        raise SceneError(f"cell.{key} = {_show(kw.get(key))}; {msg.split(';', 1)[-1].strip()}") from None


def _axis(t: _Table, key, default, dim):
    v = t.get(key, default)
    names = AXES[:dim]
    if v not in names:
        raise _fail(t.f(key), v, "one of " + ", ".join(map(repr, names)))
    return names.index(v)


def _components(t: _Table, key, dim, allow_nan):
    """A Voigt vector from a table by component name or a list of nv numbers."""
    names = VOIGT_NAMES[dim]
    nv = len(names)
    v = t.get(key, None)
    if v is None:
        return None
    fld = t.f(key)
    out = np.full(nv, np.nan if allow_nan else 0.0)
    if isinstance(v, dict):
        for k, x in v.items():
            if k not in names:
                raise _fail(f"{fld}.{k}", x, f"a component name among {', '.join(names)}")
            if not _is_num(x) or not math.isfinite(x):
                raise _fail(f"{fld}.{k}", x, "a finite number")
            out[names.index(k)] = float(x)
        return tuple(out)
    if isinstance(v, list) and len(v) == nv and all(_is_num(x) for x in v) and \
            all(math.isfinite(x) or (allow_nan and math.isnan(x)) for x in v):
        return tuple(float(x) for x in v)
    raise _fail(fld, v, f"a table by component ({', '.join(names)}) or a list of {nv} numbers"
                + (" (nan = not controlled)" if allow_nan else ""))


def _path(raw, dim, mode, pressure) -> list:
    if isinstance(raw, dict):
        raw = [raw]
    if not isinstance(raw, list):
        raise _fail("path", raw, "a list of tables ([[path]])")
    stages = []
    names = set()
    for i, r in enumerate(raw):
        p = f"path[{i}]"
        t = _Table(r, p)
        kind = t.str("kind", _MISSING, KINDS)
        name = t.str("name", f"stage{i}")
        if name in names:
            raise _fail(f"{p}.name", name, "a name not used by another stage")
        names.add(name)
        inc = t.int("increments", 10, lo=1)
        spi = t.int("steps_per_increment", None, lo=1)
        axis = _axis(t, "axis", AXES[dim - 1], dim)
        kw: dict = {}
        if kind == "isotropic":
            if t.has("pressure") == t.has("strain"):
                raise SceneError(f"{p}: kind 'isotropic' needs exactly one of pressure (target, compression "
                                 "positive) or strain (compression of every axis); allowed: one of them")
            kw["pressure"] = t.num("pressure", None, lo=0, lo_open=True)
            kw["strain"] = t.num("strain", None, lo=-0.5, hi=0.5)
        elif kind == "custom":
            kw["strain_vector"] = _components(t, "strain", dim, False) or tuple([0.0] * (3 if dim == 2 else 6))
            sv = _components(t, "stress", dim, True)
            kw["stress_vector"] = sv or tuple([math.nan] * (3 if dim == 2 else 6))
            if mode == "box":
                sh = np.asarray(kw["strain_vector"])[dim:]
                ss = np.asarray(kw["stress_vector"])[dim:]
                if np.any(sh != 0) or np.any(np.isfinite(ss)):
                    raise _fail(f"{p}.strain", r.get("strain"), "no shear components in rve.mode = 'box' "
                                "(the walls are axis-aligned)")
        else:
            kw["strain"] = t.num("strain", lo=-0.5, hi=0.5)
            if kind == "triaxial" and dim == 2:
                raise _fail(f"{p}.kind", kind, "'biaxial' in 2D ('triaxial' is 3D only)")
            if kind in ("biaxial", "triaxial", "simple_shear"):
                kw["confining"] = t.num("confining", pressure, lo=0, lo_open=True)
            if kind == "biaxial" and dim == 3:
                others = [a for a in range(3) if a != axis]
                fa = _axis(t, "fixed_axis", AXES[others[-1]], 3)
                if fa == axis:
                    raise _fail(f"{p}.fixed_axis", AXES[fa], "an axis other than the axial one")
                kw["fixed_axis"] = fa
            if kind == "simple_shear":
                if mode == "box":
                    raise _fail(f"{p}.kind", kind, "a normal-strain path in rve.mode = 'box' (simple shear "
                                "needs the periodic cell)")
                planes = ("xy",) if dim == 2 else ("xy", "xz", "yz")
                pl = t.str("plane", "xy", planes)
                kw["plane"] = (AXES.index(pl[0]), AXES.index(pl[1]))
        t.done()
        stages.append(StageSpec(index=i, name=name, kind=kind, increments=inc, axis=axis,
                                steps_per_increment=spi, **kw))
    return stages


def _nonempty(t: _Table, key: str, v: str) -> str:
    if not v.strip():
        raise _fail(t.f(key), v, "a folder path such as \"results/run1\" (relative to the working directory)")
    return v


def _output(raw, name, dim) -> OutputSpec:
    t = _Table(raw, "output")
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
        raise _fail("output.diagnostics", diag, "a list of diagnostic names")
    if diag:
        try:
            from . import diagnostics as _d
        except ImportError:
            raise _fail("output.diagnostics", diag, "[] (rve.diagnostics is not available in this installation)") \
                from None
        known = tuple(getattr(_d, "NAMES", ()))
        for j, x in enumerate(diag):
            if x not in known:
                raise _fail(f"output.diagnostics[{j}]", x, "one of " + ", ".join(map(repr, known)))
        if len(set(diag)) != len(diag):
            raise _fail("output.diagnostics", diag, "names without repeats")
        try:  # the tracker knows which names exist in this dimension
            _d.DiagnosticsTracker(list(diag), dim)
        except ValueError as exc:
            raise _fail("output.diagnostics", diag, f"names available in {dim}D ({exc})") from None
    out["diagnostics"] = tuple(diag)
    t.done()
    return OutputSpec(**out)


# ------------------------------------------------------------------------------------------------
# loading stages -> cell controls
# ------------------------------------------------------------------------------------------------
def stage_controls(stage: StageSpec, dim: int) -> tuple[np.ndarray, np.ndarray]:
    """(total strain increment (nv,), stress targets (nv,) with NaN = strain-controlled).

    Tension-positive Voigt components with engineering shear, as :meth:`rve.cell.Cell.deform`
    takes them; every shear component not named stays strain-controlled at zero.
    """
    nv = 3 if dim == 2 else 6
    de = np.zeros(nv)
    tgt = np.full(nv, np.nan)
    a = stage.axis
    others = [b for b in range(dim) if b != a]
    k = stage.kind
    if k == "isotropic":
        if stage.pressure is not None:
            tgt[:dim] = -stage.pressure
        else:
            de[:dim] = -stage.strain
    elif k == "biaxial":
        de[a] = -stage.strain
        lat = others if dim == 2 else [b for b in others if b != stage.fixed_axis]
        tgt[lat] = -stage.confining
    elif k == "triaxial":
        de[a] = -stage.strain
        tgt[others] = -stage.confining
    elif k == "simple_shear":
        i, j = stage.plane
        de[_voigt_index(i, j, dim)] = stage.strain
        tgt[j] = -stage.confining
    elif k == "pure_shear":
        de[a] = -stage.strain
        de[others[0]] = stage.strain
    elif k == "undrained":
        de[a] = -stage.strain
        de[others] = stage.strain / (dim - 1)
    else:
        de[:] = stage.strain_vector
        tgt[:] = stage.stress_vector
        de[np.isfinite(tgt)] = 0.0
    return de, tgt


def stage_spin(stage: StageSpec, dim: int) -> np.ndarray:
    """The spin of a stage over its whole length, as :meth:`rve.cell.Cell.deform` takes it (2D:
    (W_xy,), 3D: (W_yz, W_xz, W_xy)): simple shear u_i = gamma x_j has W_ij = gamma / 2; every
    other kind is spin-free."""
    w = np.zeros(1 if dim == 2 else 3)
    if stage.kind == "simple_shear":
        i, j = stage.plane
        w[_voigt_index(i, j, dim) - dim] = 0.5 * stage.strain if i < j else -0.5 * stage.strain
    return w


def _voigt_index(i, j, dim) -> int:
    from .homogenize import VOIGT

    for k, (a, b) in enumerate(VOIGT[dim]):
        if {a, b} == {i, j}:
            return k
    raise ValueError(f"no Voigt component ({i}, {j}) in {dim}D")
