"""The thesis' per-node law (B.8): every contacting level-set node is a spring k_n (and k_t).

Kept for comparison: its total stiffness grows with the number of nodes in contact, so it does
not converge under refinement (Feldfogel et al., IJNME 2023). Discs/spheres under this law
contact as under the linear law (one node). k_n, k_t in force/length per node.
"""

from __future__ import annotations

import numba as nb

from . import linear

CODE = 2
NAME = "node"
LEVELSET = True


def exponent(dim, levelset):
    """Discs/spheres: the linear spring's 1. Level-set grains: the number of nodes in a contact
    grows as its chord (2D) or area (3D), so F ~ delta^(3/2) or delta^2, as the volumetric law."""
    return (1.5 if dim == 2 else 2.0) if levelset else 1.0


pair_normal = linear.pair_normal
wall_normal = linear.wall_normal
tangential_stiffness = linear.tangential_stiffness
energy = linear.energy


@nb.njit(cache=True, inline="always")
def node_stiffness(kn, kt, w):
    return kn, kt
