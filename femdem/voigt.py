"""Voigt notation at the FE / material-point interface: :mod:`rve.util.voigt` (one convention for
both packages; this module re-exports it)."""

from rve.util.voigt import *  # noqa: F403
from rve.util.voigt import __all__  # noqa: F401
