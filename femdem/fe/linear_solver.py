"""The linear solver of an FE² problem: a PETSc KSP on the tangent matrix, configured from
``solver.petsc`` (defaults: a direct LU solve, MUMPS when PETSc has it, else SuperLU_dist on
several ranks). Options PETSc refuses or does not use are reported as a :class:`SceneError`
naming the option."""

from __future__ import annotations

from .._fenics import PETSc
from ..validate import SceneError

__all__ = ["make_ksp"]


def make_ksp(A, comm, petsc_options: dict, prefix: str):
    """A KSP on ``A`` with the defaults and the user's ``petsc_options`` set under ``prefix``
    (a prefix of its own, so the options of two problems never mix; removed again after set-up)."""
    ksp = PETSc.KSP().create(comm)
    ksp.setOperators(A)
    ksp.setOptionsPrefix(prefix)
    opts = PETSc.Options()
    defaults = {"ksp_type": "preonly", "pc_type": "lu"}
    if PETSc.Sys.hasExternalPackage("mumps"):
        defaults["pc_factor_mat_solver_type"] = "mumps"
    elif comm.size > 1 and PETSc.Sys.hasExternalPackage("superlu_dist"):
        defaults["pc_factor_mat_solver_type"] = "superlu_dist"
    user = dict(petsc_options)
    for k, val in {**defaults, **user}.items():
        opts[prefix + k] = val if not isinstance(val, bool) else ("true" if val else "false")
    try:
        ksp.setFromOptions()
        unused = [k for k in user if not k.startswith("mat_") and not opts.used(prefix + k)]
    except PETSc.Error as exc:
        unused, error = None, exc
    for k in {**defaults, **user}:
        del opts[prefix + k]
    if unused is None:
        raise SceneError(
            f"solver.petsc = {user!r}: PETSc refused these options (error {error.ierr}: "
            f"{str(error).strip().splitlines()[-1][:120]}); allowed: valid KSP / PC options "
            f'and values, e.g. ksp_type = "preonly", pc_type = "lu"'
        )
    if unused:
        raise SceneError(
            f"solver.petsc.{unused[0]} = {user[unused[0]]!r}: PETSc did not use this option "
            "(misspelt, or not an option of the chosen solver); allowed: KSP / PC options such "
            "as ksp_type, pc_type, pc_factor_mat_solver_type, ksp_rtol"
        )
    return ksp
