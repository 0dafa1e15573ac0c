"""The smoke size of the examples: small enough for a test run, asked for by ``FEMDEM_SMOKE=1``."""

from __future__ import annotations

import os

__all__ = ["SMOKE_VARIABLE", "smoke_requested"]

#: the environment variable that asks the examples (and ``femdem demo --smoke``) for their smoke size
SMOKE_VARIABLE = "FEMDEM_SMOKE"


def smoke_requested(smoke: bool | None = None) -> bool:
    """``smoke`` when given, else whether ``FEMDEM_SMOKE`` is set to anything but "" or "0"."""
    if smoke is None:
        return os.environ.get(SMOKE_VARIABLE, "0") not in ("", "0")
    return bool(smoke)
