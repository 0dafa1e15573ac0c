"""Moved to :mod:`rve.engine.laws` (contact laws) and :mod:`rve.engine.pairs` (pair kernels)."""

from .engine.laws import KEYBASE, LAW_LINEAR, LAW_NODE, LAW_VOLUMETRIC, LAWS, ContactLaw  # noqa: F401
