"""Moved to :mod:`rve.grains.library`; this path is kept for one release."""

from .grains.library import (
    FORMAT,
    VERSION,
    CloneLibrary,
    is_library,
    load_library,
    save_clones,  # noqa: F401
    save_library,
)
