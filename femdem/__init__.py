"""femdem: multiscale FEM x DEM for granular media.

The macroscale (DOLFINx) side of the project. The discrete side lives in the sibling package
:mod:`rve`, which never imports this one.
"""

__version__ = "0.1.0"
