"""The Broyden secant tangent of one Gauss point (``tangent_update = "broyden"``).

After every RVE run the point's tangent B gets Broyden's rank-1 correction from the change of
strain s and stress y since the previous run of the same step, B <- B + (y - B s) s^T / (s^T s),
so that B s = y: the tangent agrees with the RVE along the strains Newton explores (the contact
tangent is an affine bound and stays stiff at the peak, where Newton then stalls). A strain change
below ``min_strain`` (max |component|) is skipped: the RVE's dynamic noise would dominate it. The
matrix is kept across steps (committed with the step, restored by a rollback); the secant pairs of
a new step start at the committed state (zero strain, committed stress).
"""

from __future__ import annotations

import numpy as np

__all__ = ["BroydenSecant"]


class BroydenSecant:
    """One point's secant tangent: committed matrix, trial matrix and the last (strain, stress)."""

    def __init__(self, tangent, stress, min_strain: float):
        self.min_strain = float(min_strain)
        self.B_c = np.array(tangent, dtype=float).reshape(len(stress), len(stress))
        self.B = self.B_c.copy()
        self.restart(stress)

    def restart(self, stress) -> None:
        """The secant pairs of a new step start at the committed state (zero strain, ``stress``)."""
        self.last_de = np.zeros(len(stress))
        self.last_sig = np.array(stress, dtype=float)

    def update(self, de, sig) -> np.ndarray:
        """Broyden's rank-1 update with strain ``de`` (from the committed state) and stress ``sig``
        of a run; returns a copy of the tangent."""
        s = de - self.last_de
        if np.max(np.abs(s)) >= self.min_strain:
            B = self.B
            B += np.outer(sig - self.last_sig - B @ s, s) / (s @ s)
            self.last_de = np.array(de, dtype=float)
            self.last_sig = np.array(sig, dtype=float)
        return self.B.copy()

    def commit(self, stress) -> None:
        self.B_c[:] = self.B
        self.restart(stress)

    def rollback(self, stress) -> None:
        self.B[:] = self.B_c
        self.restart(stress)

    def load(self, B_c, stress) -> None:
        """Restore a committed matrix (a checkpoint's)."""
        self.B_c = np.array(B_c, dtype=float).reshape(self.B_c.shape)
        self.B = self.B_c.copy()
        self.restart(stress)
