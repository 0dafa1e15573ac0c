"""Grain-pair contact: the narrow phase (thesis Eq. B.6-B.22), one kernel per dimension
(:mod:`rve.engine.pairs2d`, :mod:`rve.engine.pairs3d`; this module gathers them and their serial
twins).

Two paths share one interface and one set of per-pair outputs:

* level-set grains: node-to-surface in both directions (nodes of i against phi_j, nodes of j
  against phi_i), penetration d = phi_j(m_a^i) (B.6), normal from grad phi (B.7), normal force
  (B.8-B.9), Coulomb shear force with per-node history rotated into the current tangent plane
  (B.12-B.15), moments (B.10-B.11, B.17-B.18), totals (B.19-B.22);
* discs/spheres: one analytic contact per pair with the same force law.

The force law itself (normal force per law, tangential spring, Coulomb cap, dashpot, energy) is
:mod:`rve.engine.laws`; these kernels do the geometry and the bookkeeping.

Sign conventions: the pair normal ``n`` points from grain i to grain j; ``force`` is the total
contact force on j (on i it is ``-force``); the branch vector is ``x_j + h S - x_i``.
One pair per loop iteration (race-free); each pair reads the old history and writes the new one.
"""

from __future__ import annotations

from .._jit import serial_twin
from .pairs2d import pairs_2d
from .pairs3d import pairs_3d

pairs_2d_serial = serial_twin(pairs_2d, "pairs_2d_serial")
pairs_3d_serial = serial_twin(pairs_3d, "pairs_3d_serial")
