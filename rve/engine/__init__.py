"""The LS-DEM engine (thesis Appendix B): state, contact laws, kernels, integration, Simulation.

records.py      the named tuples of arrays the compiled kernels take
state.py        State (per-grain arrays), PeriodicCell, ContactSet, disc_bank, OverlapError
laws/           one module per contact law, the table, and the shared contact unit (common.py)
pairs.py        grain-pair kernels (2D, 3D; disc and level-set branches: pairs2d.py, pairs3d.py)
lean.py         the lean disc/sphere pair kernels and their fused chunk of steps
servo.py        the cell's stress servo inside the compiled loop (lean path)
walls.py        Wall and the grain-wall kernel
integrate.py    leapfrog (2D, 3D quaternions), critical and stable time steps
neighbors.py    cell lists and the Verlet list
rebuild.py      history and outputs carried from the old Verlet list to the new one
step.py         one step as compiled functions (forces, advance) and the fused chunk
simulation.py   Simulation: the wiring (set-up, forces, stepping); its mixins sim_buffers.py
                (neighbour list, buffers, records), sim_observe.py (energies, contacts, sums),
                sim_snapshot.py (snapshots, files)
files.py        save/load of a whole simulation
"""

from .files import FORMAT_VERSION, atomic_savez
from .integrate import critical_timestep, matrix_to_quat, max_dt_safety, quat_to_matrix, stable_timestep
from .laws import LAWS, ContactLaw
from .simulation import Simulation
from .state import ContactSet, OverlapError, PeriodicCell, State, disc_bank
from .walls import Wall

__all__ = [
    "FORMAT_VERSION",
    "LAWS",
    "ContactLaw",
    "ContactSet",
    "OverlapError",
    "PeriodicCell",
    "Simulation",
    "State",
    "Wall",
    "atomic_savez",
    "critical_timestep",
    "disc_bank",
    "matrix_to_quat",
    "max_dt_safety",
    "quat_to_matrix",
    "stable_timestep",
]
