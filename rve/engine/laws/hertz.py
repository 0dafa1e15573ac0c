"""Hertz-Mindlin: the elastic contact of spheres (discs: as spheres of their radius).

Normal force (Hertz; Johnson, Contact Mechanics, 1985, Sec. 4.2): F = 4/3 E* sqrt(R*) delta^(3/2),
R* = r1 r2 / (r1 + r2) (a wall: R* = r), contact radius a = sqrt(R* delta), normal stiffness
dF/d delta = 2 E* a. Tangential stiffness (Mindlin's no-slip contact, the "no-slip" Hertz-Mindlin
model of DEM codes; Johnson Sec. 7.2): k_t = 8 G* a, with the shear force accumulated
incrementally and capped by Coulomb as every law here. The dashpot 2 zeta sqrt(m_eff dF/d delta)
grows as delta^(1/4), the form of Tsuji, Tanaka & Ishida (Powder Technology 71, 1992, 239): its
restitution does not depend on the impact speed (rve.engine.laws.damping, p = 3/2).

Material constants per grain: k_n = E / (1 - nu^2) (Pa), k_t = G / (2 - nu); a pair's
E* = (1/k_n,i + 1/k_n,j)^-1 and G* = (1/k_t,i + 1/k_t,j)^-1 (Johnson's combinations): the
kernels' harmonic mean of the two grains is 2 E*. In 2D a disc contacts as the sphere of its
radius (a cylinders' line contact has no closed force-displacement law), forces per grain.
"""

from __future__ import annotations

import numba as nb
import numpy as np

CODE = 3
NAME = "hertz"
LEVELSET = False


def exponent(dim, levelset):
    """F ~ delta^(3/2)."""
    return 1.5


@nb.njit(cache=True, inline="always")
def _normal(kn, rstar, delta):
    estar = 0.5 * kn  # kn: the pair's harmonic mean 2 E*
    a = np.sqrt(rstar * delta)
    return 4.0 / 3.0 * estar * a * delta, 2.0 * estar * a


@nb.njit(cache=True, inline="always")
def pair_normal(kn, r1, r2, dist, dim):
    """(Hertz force, its derivative 2 E* a) of two spheres (discs) at centre distance dist."""
    return _normal(kn, r1 * r2 / (r1 + r2), r1 + r2 - dist)


@nb.njit(cache=True, inline="always")
def wall_normal(kn, r, delta, dim):
    """(Hertz force, its derivative) of a sphere (disc) of radius r on a flat wall (R* = r)."""
    return _normal(kn, r, delta)


@nb.njit(cache=True, inline="always")
def tangential_stiffness(kt, ka, kn):
    """Mindlin's 8 G* a: with G* = kt / 2 and a = ka / (2 E*) = ka / kn."""
    return 4.0 * kt * ka / kn


@nb.njit(cache=True, inline="always")
def energy(fn, delta, dim):
    """The integral of F: 2/5 F delta."""
    return 0.4 * fn * delta
