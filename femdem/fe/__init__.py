"""The finite-element side of FE²: the problem (spaces, forms, residual, strain increments,
commit/rollback). Meshing and boundary conditions are :mod:`femdem.meshing` and :mod:`femdem.boundary`."""

from .problem import FE2Problem, default_quadrature_degree, strain_voigt  # noqa: F401
