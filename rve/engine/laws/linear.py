"""The linear spring: F_n = k_n delta per contact, tangential stiffness k_t (discs/spheres only).

k_n, k_t in force/length. The classic DEM contact (Cundall & Strack 1979); with the normal
dashpot of :mod:`rve.engine.laws.common` its restitution is Schwager & Poschel's (2007).
"""

from __future__ import annotations

import numba as nb

CODE = 0
NAME = "linear"
#: level-set grains may use this law
LEVELSET = False


def exponent(dim, levelset):
    """p of F ~ delta^p, for the dashpot's restitution (rve.engine.laws.damping)."""
    return 1.0


@nb.njit(cache=True, inline="always")
def pair_normal(kn, r1, r2, dist, dim):
    """(normal force, dF/d delta) of two discs/spheres of radii r1, r2 at centre distance dist."""
    delta = r1 + r2 - dist
    return kn * delta, kn


@nb.njit(cache=True, inline="always")
def wall_normal(kn, r, delta, dim):
    """(normal force, dF/d delta) of a disc/sphere of radius r sunk delta into a wall."""
    return kn * delta, kn


@nb.njit(cache=True, inline="always")
def tangential_stiffness(kt, ka, kn):
    return kt


@nb.njit(cache=True, inline="always")
def energy(fn, delta, dim):
    """Elastic energy of the normal spring: F delta / 2."""
    return 0.5 * fn * delta
