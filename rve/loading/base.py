"""A loading path as one class: what it reads from a ``[[path]]`` table, and how it drives a cell.

A :class:`LoadingPath` turns a validated :class:`StageSpec` into the controls that
:meth:`rve.cell.Cell.deform` takes: the total strain increment of the stage and the stress
targets (:meth:`LoadingPath.controls`), and the spin (:meth:`LoadingPath.spin`). Its
:meth:`LoadingPath.parse` reads the kind's own keys from the stage's table. ``register`` adds a
path to :data:`PATHS`; the RVE scenes (:mod:`rve.scene`) and the Chapter 2 study drivers
(:mod:`rve.diagnostics.studies`) look kinds up there.

Conventions: controls are tension-positive Voigt components with engineering shear (2D xx, yy,
xy; 3D xx, yy, zz, yz, xz, xy), NaN = strain-controlled; the stage keys ``strain`` (axial
compression), ``confining`` and ``pressure`` are positive in compression (geomechanics).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..util.validation import TableReader, fail, is_number

__all__ = [
    "AXES",
    "VOIGT_NAMES",
    "PATHS",
    "StageSpec",
    "PathContext",
    "LoadingPath",
    "register",
    "kinds",
    "stage_controls",
    "stage_spin",
]

AXES = ("x", "y", "z")
VOIGT_NAMES = {2: ("xx", "yy", "xy"), 3: ("xx", "yy", "zz", "yz", "xz", "xy")}


@dataclass(frozen=True)
class StageSpec:
    """One loading stage; its path (``kind``) turns it into strain increments and stress targets."""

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
class PathContext:
    """What a path's parser may need beyond its table: the scene's dimension and mode, the packing
    pressure (the default confining stress), the stage's axial axis, its field prefix and its raw table."""

    dim: int
    mode: str
    pressure: float
    axis: int
    where: str
    raw: dict


class LoadingPath:
    """One kind of loading stage. Subclasses set ``kind`` and ``summary`` and define ``controls``."""

    #: the ``kind`` of a ``[[path]]`` table
    kind: str = ""
    #: one sentence for the scene reference (docs/scenes.md)
    summary: str = ""
    #: True when the stage compresses along its ``axis``: the runner plots against that axis
    axial: bool = False

    def parse(self, table: TableReader, ctx: PathContext) -> dict:
        """The kind's own StageSpec fields read from ``table`` (raises SceneError on a bad value)."""
        return {}

    def controls(self, stage: StageSpec, dim: int) -> tuple[np.ndarray, np.ndarray]:
        """(total strain increment (nv,), stress targets (nv,) with NaN = strain-controlled)."""
        raise NotImplementedError

    def spin(self, stage: StageSpec, dim: int) -> np.ndarray:
        """The spin over the whole stage (2D: (W_xy,), 3D: (W_yz, W_xz, W_xy)); none by default."""
        return np.zeros(1 if dim == 2 else 3)


#: kind -> LoadingPath, in registration order
PATHS: dict[str, LoadingPath] = {}


def register(cls):
    """Class decorator: register one instance of a LoadingPath subclass under its ``kind``."""
    if not (isinstance(cls, type) and issubclass(cls, LoadingPath)) or not cls.kind:
        raise ValueError(f"loading.register: {cls!r}; allowed: a LoadingPath subclass with a kind")
    if cls.kind in PATHS:
        raise ValueError(f"loading.register: kind {cls.kind!r} is registered already; allowed: a new kind")
    PATHS[cls.kind] = cls()
    return cls


def kinds() -> tuple[str, ...]:
    """The registered kinds, in registration order."""
    return tuple(PATHS)


def stage_controls(stage: StageSpec, dim: int) -> tuple[np.ndarray, np.ndarray]:
    """(total strain increment (nv,), stress targets (nv,) with NaN = strain-controlled).

    Tension-positive Voigt components with engineering shear, as :meth:`rve.cell.Cell.deform`
    takes them; every shear component not named stays strain-controlled at zero.
    """
    return PATHS[stage.kind].controls(stage, dim)


def stage_spin(stage: StageSpec, dim: int) -> np.ndarray:
    """The spin of a stage over its whole length, as :meth:`rve.cell.Cell.deform` takes it."""
    return PATHS[stage.kind].spin(stage, dim)


# ------------------------------------------------------------------------------------------------
# helpers the paths share
# ------------------------------------------------------------------------------------------------
def blank_controls(dim: int) -> tuple[np.ndarray, np.ndarray]:
    """A zero strain increment and no stress target, (nv,) each."""
    nv = 3 if dim == 2 else 6
    return np.zeros(nv), np.full(nv, np.nan)


def voigt_index(i, j, dim) -> int:
    """The Voigt index of the component (i, j) in ``dim`` dimensions."""
    from ..homogenize import VOIGT

    for k, (a, b) in enumerate(VOIGT[dim]):
        if {a, b} == {i, j}:
            return k
    raise ValueError(f"no Voigt component ({i}, {j}) in {dim}D")


def read_axis(t: TableReader, key, default, dim) -> int:
    """An axis name ("x", "y", "z" up to ``dim``) read from the table, as its index."""
    v = t.get(key, default)
    names = AXES[:dim]
    if v not in names:
        raise fail(t.f(key), v, "one of " + ", ".join(map(repr, names)))
    return names.index(v)


def read_components(t: TableReader, key, dim, allow_nan):
    """A Voigt vector from a table by component name or a list of nv numbers (None if absent)."""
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
                raise fail(f"{fld}.{k}", x, f"a component name among {', '.join(names)}")
            if not is_number(x) or not math.isfinite(x):
                raise fail(f"{fld}.{k}", x, "a finite number")
            out[names.index(k)] = float(x)
        return tuple(out)
    if (
        isinstance(v, list)
        and len(v) == nv
        and all(is_number(x) for x in v)
        and all(math.isfinite(x) or (allow_nan and math.isnan(x)) for x in v)
    ):
        return tuple(float(x) for x in v)
    raise fail(
        fld,
        v,
        f"a table by component ({', '.join(names)}) or a list of {nv} numbers"
        + (" (nan = not controlled)" if allow_nan else ""),
    )
