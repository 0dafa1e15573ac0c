"""Moved to :mod:`rve.geometry.levelset`; this path is kept for one release."""

from .geometry.levelset import OUTSIDE, LevelSet, _bank_eval2, _bank_eval3, _bank_interp2, _bank_interp3  # noqa: F401
