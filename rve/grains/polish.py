"""Roundness matching by Laplacian (curvature) polishing of a level set (thesis Sec. 4.3, step 4)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import ndimage

from ..geometry.grid import _grid_coords
from ..geometry.levelset import LevelSet
from .corners import roundness
from .radial_levelset import _reinitialize
from .surface import principal_frame, surface, surface_area, volume

__all__ = ["PolishResult", "polish"]


def _heat(phi: np.ndarray, c: float, steps: int) -> np.ndarray:
    """``steps`` explicit Laplacian steps phi += c * (sum of neighbours - 2 dim phi)."""
    phi = np.array(phi, dtype=np.float64)
    dim = phi.ndim
    for _ in range(steps):
        p = np.pad(phi, 1, mode="edge")
        lap = -2.0 * dim * phi
        for a in range(dim):
            lo = [slice(1, -1)] * dim
            hi = [slice(1, -1)] * dim
            lo[a] = slice(0, -2)
            hi[a] = slice(2, None)
            lap += p[tuple(lo)] + p[tuple(hi)]
        phi += c * lap
    return phi


@dataclass(frozen=True)
class PolishResult:
    """What :func:`polish` returns: the polished level set, its roundness, the rounds used."""

    levelset: LevelSet
    roundness: float
    rounds: int


_REFINE_STEPS = 4  # bisection steps of the refined (method "pca") roundness matching


def polish(
    levelset: LevelSet,
    target: float,
    *,
    attack: float = 0.5,
    iterations: int = 4,
    max_rounds: int = 60,
    n_points: int | None = None,
    smoothing: float | None = None,
    preserve_volume: bool = False,
    refine: bool = False,
) -> PolishResult:
    """Laplacian (curvature) polishing until roundness >= target (thesis Sec. 4.3).

    Each round: ``iterations`` steps ``phi += dt lap(phi)``, ``dt = attack g^2 / (2 dim)``, then
    re-initialisation to a signed distance; ``preserve_volume`` shifts phi by (V0 - V) / A after
    each round; ``refine`` bisects (4 steps) between the last two rounds and keeps the state
    closest to the target. ``n_points``, ``smoothing``: the corner settings of the roundness
    (:func:`rve.grains.corners`).
    Returns (levelset, roundness reached, rounds used).
    """
    if not (0.0 < attack <= 1.0):
        raise ValueError(f"attack: {attack!r}; allowed: 0 < attack <= 1")
    if int(iterations) != iterations or iterations < 1:
        raise ValueError(f"iterations: {iterations!r}; allowed: an integer >= 1")
    ls = levelset
    r = roundness(ls, n_points=n_points, smoothing=smoothing)
    if r >= target:
        return PolishResult(ls, r, 0)
    v0 = volume(ls) if preserve_volume else None
    c = attack / (2.0 * ls.dim)
    prev, r_prev = ls, r
    for k in range(1, max_rounds + 1):
        phi = _heat(prev.phi, c, iterations)
        if not np.any(phi < 0):
            return PolishResult(prev, r_prev, k - 1)
        cur = _reinitialize(LevelSet(phi, prev.origin, prev.spacing))
        if preserve_volume:
            delta = (v0 - volume(cur)) / surface_area(cur)
            cur = LevelSet(np.asarray(cur.phi) - delta, cur.origin, cur.spacing)
        r = roundness(cur, n_points=n_points, smoothing=smoothing)
        if r >= target:
            if refine:
                lo, hi, best, rbest = 0.0, 1.0, cur, r
                if abs(r_prev - target) < abs(rbest - target):
                    best, rbest = prev, r_prev
                for _ in range(_REFINE_STEPS):
                    t = 0.5 * (lo + hi)
                    mix = LevelSet(
                        (1 - t) * np.asarray(prev.phi) + t * np.asarray(cur.phi), cur.origin, cur.spacing
                    )
                    rm = roundness(mix, n_points=n_points, smoothing=smoothing)
                    if rm >= target:
                        hi = t
                    else:
                        lo = t
                    if abs(rm - target) < abs(rbest - target):
                        best, rbest = mix, rm
                return PolishResult(best, rbest, k)
            return PolishResult(cur, r, k)
        prev, r_prev = cur, r
    return PolishResult(prev, r_prev, max_rounds)


def _resample(ls: LevelSet, cells_across: int) -> LevelSet:
    surf = surface(ls)
    c, axes = principal_frame(ls)
    ext = np.ptp(surf.vertices @ axes, axis=0).min()
    g = float(ext) / cells_across
    lo_box = surf.vertices.min(axis=0) - 4 * g
    hi_box = surf.vertices.max(axis=0) + 4 * g
    shape = tuple(int(s) for s in np.ceil((hi_box - lo_box) / g).astype(int) + 1)
    x = _grid_coords(lo_box, shape, g)
    idx = ((x - ls.origin) / ls.spacing).T
    phi = ndimage.map_coordinates(np.asarray(ls.phi, dtype=np.float64), idx, order=1, mode="nearest")
    # outside the old grid: distance grows at least linearly
    far = np.linalg.norm(
        np.maximum(0, np.maximum(ls.origin - x, x - (ls.origin + ls.spacing * (np.array(ls.shape) - 1)))),
        axis=1,
    )
    return LevelSet((phi + far).reshape(shape), lo_box, g)
