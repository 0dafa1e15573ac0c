"""Moved to :mod:`rve.engine.walls` (walls) and :mod:`rve.engine.state` (the periodic cell)."""

from .engine import PeriodicCell, Wall  # noqa: F401
