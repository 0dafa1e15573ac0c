"""The finite-element side of FE²: the problem (spaces, forms, residual, strain increments,
commit/rollback; ``problem.py``), its regions (``regions.py``), its linear solver
(``linear_solver.py``), the operations the macro drivers call (``operations.py``) and the nonlocal
average (``nonlocal_average.py``). Meshing and boundary conditions are :mod:`femdem.meshing` and
:mod:`femdem.boundary`."""

from .problem import FE2Problem, default_quadrature_degree, strain_voigt  # noqa: F401
