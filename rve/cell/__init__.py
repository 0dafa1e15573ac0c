"""The representative volume element: a periodic (or wall-bounded) cell driven by strain.

``Cell.deform(strain_increment)`` applies a macroscopic small-strain increment (Voigt, engineering
shear; see :mod:`rve.homogenize`) through the cell's velocity gradient over a number of DEM steps,
optionally relaxes to equilibrium, and returns a :class:`Response` with the homogenized stress
(Eq. 2.1), a tangent and the quasi-static indicators. Components may instead be stress-controlled
(mixed control): a servo on the cell's velocity gradient drives them to a target.

Modules: :mod:`~rve.cell.knobs` (CellKnobs, Response), :mod:`~rve.cell.servo` (mixed control),
:mod:`~rve.cell.handover` (state, trial / commit / rollback: the FE² contract),
:mod:`~rve.cell.cell` (the cell: geometry, stress, increments, relaxation, response).
"""

from ..engine import PeriodicCell
from ..homogenize import VOIGT
from .cell import Cell, box_walls
from .handover import FE2HandOver
from .knobs import SERVO_MODEL_EVERY, SERVO_TIME_FRACTION, TANGENTS, CellKnobs, Response
from .servo import ServoControl

__all__ = ["Cell", "CellKnobs", "Response", "box_walls", "VOIGT", "PeriodicCell"]
