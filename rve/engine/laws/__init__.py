"""Contact laws: one module per law, a table of them, and the dispatch the kernels call.

A law module defines CODE, NAME, LEVELSET (may level-set grains use it) and the inline
functions ``pair_normal`` (disc/sphere pair: force and dF/d delta), ``wall_normal``,
``tangential_stiffness`` (discs), ``energy`` (discs) and, for level-set laws, ``node_stiffness``.
What all laws share (tangential spring, Coulomb cap, dashpot) is :mod:`.common`.

Adding a law: a module here, its entry in ``TABLE``, and one branch in each dispatcher below.

Laws (``ContactLaw.law``):

``linear``      per contact ``F_n = k_n delta`` (discs/spheres only; :mod:`.linear`)
``volumetric``  the default for level-set grains: a stiffness per unit boundary length/area
                (:mod:`.volumetric`)
``node``        the thesis' per-node stiffness (B.8), for comparison (:mod:`.node`)
``hertz``       Hertz-Mindlin for discs/spheres (:mod:`.hertz`)
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numba as nb
import numpy as np

from . import damping, hertz, linear, node, volumetric

#: every law, by name
TABLE = {m.NAME: m for m in (linear, volumetric, node, hertz)}
LAWS = {name: m.CODE for name, m in TABLE.items()}
LAW_LINEAR = linear.CODE
LAW_VOLUMETRIC = volumetric.CODE
LAW_NODE = node.CODE
LAW_HERTZ = hertz.CODE
KEYBASE = 1 << 29  # history key = direction * KEYBASE + node index


@nb.njit(cache=True, inline="always")
def pair_normal(law, kn, r1, r2, dist, dim):
    if law == LAW_VOLUMETRIC:
        return volumetric.pair_normal(kn, r1, r2, dist, dim)
    if law == LAW_HERTZ:
        return hertz.pair_normal(kn, r1, r2, dist, dim)
    return linear.pair_normal(kn, r1, r2, dist, dim)


@nb.njit(cache=True, inline="always")
def wall_normal(law, kn, r, delta, dim):
    if law == LAW_VOLUMETRIC:
        return volumetric.wall_normal(kn, r, delta, dim)
    if law == LAW_HERTZ:
        return hertz.wall_normal(kn, r, delta, dim)
    return linear.wall_normal(kn, r, delta, dim)


@nb.njit(cache=True, inline="always")
def tangential_stiffness(law, kt, ka, kn):
    if law == LAW_VOLUMETRIC:
        return volumetric.tangential_stiffness(kt, ka, kn)
    if law == LAW_HERTZ:
        return hertz.tangential_stiffness(kt, ka, kn)
    return linear.tangential_stiffness(kt, ka, kn)


@nb.njit(cache=True, inline="always")
def node_stiffness(law, kn, kt, w):
    if law == LAW_NODE:
        return node.node_stiffness(kn, kt, w)
    return volumetric.node_stiffness(kn, kt, w)


@nb.njit(cache=True, inline="always")
def energy(law, fn, delta, dim):
    if law == LAW_VOLUMETRIC:
        return volumetric.energy(fn, delta, dim)
    if law == LAW_HERTZ:
        return hertz.energy(fn, delta, dim)
    return linear.energy(fn, delta, dim)


@dataclass(frozen=True)
class ContactLaw:
    """Contact parameters (defaults in consistent units chosen by the scene).

    law:          "linear" | "volumetric" | "node" | "hertz" (see the module docstring).
    kn, kt:       normal and tangential stiffness (linear: force/length; volumetric: force/length^2
                  in 2D per unit thickness, force/length^3 in 3D; node: force/length per node;
                  hertz: the grain material's E / (1 - nu^2) and G / (2 - nu), force/length^2).
    mu:           Coulomb friction coefficient (>= 0).
    restitution:  normal restitution coefficient in (0, 1] of a collision of two grains; 1 = no
                  viscous damping, below e^-2 ~ 0.135 over-damped. The dashpot of a contact is
                  2 zeta sqrt(m_eff K), K its normal stiffness, zeta = damping_ratio_for(dim);
                  a level-set contact shares its pair's dashpot among its nodes
                  (laws.common.pair_dashpot).
    """

    law: str = "linear"
    kn: float = 1.0e5
    kt: float = 1.0e5
    mu: float = 0.5
    restitution: float = 1.0

    def __post_init__(self):
        if self.law not in LAWS:
            raise ValueError(f"contact.law: {self.law!r}; allowed: {sorted(LAWS)}")
        for name in ("kn", "kt"):
            v = getattr(self, name)
            if not (np.isfinite(v) and v > 0):
                raise ValueError(f"contact.{name}: {v!r}; allowed: a finite value > 0")
        if not (np.isfinite(self.mu) and self.mu >= 0):
            raise ValueError(f"contact.mu: {self.mu!r}; allowed: a finite value >= 0")
        if not (0.0 < self.restitution <= 1.0):
            raise ValueError(f"contact.restitution: {self.restitution!r}; allowed: 0 < e <= 1")

    @property
    def code(self) -> int:
        return LAWS[self.law]

    def damping_ratio_for(self, dim: int, levelset: bool = False) -> float:
        """Damping ratio zeta of the normal dashpot that gives the restitution coefficient in a
        normal collision of two grains of this law (``dim``; ``levelset``: level-set grains),
        from the exponent p of the law's F ~ delta^p (rve.engine.laws.damping): exact at every
        speed for the linear law, and at small overlaps for the volumetric law (a collision at
        larger overlap departs from the power law). Every 0 < e <= 1 has one: below e^-2 the
        contact is over-damped."""
        return damping.damping_ratio(self.restitution, TABLE[self.law].exponent(dim, levelset))

    @functools.cached_property
    def damping_ratio(self) -> float:
        """The linear spring's damping ratio of the restitution (Schwager & Poschel 2007; see
        :mod:`rve.engine.laws.damping`). The engine uses :meth:`damping_ratio_for`, which is this
        for the linear law and differs for the others."""
        return damping.damping_ratio(self.restitution, 1.0)
