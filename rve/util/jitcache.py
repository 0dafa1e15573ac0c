"""Is the numba cache of the ``rve`` kernels warm? (to tell a user why the first run waits)."""

from __future__ import annotations

import glob
import os

__all__ = ["kernels_cached", "COMPILING_MESSAGE"]

COMPILING_MESSAGE = "compiling kernels (first run only; about a minute, cached for later runs)"


def kernels_cached() -> bool:
    """True when compiled ``rve.engine`` kernels are in numba's cache (``NUMBA_CACHE_DIR`` or
    ``rve/__pycache__``): then a run starts without compiling."""
    here = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    places = [
        os.path.join(here, "__pycache__", "engine*.nbi"),
        os.path.join(here, "engine", "__pycache__", "*.nbi"),
    ]
    cache = os.environ.get("NUMBA_CACHE_DIR")
    if cache:
        places += [
            os.path.join(cache, "rve_*", "**", "engine*.nbi"),
            os.path.join(cache, "rve_*", "engine", "**", "*.nbi"),
        ]
    return any(glob.glob(p, recursive=True) for p in places)
