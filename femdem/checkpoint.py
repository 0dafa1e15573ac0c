"""Moved to :mod:`femdem.io.checkpoint` (kept for one release)."""

from .io.checkpoint import *  # noqa: F401,F403
