"""The named knobs of the diagnostics' criteria and constructions (docs/diagnostics.md)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["DiagnosticKnobs"]


@dataclass(frozen=True)
class DiagnosticKnobs:
    """Criteria and construction knobs (named, with defaults).

    peak_drop_deg        a friction-angle maximum is a *peak* once a later value lies at least
                         this far below it (1.0 deg).
    cs_window            strain window (equivalent strain) over which critical state is tested
                         (0.05).
    cs_friction_tol_deg  critical state: |d Phi / d eps_s| * cs_window at most this (least-squares
                         drift over the window) (2.0 deg: a 1438-disc sample fluctuates by about
                         +/- 1.5 deg about its residual friction).
    cs_dilatancy_tol     critical state: |d eps_v / d eps_s| = 2 |sin psi| over the window at most
                         this (0.05).
    cs_min_points        samples a window must hold (4).
    cs_smoothing         critical state and its peak: centred moving average over this many
                         samples of Phi and eps_v before the peak and the windows are tested (1:
                         the raw series). A small sample's friction angle jumps by several
                         degrees between increments, and a late jump can pass its early peak.
    ccb_window           CCB region: fraction of each cell vector kept (periodic cells; default
                         rve.diagnostics.ccb.DEFAULT_PERIODIC_WINDOW) or of the sample's bounding box (boxes;
                         default None = whole sample).
    static_tol           mechanisms: a sticking contact is *static* when its rolling and
                         rotation lengths over the interval are both below static_tol x
                         max|de| x mean|d| (0.05).
    rolling_ratio        mechanisms: a sticking contact *rolls* when its rolling length is at
                         least rolling_ratio x its rigid-rotation length, else it *rotates* (1.0).
    rattler_contacts     coordination: grains with at most this many contacts are rattlers (1).
    """

    peak_drop_deg: float = 1.0
    cs_window: float = 0.05
    cs_friction_tol_deg: float = 2.0
    cs_dilatancy_tol: float = 0.05
    cs_min_points: int = 4
    cs_smoothing: int = 1
    ccb_window: float | None = None
    static_tol: float = 0.05
    rolling_ratio: float = 1.0
    rattler_contacts: int = 1

    def __post_init__(self):
        for name in (
            "peak_drop_deg",
            "cs_window",
            "cs_friction_tol_deg",
            "cs_dilatancy_tol",
            "static_tol",
            "rolling_ratio",
        ):
            v = getattr(self, name)
            if not (np.isfinite(v) and v > 0):
                raise ValueError(f"diagnostics.{name}: {v!r}; allowed: a finite value > 0")
        if self.cs_min_points < 2:
            raise ValueError(f"diagnostics.cs_min_points: {self.cs_min_points}; allowed: >= 2")
        if int(self.cs_smoothing) != self.cs_smoothing or self.cs_smoothing < 1:
            raise ValueError(f"diagnostics.cs_smoothing: {self.cs_smoothing!r}; allowed: an integer >= 1")
        if self.ccb_window is not None and not (0 < self.ccb_window <= 1):
            raise ValueError(f"diagnostics.ccb_window: {self.ccb_window!r}; allowed: None or 0 < value <= 1")
        if self.rattler_contacts < 0:
            raise ValueError(f"diagnostics.rattler_contacts: {self.rattler_contacts}; allowed: >= 0")

    @classmethod
    def for_sample(cls, n_grains: int, reference: int = 1438, smoothing: int = 3, **kw) -> DiagnosticKnobs:
        """Critical-state knobs for a sample of ``n_grains``: the friction and dilatancy
        tolerances of the defaults (set for the thesis' ``reference`` = 1438-disc core) times
        sqrt(reference / n_grains), the 1/sqrt(N) scaling of a sample mean's fluctuation (the
        friction angle's standard deviation over the second half of the Chapter 2 tests was
        3.97 deg at 100 discs and 2.28 deg at 400, a ratio of 1.74 against sqrt(4) = 2;
        docs/diagnostics.md), and ``smoothing`` for ``cs_smoothing``; other knobs as given in
        ``kw``. A sample at least as large as ``reference`` keeps the default tolerances."""
        if int(n_grains) != n_grains or n_grains < 1:
            raise ValueError(f"diagnostics.for_sample n_grains: {n_grains!r}; allowed: an integer >= 1")
        f = max(1.0, float(np.sqrt(reference / n_grains)))
        base = cls()
        return cls(
            **{
                "cs_friction_tol_deg": base.cs_friction_tol_deg * f,
                "cs_dilatancy_tol": base.cs_dilatancy_tol * f,
                "cs_smoothing": smoothing,
                **kw,
            }
        )
