"""Material-point models and their registry.

Models are looked up by the name a scene gives (``[materials.X] model = "linear_elastic"``). A
registry entry is a class (or factory) with

- ``PARAMS``: a sequence of :class:`~femdem.materials.base.Param` (validated before any work),
- optionally ``check_params(params, where[, given])``: checks across parameters, raising
  ``SceneError`` (``given``, when it takes it: the keys the scene set, before defaults),
- a constructor ``cls(dim, n_points, context=PointContext, **params)`` returning an object that
  obeys :class:`~femdem.materials.base.MaterialPointModel`.

Entries may be registered lazily as ``"module:attribute"`` strings so that heavy models (the DEM
one) are imported only when a scene uses them::

    register("linear_elastic", LinearElastic)

# The DEM adapter (femdem/materials/dem/, class DEMModel) registers lazily once it exists, so
# that importing femdem does not import the rve engine.
if importlib.util.find_spec(__name__ + ".dem") is not None:  # pragma: no cover - until it exists
    register("dem", __name__ + ".dem:DEMModel")
    register("dem", "femdem.materials.dem:DEMModel")     # resolved on first use
"""

from __future__ import annotations

import importlib
import importlib.util
import inspect
from typing import Any

from .base import MaterialPointModel, Param, PointContext, Region, check_response, validate_params
from .linear_elastic import LinearElastic, isotropic_stiffness

__all__ = [
    "MaterialPointModel",
    "Param",
    "PointContext",
    "Region",
    "LinearElastic",
    "isotropic_stiffness",
    "register",
    "unregister",
    "get",
    "available",
    "create",
    "validate",
    "check_response",
    "validate_params",
]

_REGISTRY: dict[str, Any] = {}


def register(name: str, factory: Any, *, overwrite: bool = False) -> None:
    """Register a model class/factory (or a lazy ``"module:attr"`` string) under ``name``."""
    if not isinstance(name, str) or not name:
        raise ValueError(f"model name {name!r}: expected a non-empty string")
    if name in _REGISTRY and not overwrite and _REGISTRY[name] is not factory:
        raise ValueError(f"material model {name!r} is already registered (pass overwrite=True)")
    _REGISTRY[name] = factory


def unregister(name: str) -> None:
    _REGISTRY.pop(name, None)


def available() -> list[str]:
    return sorted(_REGISTRY)


def get(name: str) -> Any:
    """The factory registered under ``name`` (lazy entries are imported now)."""
    try:
        entry = _REGISTRY[name]
    except KeyError:
        raise KeyError(
            f"material model {name!r} is not registered; available: {', '.join(available())}"
        ) from None
    if isinstance(entry, str):
        mod, _, attr = entry.partition(":")
        try:
            entry = getattr(importlib.import_module(mod), attr)
        except (ImportError, AttributeError) as e:
            raise ImportError(
                f"material model {name!r} is registered as {_REGISTRY[name]!r}, which cannot be imported: {e}"
            ) from e
        _REGISTRY[name] = entry
    return entry


def validate(name: str, params: dict, where: str) -> dict:
    """Validate ``params`` for model ``name``; returns them with defaults filled in."""
    factory = get(name)
    schema = getattr(factory, "PARAMS", None)
    if schema is None:
        return dict(params)
    out = validate_params(schema, params, where, model=name)
    cross = getattr(factory, "check_params", None)
    if cross is not None:  # checks across parameters (d_min <= d_max, files that must exist)
        if "given" in inspect.signature(cross).parameters:
            cross(out, where, given=frozenset(params))
        else:
            cross(out, where)
    return out


def create(
    name: str, dim: int, n_points: int, params: dict, context: PointContext | None = None
) -> MaterialPointModel:
    """Instantiate model ``name`` for ``n_points`` points (params already validated)."""
    factory = get(name)
    return factory(dim=dim, n_points=n_points, context=context, **params)


register("linear_elastic", LinearElastic)

# The DEM adapter (femdem/materials/dem/, class DEMModel) registers lazily once it exists, so
# that importing femdem does not import the rve engine.
if importlib.util.find_spec(__name__ + ".dem") is not None:  # pragma: no cover - until it exists
    register("dem", __name__ + ".dem:DEMModel")
