"""Moved to :mod:`rve.engine.neighbors`."""

from .engine.neighbors import (
    CellTooSmallError,
    bins_for_cell,
    build_verlet,
    grain_pair_csr,  # noqa: F401
    pair_keys,
)
