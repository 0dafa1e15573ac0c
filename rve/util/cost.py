"""Cost and memory estimates made before any work, so that a scene that would not fit in memory
is refused and one that would take hours asks for a say-so.

The rates are the engine's measured throughput (docs/performance.md, printed by
``benchmarks/bench_engine.py``: one core, M particle-steps per second) rounded down; the bytes per
grain are upper bounds of the engine's per-grain arrays, contact and neighbour buffers. Both are
named knobs here, not buried constants: an estimate is an order of magnitude, not a prediction.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass, field

__all__ = [
    "GRAIN_STEPS_PER_SECOND",
    "BYTES_PER_GRAIN",
    "LONG_RUN_SECONDS",
    "MEMORY_FRACTION",
    "Estimate",
    "memory_bytes",
    "rve_cost",
    "human_bytes",
    "human_seconds",
    "check",
]

#: particle-steps per second on one core by (dim, level set?) (docs/performance.md, rounded down)
GRAIN_STEPS_PER_SECOND = {(2, False): 5.0e6, (3, False): 1.0e6, (2, True): 1.0e6, (3, True): 4.0e4}
#: bytes per grain of an RVE (state, contacts, neighbour lists; level-set grains add node buffers)
BYTES_PER_GRAIN = {(2, False): 2_000, (3, False): 4_000, (2, True): 8_000, (3, True): 64_000}
#: a run estimated above this many seconds asks for --yes (or the scene's long_run = true)
LONG_RUN_SECONDS = 2 * 3600.0
#: refuse a run whose estimated memory exceeds this fraction of the machine's memory
MEMORY_FRACTION = 0.8
#: typical DEM steps of a consolidation (the engine stops earlier; max_steps bounds it)
PACKING_STEPS = 30_000


class CostError(ValueError):
    """Refused before any work: too big for memory, or too long without a say-so."""


@dataclass
class Estimate:
    """What a run will roughly cost: ``lines`` describe it, ``bytes`` and ``seconds`` bound it."""

    bytes: float = 0.0
    seconds: float = 0.0
    lines: list = field(default_factory=list)

    def summary(self) -> str:
        return "; ".join(
            self.lines
            + [
                f"estimated memory {human_bytes(self.bytes)}, "
                f"time {human_seconds(self.seconds)} (one core, order of magnitude)"
            ]
        )


def memory_bytes() -> float:
    """The machine's memory (MemTotal), or inf where it cannot be read."""
    try:
        with open("/proc/meminfo") as fh:
            for line in fh:
                if line.startswith("MemTotal:"):
                    return float(line.split()[1]) * 1024.0
    except OSError:
        pass
    try:
        return float(os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES"))
    except (ValueError, OSError, AttributeError):
        return math.inf


def rve_cost(dim: int, n_grains: int, steps: float, levelset: bool, template_bytes: float = 0.0) -> tuple:
    """(bytes, seconds) of one RVE of ``n_grains`` stepped ``steps`` times."""
    key = (int(dim), bool(levelset))
    return (
        n_grains * BYTES_PER_GRAIN[key] + template_bytes + 1.0e5,
        n_grains * steps / GRAIN_STEPS_PER_SECOND[key],
    )


def human_bytes(b: float) -> str:
    for unit, size in (("TB", 1e12), ("GB", 1e9), ("MB", 1e6), ("kB", 1e3)):
        if b >= size:
            return f"{b / size:.3g} {unit}"
    return f"{b:.0f} B"


def human_seconds(s: float) -> str:
    if s >= 86400 * 365:
        return f"{s / (86400 * 365):.3g} years"
    for unit, size in (("days", 86400), ("h", 3600), ("min", 60)):
        if s >= size:
            return f"{s / size:.3g} {unit}"
    return f"{s:.2g} s"


def check(est: Estimate, *, yes: bool, flag: str, memory: float | None = None) -> None:
    """Refuse an estimate over ``MEMORY_FRACTION`` of memory; above ``LONG_RUN_SECONDS`` without
    ``yes`` ask for ``--yes`` or the scene flag ``flag``. Raises :class:`CostError`."""
    mem = memory_bytes() if memory is None else memory
    if est.bytes > MEMORY_FRACTION * mem:
        raise CostError(
            f"this scene would need about {human_bytes(est.bytes)} of memory; this machine has "
            f"{human_bytes(mem)} ({est.summary()}). Make it smaller (fewer cells, points or grains)"
        )
    if est.seconds > LONG_RUN_SECONDS and not yes:
        raise CostError(
            f"this scene would take about {human_seconds(est.seconds)} ({est.summary()}). "
            f"To go ahead, run again with --yes or set {flag} = true in the scene"
        )
