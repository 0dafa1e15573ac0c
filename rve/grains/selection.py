"""Which clones go into a packing: an elongation filter and a count."""

from __future__ import annotations

import numpy as np

from .cloning import CloneSet

__all__ = ["select_clones"]


def select_clones(
    clones: CloneSet, *, max_elongation: float | None = None, count: int | None = None
) -> CloneSet:
    """Clones kept for a packing: those with elongation L / S <= ``max_elongation`` (None: all), the
    first ``count`` of them (None: all), in generation order.

    Very elongated clones need large bounding spheres (a low initial solid fraction, many
    neighbours per grain) and many surface nodes; an RVE that must stay cheap leaves them out. The
    kept set no longer has the parents' elongation statistics: compare it with a mutation report.
    """
    if not isinstance(clones, CloneSet):
        raise ValueError(f"clones: {type(clones).__name__}; allowed: a CloneSet")
    if max_elongation is not None and not (np.isfinite(max_elongation) and max_elongation >= 1.0):
        raise ValueError(f"max_elongation: {max_elongation!r}; allowed: None or a finite value >= 1 (L / S)")
    if count is not None and (
        isinstance(count, bool) or not isinstance(count, (int, np.integer)) or count < 1
    ):
        raise ValueError(f"count: {count!r}; allowed: None or an integer >= 1")
    keep = np.arange(len(clones))
    if max_elongation is not None:
        keep = keep[clones.elongation <= max_elongation]
    if count is not None:
        if keep.size < count:
            raise ValueError(
                f"count: {count}; only {keep.size} of {len(clones)} clones have elongation <= "
                f"{max_elongation}; allowed: more clones, a larger max_elongation or a smaller count"
            )
        keep = keep[:count]
    if keep.size == 0:
        raise ValueError(
            f"max_elongation: {max_elongation}; no clone qualifies (smallest elongation "
            f"{clones.elongation.min():.3g})"
        )
    return clones.subset(keep)
