"""The one place where DOLFINx and PETSc are imported.

The PyPI wheel ``dolfinx-solver-real`` needs ``import dolfinx_solver`` before ``dolfinx`` or
``petsc4py`` are imported (it sets up the bundled PETSc/MPICH). A conda-forge DOLFINx (>= 0.10)
has no such module and needs nothing. Every femdem module that needs the finite-element stack
does ``from femdem._fenics import dolfinx, fem, mesh, PETSc, MPI, ufl``.
"""

try:  # the PyPI wheel
    import dolfinx_solver  # noqa: F401
except ImportError:  # conda-forge or a source build
    dolfinx_solver = None

import basix  # noqa: E402
import basix.ufl  # noqa: E402
import dolfinx  # noqa: E402
import dolfinx.fem  # noqa: E402
import dolfinx.fem.petsc  # noqa: E402
import dolfinx.io  # noqa: E402
import dolfinx.mesh  # noqa: E402
import ufl  # noqa: E402
from mpi4py import MPI  # noqa: E402
from petsc4py import PETSc  # noqa: E402

fem = dolfinx.fem
mesh = dolfinx.mesh
io = dolfinx.io

_major, _minor = (int(p) for p in dolfinx.__version__.split(".")[:2])
if (_major, _minor) < (0, 10):
    raise ImportError(f"femdem needs DOLFINx >= 0.10, found {dolfinx.__version__}")

__all__ = ["basix", "dolfinx", "fem", "mesh", "io", "ufl", "MPI", "PETSc"]
