"""Moved to :mod:`femdem.io.output` and :mod:`femdem.io.fields` (kept for one release)."""

from .io.fields import FieldWriter  # noqa: F401
from .io.output import plot_reactions, write_csv  # noqa: F401
