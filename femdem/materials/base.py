"""The material-point contract and its helpers (numpy only, no DOLFINx).

A material-point model is vectorized over the Gauss points that one region owns on one rank
(owned cells only; ghost cells are never computed). The macroscale solver calls, per global load
(sub)step:

1. ``update(strain_increment)`` any number of times (one per Newton iterate); each call starts
   from the last *committed* state, with the total strain increment of the step so far;
2. ``commit()`` once, when the step converged (the last update becomes the committed state), or
   ``rollback()`` when the step is cut back (the trial state is discarded).

Voigt ordering: :mod:`femdem.voigt`. ``n_points`` may be 0 (a rank with no cell of the region);
then every array has leading size 0 and the model must still accept the calls.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any, Protocol, runtime_checkable

import numpy as np

from ..validate import REQUIRED, SceneError, fail, missing

__all__ = ["MaterialPointModel", "PointContext", "Param", "validate_params", "Region", "check_response"]


@runtime_checkable
class MaterialPointModel(Protocol):
    """What the FE² solver needs from a constitutive model at its Gauss points."""

    dim: int  #: 2 (plane strain) or 3
    n_points: int  #: this rank's owned quadrature points of the region (ghost cells excluded)

    def update(self, strain_increment: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``strain_increment`` (n_gp, nv) Voigt, engineering shear, measured from the last
        committed state -> ``stress`` (n_gp, nv) and ``tangent`` (n_gp, nv, nv) = d stress / d strain.
        Must not change the committed state."""
        ...

    def commit(self) -> None:
        """Accept the last update as the new committed state."""
        ...

    def rollback(self) -> None:
        """Discard any trial state; the committed state stays."""
        ...

    def state_dict(self) -> dict:
        """Committed state as numpy arrays / scalars (nested dicts allowed), for checkpoints."""
        ...

    def load_state_dict(self, d: dict) -> None:
        """Restore what :meth:`state_dict` returned (same rank count and point layout)."""
        ...

    def diagnostics(self) -> dict[str, np.ndarray]:
        """Per-point scalar fields (n_gp,) of the committed state, written as cell averages."""
        ...


@dataclass(frozen=True)
class PointContext:
    """Where a model's points are. Passed to every model factory.

    Attributes:
        region: region name.
        coords: (n_gp, 3) physical coordinates of the points (z = 0 in 2D).
        weights: (n_gp,) integration weight x |det J| (the volume each point represents).
        global_ids: (n_gp,) int64 ids independent of the rank count
            (original input cell index x points per cell + local point index): use them to seed
            anything random so that results do not depend on the partition.
        comm: the mesh communicator (mpi4py), or None.
        points_per_cell: quadrature points per cell.
    """

    region: str
    coords: np.ndarray
    weights: np.ndarray
    global_ids: np.ndarray
    comm: Any = None
    points_per_cell: int = 1

    @staticmethod
    def empty(region: str = "all") -> PointContext:
        return PointContext(region, np.zeros((0, 3)), np.zeros(0), np.zeros(0, dtype=np.int64))


# ------------------------------------------------------------------------------------------------
# material parameter schemas
# ------------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class Param:
    """One material parameter: name, kind ('float' | 'int' | 'bool' | 'str' | 'vector'), default
    (``REQUIRED`` for none), an optional check ``value -> str | None`` (None = fine, else what is
    allowed), a one-line doc and its unit (SI; "" for a pure number or a name)."""

    name: str
    kind: str = "float"
    default: Any = REQUIRED
    check: Callable[[Any], str | None] | None = None
    doc: str = ""
    choices: tuple = ()
    unit: str = ""


def _convert(p: Param, fieldname: str, v: Any) -> Any:
    num = isinstance(v, (int, float)) and not isinstance(v, bool)
    if p.kind == "float":
        if not num or not math.isfinite(v):
            raise fail(fieldname, v, "a finite number")
        v = float(v)
    elif p.kind == "int":
        if not isinstance(v, int) or isinstance(v, bool):
            raise fail(fieldname, v, "an integer")
    elif p.kind == "bool":
        if not isinstance(v, bool):
            raise fail(fieldname, v, "true or false")
    elif p.kind == "str":
        if not isinstance(v, str):
            raise fail(fieldname, v, "a string")
        if p.choices and v not in p.choices:
            raise fail(fieldname, v, f"one of {', '.join(map(repr, p.choices))}")
    elif p.kind == "vector":
        if not isinstance(v, (list, tuple, np.ndarray)) or not all(
            isinstance(x, (int, float, np.floating, np.integer))
            and not isinstance(x, bool)
            and math.isfinite(x)
            for x in v
        ):
            raise fail(fieldname, v, "a list of finite numbers")
        v = [float(x) for x in v]
    elif p.kind == "any":
        pass
    else:  # pragma: no cover - programming error
        raise ValueError(f"unknown Param kind {p.kind!r}")
    if p.check is not None:
        msg = p.check(v)
        if msg:
            raise fail(fieldname, v, msg)
    return v


def validate_params(
    schema: Sequence[Param], params: Mapping[str, Any], where: str, model: str = ""
) -> dict[str, Any]:
    """Check ``params`` against ``schema``; return them with defaults filled in.

    Raises :class:`SceneError` naming ``where.<key>`` for a missing, unknown or bad parameter.
    """
    if not isinstance(params, Mapping):
        raise fail(where, params, "a table of material parameters")
    names = {p.name for p in schema}
    unknown = sorted(set(params) - names)
    if unknown:
        raise SceneError(
            f"{where}.{unknown[0]}: unknown parameter {unknown[0]!r}"
            f"{' for model ' + repr(model) if model else ''}; allowed: "
            f"{', '.join(sorted(names)) or '(none)'}"
        )
    out = {}
    for p in schema:
        if p.name in params:
            out[p.name] = _convert(p, f"{where}.{p.name}", params[p.name])
        elif p.default is REQUIRED:
            raise missing(
                f"{where}.{p.name}", f"it is required{' for model ' + repr(model) if model else ''} ({p.doc})"
            )
        else:
            out[p.name] = p.default
    return out


# ------------------------------------------------------------------------------------------------
# regions
# ------------------------------------------------------------------------------------------------
@dataclass
class Region:
    """A set of cells carrying one material model.

    ``predicate(x)`` takes points ``x`` shaped (3, n) and returns a boolean mask (n,); a cell
    belongs to the first region (in scene order) whose predicate holds at its midpoint. The solver
    fills ``cells`` (local owned cell indices, sorted), ``point_blocks`` (quadrature-space block
    index of each of the region's points, cell-major), ``local_points`` (their positions in the
    rank's owned-point arrays, ``cell * points_per_cell + q``) and ``model`` when it sets up.
    """

    name: str
    predicate: Callable[[np.ndarray], np.ndarray]
    material: str
    params: dict = field(default_factory=dict)
    model_name: str = ""
    cells: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.int32))
    point_blocks: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))
    local_points: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))
    model: Any = None

    @property
    def n_points(self) -> int:
        return int(self.point_blocks.size)


def check_response(
    name: str, stress: Any, tangent: Any, n: int, nv: int
) -> tuple[np.ndarray, np.ndarray, bool]:
    """Validate a model's update output; returns (stress, tangent, all_finite).

    Shapes are programming errors (raise); non-finite values are a divergence signal (returned).
    """
    stress = np.asarray(stress, dtype=float)
    tangent = np.asarray(tangent, dtype=float)
    if stress.shape != (n, nv):
        raise ValueError(
            f"region {name!r}: model.update returned stress of shape {stress.shape}, expected {(n, nv)}"
        )
    if tangent.shape != (n, nv, nv):
        raise ValueError(
            f"region {name!r}: model.update returned tangent of shape {tangent.shape}, expected {(n, nv, nv)}"
        )
    ok = bool(np.isfinite(stress).all() and np.isfinite(tangent).all())
    return stress, tangent, ok
