"""Moved to :mod:`rve.grains` (knobs, dna, cloning, pca, polish, selection, report, plots).

This path is kept for one release.
"""

from .grains.cloning import CloneSet, clone  # noqa: F401
from .grains.dna import MorphologicalDNA, _ellipsoid_radius, extract_dna  # noqa: F401
from .grains.knobs import INTERPOLATIONS, METHODS, PCA_MODELS, PCA_VARIANCE_DEFAULT, CloningKnobs  # noqa: F401
from .grains.pca import _pca, _stretched_field  # noqa: F401
from .grains.plots import plot_gallery, plot_histograms  # noqa: F401
from .grains.polish import PolishResult, polish  # noqa: F401
from .grains.radial_levelset import radial_levelset  # noqa: F401
from .grains.report import (  # noqa: F401
    REPORT_QUANTITIES,
    SPECTRUM_DEGREES,
    MutationReport,
    mutation_report,
    radius_spectrum,  # noqa: F401
)
from .grains.sampling import _balanced_picks, _kernel_bootstrap  # noqa: F401
from .grains.selection import select_clones  # noqa: F401
