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

pair_normal = linear.pair_normal
wall_normal = linear.wall_normal
tangential_stiffness = linear.tangential_stiffness
energy = linear.energy


@nb.njit(cache=True, inline="always")
def node_stiffness(kn, kt, w):
    return kn, kt
