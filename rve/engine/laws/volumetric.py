"""The volumetric law: a normal stiffness per unit boundary length (2D) or area (3D).

Level-set grains: node a of a contact carries k_n w_a / 2 (w_a the boundary measure it
represents; 1/2 because both directions, nodes of i in j and nodes of j in i, are summed), so
the contact force converges under refinement to k_n times the boundary integral of the
penetration depth (each boundary point's depth along the penetrated surface's normal), taken
both ways and halved (docs/theory.md, "Force laws"); the tangential stiffness is shared the same
way. Discs/spheres use the exact lens area/volume k_n A(delta), which that integral equals for
thin lenses (not in general: 2.1 % less for two ellipses at 3 % overlap). Feldfogel, Karapiperis,
Andrade & Kammer (IJNME
2023) show that the per-node law of the thesis diverges under refinement.

k_n, k_t in force/length^2 (2D, per unit thickness) or force/length^3 (3D).
"""

from __future__ import annotations

import numba as nb
import numpy as np

CODE = 1
NAME = "volumetric"
LEVELSET = True


def exponent(dim, levelset):
    """p of F ~ delta^p at small overlap: a lens's area grows as delta^(3/2) (2D), its volume as
    delta^2 (3D), for discs/spheres and the level-set node sums that converge to them."""
    return 1.5 if dim == 2 else 2.0


@nb.njit(cache=True, inline="always")
def lens_area(r1, r2, d):
    """Area of the intersection of two discs with radii r1, r2 at centre distance d."""
    if d >= r1 + r2:
        return 0.0
    if d <= abs(r1 - r2):
        rm = min(r1, r2)
        return np.pi * rm * rm
    d1 = (d * d - r2 * r2 + r1 * r1) / (2.0 * d)
    d2 = d - d1
    a1 = r1 * r1 * np.arccos(min(1.0, max(-1.0, d1 / r1))) - d1 * np.sqrt(max(0.0, r1 * r1 - d1 * d1))
    a2 = r2 * r2 * np.arccos(min(1.0, max(-1.0, d2 / r2))) - d2 * np.sqrt(max(0.0, r2 * r2 - d2 * d2))
    return a1 + a2


@nb.njit(cache=True, inline="always")
def lens_volume(r1, r2, d):
    """Volume of the intersection of two spheres."""
    if d >= r1 + r2:
        return 0.0
    if d <= abs(r1 - r2):
        rm = min(r1, r2)
        return 4.0 / 3.0 * np.pi * rm**3
    s = r1 + r2 - d
    return (
        np.pi
        * s
        * s
        * (d * d + 2.0 * d * r2 - 3.0 * r2 * r2 + 2.0 * d * r1 + 6.0 * r1 * r2 - 3.0 * r1 * r1)
        / (12.0 * d)
    )


@nb.njit(cache=True, inline="always")
def segment_area(r, delta):
    """Area of a disc of radius r beyond a plane at depth delta (circular segment)."""
    if delta <= 0.0:
        return 0.0
    if delta >= 2.0 * r:
        return np.pi * r * r
    c = (r - delta) / r
    return r * r * np.arccos(c) - (r - delta) * np.sqrt(max(0.0, 2.0 * r * delta - delta * delta))


@nb.njit(cache=True, inline="always")
def cap_volume(r, delta):
    """Volume of a sphere of radius r beyond a plane at depth delta (spherical cap)."""
    if delta <= 0.0:
        return 0.0
    if delta >= 2.0 * r:
        return 4.0 / 3.0 * np.pi * r**3
    return np.pi * delta * delta * (3.0 * r - delta) / 3.0


@nb.njit(cache=True, inline="always")
def pair_normal(kn, r1, r2, dist, dim):
    """(k_n x lens area | volume, its derivative: k_n x chord length | lens cross-section)."""
    if dim == 2:
        f = kn * lens_area(r1, r2, dist)
        d1 = (dist * dist - r2 * r2 + r1 * r1) / (2.0 * dist)
        k = kn * 2.0 * np.sqrt(max(0.0, r1 * r1 - d1 * d1))
    else:
        f = kn * lens_volume(r1, r2, dist)
        d1 = (dist * dist - r2 * r2 + r1 * r1) / (2.0 * dist)
        k = kn * np.pi * max(0.0, r1 * r1 - d1 * d1)
    return f, k


@nb.njit(cache=True, inline="always")
def wall_normal(kn, r, delta, dim):
    """(k_n x segment area | cap volume, its derivative)."""
    if dim == 2:
        return kn * segment_area(r, delta), kn * 2.0 * np.sqrt(max(0.0, 2.0 * r * delta - delta * delta))
    return kn * cap_volume(r, delta), kn * np.pi * max(0.0, 2.0 * r * delta - delta * delta)


@nb.njit(cache=True, inline="always")
def tangential_stiffness(kt, ka, kn):
    """Discs/spheres: k_t scaled as the normal stiffness, k_t (dF/d delta) / k_n."""
    return kt * ka / kn


@nb.njit(cache=True, inline="always")
def node_stiffness(kn, kt, w):
    """(normal, tangential) stiffness of a level-set node representing boundary measure w."""
    return kn * w, kt * w


@nb.njit(cache=True, inline="always")
def energy(fn, delta, dim):
    """F ~ delta^(3/2) (2D) or delta^2 (3D) at small overlap: 2/5 F delta or 1/3 F delta."""
    return fn * delta * (0.4 if dim == 2 else 1.0 / 3.0)
