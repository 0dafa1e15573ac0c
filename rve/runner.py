"""Moved to :mod:`rve.scene` (runner.py, builder.py, outputs.py, restart.py); kept for one release."""

from .scene.builder import build_bank, build_cell, estimate_rve_scene  # noqa: F401
from .scene.outputs import BASE_COLUMNS  # noqa: F401
from .scene.restart import PROGRESS_FILE  # noqa: F401
from .scene.runner import RunResult, run_rve_scene  # noqa: F401
