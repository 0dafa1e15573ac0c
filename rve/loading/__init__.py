"""Loading paths: how a stage drives a cell (strain increment, stress targets, spin), as a registry.

    base.py    StageSpec, LoadingPath (parse, controls, spin), register, PATHS, stage_controls
    paths.py   isotropic, biaxial, triaxial, simple_shear, pure_shear, undrained, custom

Used by the RVE scenes (:mod:`rve.scene`: ``[[path]]`` tables) and by the Chapter 2 study drivers
(:func:`rve.diagnostics.run_stage`). A new path is one class in ``paths.py`` (or any module
imported before the scene is read) decorated with ``@register``.
"""

from . import paths  # noqa: F401 - registers the built-in paths
from .base import (
    AXES,
    PATHS,
    VOIGT_NAMES,
    LoadingPath,
    PathContext,
    StageSpec,
    kinds,
    register,
    stage_controls,
    stage_spin,
)

__all__ = [
    "AXES",
    "PATHS",
    "VOIGT_NAMES",
    "LoadingPath",
    "PathContext",
    "StageSpec",
    "kinds",
    "register",
    "stage_controls",
    "stage_spin",
]
