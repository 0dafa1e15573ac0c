"""Moved to :mod:`rve.engine.integrate`."""

from .engine.integrate import (
    Z_MAX,
    critical_timestep,
    matrix_to_quat,
    max_dt_safety,  # noqa: F401
    quat_to_matrix,
    stable_timestep,
)
