"""Moved to :mod:`rve.scene.vtu`; this path is kept for one release."""

from .scene.vtu import PVDCollection, grain_mesh, write_grains_vtu, write_pvd  # noqa: F401
