"""rve: the discrete side of femdem.

LS-DEM engine (level sets, grain templates, contact, integration, boundaries), the periodic
representative volume cell, packings, micromechanical diagnostics, morphology and cloning.
This package never imports :mod:`femdem` or DOLFINx.
"""

__version__ = "0.1.0"
