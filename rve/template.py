"""Moved to :mod:`rve.geometry` (template.py, bank.py, mass.py, nodes.py); kept for one release."""

from .geometry.bank import TemplateBank, pack_templates  # noqa: F401
from .geometry.levelset import OUTSIDE, LevelSet, _bank_eval2, _bank_eval3, _bank_interp2, _bank_interp3  # noqa: F401
from .geometry.mass import (
    HEAVISIDE_EPS_CELLS,
    SMOOTHING_CORRECTION_RATIO,
    _mass_properties,  # noqa: F401
    heaviside,
    heaviside_weights,
)
from .geometry.template import (
    DEFAULT_NODE_SPACING_FRACTION,
    GrainTemplate,
    disc_template,  # noqa: F401
    sphere_template,
)
