"""One RVE description: :class:`RVESpec` (grains, contact, engine, packing, cell knobs) and its reader.

An RVE is described by the same five tables wherever it is used: an RVE scene (``femdem rve``,
:mod:`rve.scene.schema`, whose :class:`~rve.scene.schema.RVEScene` is an :class:`RVESpec` plus a
name, a loading path and outputs) and an FE² ``dem`` material (its ``[materials.X.rve]`` table,
:mod:`femdem.materials.dem`). :func:`read_rve_spec` validates such tables (every message names
the field, the value and what is allowed; unknown keys are errors) into a frozen
:class:`RVESpec`; :func:`rve.scene.builder.build_cell` turns one into a consolidated
:class:`rve.cell.Cell`. The keys and defaults are in docs/scenes.md, their meaning in
docs/rve_scenes.md.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ..engine import laws as _laws
from ..util.validation import SceneError, Table, TableReader, fail, is_number, show
from .grain_specs import TemplateSpec, read_grains

__all__ = ["RVESpec", "SPEC_SECTIONS", "LAWS", "read_rve_spec", "spec_fields", "max_dt_safety"]

#: the tables of an RVE description (an RVE scene adds rve, path and output)
SPEC_SECTIONS = ("grains", "contact", "engine", "packing", "cell")
#: the engine's contact laws (rve.engine.laws.TABLE): a new law file is a new scene value
LAWS = tuple(_laws.TABLE)


@dataclass(frozen=True)
class RVESpec:
    """A validated RVE description: what :func:`rve.scene.builder.build_cell` needs."""

    dim: int
    mode: str
    seed: int
    templates: tuple
    sizes: Any  # rve.packing.SizeDistribution
    n: int
    density: float
    law: Any  # rve.engine.ContactLaw
    stiffness_ratio: float
    engine: dict
    packing: dict
    knobs: Any  # rve.cell.CellKnobs

    @property
    def nv(self) -> int:
        return 3 if self.dim == 2 else 6

    @property
    def all_analytic(self) -> bool:
        return all(not t.levelset for t in self.templates)

    def packing_spec(self, seed: int | None = None):
        """The :class:`rve.packing.PackingSpec` of this RVE (``seed``: this one instead of ``self.seed``)."""
        from ..packing import PackingSpec

        p = self.packing
        fr = None if self.templates[0].fraction is None else tuple(t.fraction for t in self.templates)
        return PackingSpec(
            n=self.n,
            sizes=self.sizes,
            fractions=fr,
            initial_solid_fraction=p["initial_solid_fraction"],
            aspect=p["aspect"],
            seed=self.seed if seed is None else seed,
            random_orientation=p["random_orientation"],
        )


def spec_fields(top: Table, dim: int, mode: str, base, templates=None) -> dict:
    """The RVESpec fields (but ``seed``) from the tables of ``top``, read in the order packing
    (its pressure sets the stiffness), grains, contact, engine, cell; ``templates``: see
    :func:`read_rve_spec`."""
    packing = _packing_section(top.get("packing", {}), dim, mode)
    raw_grains = top.get("grains", {})
    grains = read_grains(raw_grains, dim, base)
    if templates is not None:
        if isinstance(raw_grains, dict) and "templates" in raw_grains:
            raise fail(
                top.field("grains.templates"), raw_grains["templates"], "nothing when the templates are given"
            )
        grains["templates"] = [
            TemplateSpec(
                shape="template",
                params={"template": t},
                fraction=None,
                name=t.name or f"template{i}",
                levelset=t.kind == "levelset",
                where=top.field(f"grains.templates[{i}]"),
            )
            for i, t in enumerate(templates)
        ]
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
    return dict(
        dim=dim,
        mode=mode,
        templates=tuple(grains["templates"]),
        sizes=grains["sizes"],
        n=grains["n"],
        density=grains["density"],
        law=law,
        stiffness_ratio=ratio,
        engine=engine,
        packing=packing,
        knobs=knobs,
    )


def read_rve_spec(
    data, dim: int, *, mode: str = "periodic", seed: int = 0, base=None, where: str = "", templates=None
) -> RVESpec:
    """An :class:`RVESpec` from a dict of the tables of :data:`SPEC_SECTIONS` (keys as in an RVE
    scene). ``where`` is the dotted field of the dict (``materials.sand.rve``): every message
    names its fields under it. Relative files (images, libraries) are taken from ``base`` (default:
    the working directory). ``templates``: grain templates built elsewhere (a list of
    :class:`rve.geometry.GrainTemplate`, e.g. clones), used instead of ``grains.templates``, in
    equal shares. Raises :class:`SceneError`."""
    top = Table(data, where)
    unknown = [k for k in top.data if k not in SPEC_SECTIONS]
    if unknown:
        raise SceneError(
            f"{top.field(unknown[0])}: unknown table {unknown[0]!r}; "
            f"allowed tables here: {', '.join(SPEC_SECTIONS)}"
        )
    try:
        fields = spec_fields(top, dim, mode, Path.cwd() if base is None else Path(base), templates)
    except SceneError as exc:
        if not where:
            raise
        raise SceneError(f"{where}.{exc}") from None
    return RVESpec(seed=seed, **fields)


def _tuple(v):
    return None if v is None else tuple(v)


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
        "stall_checks": t.int("stall_checks", None, lo=1),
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
