"""Moved to :mod:`femdem.io.localization` (kept for one release)."""

from .io.localization import *  # noqa: F401,F403
from .io.localization import __all__  # noqa: F401
