"""Input validation for FE² scenes and material parameters: :mod:`rve.util.validation`.

One reader and one error serve both packages (the RVE scenes read with the same
:class:`~rve.util.validation.Table`): every bad input raises :class:`SceneError` whose message
names the field (a dotted path such as ``bcs[2].side``), the value given and what is allowed,
``<field> = <value>; allowed: <what>``. This module re-exports those names.
"""

from __future__ import annotations

from rve.util.validation import (
    MISSING,
    REQUIRED,
    SceneError,
    Table,
    check_matrix,
    check_vector,
    fail,
    is_number,
    missing,
    read_toml,
    show,
)

__all__ = [
    "SceneError",
    "Table",
    "REQUIRED",
    "MISSING",
    "check_vector",
    "check_matrix",
    "fail",
    "missing",
    "is_number",
    "read_toml",
    "show",
]
