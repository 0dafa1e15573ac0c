"""The records the compiled kernels take: named tuples of arrays (and a few scalars).

A kernel reads what it needs from a handful of records instead of dozens of positional arrays;
numba types a named tuple by its class and field types, so one kernel serves 2D and 3D (the
fields have the same types in both; per-dimension fields that a dimension does not use are
empty arrays). The Simulation builds the records from its arrays before each compiled call
(:meth:`rve.engine.simulation.Simulation._records`); they hold references, not copies.

Bank      the template bank (geometry shared by all grains of a template)
Grains    per-grain state, derived mass properties, work arrays and the force/torque sums
Pairs     the Verlet list: grain i, grain j, integer image shift of j (int8, 3 per pair)
History   tangential-spring history of a pair / grain-wall list: count, sorted keys, forces
PairOut   per-pair outputs of a force evaluation (see Simulation.contacts)
WallSet   the walls as arrays (normals and velocities padded to 3 components)
WallOut   per-grain, per-wall outputs
Csr       grain -> pair incidence (offsets, pair index, side 0 = i / 1 = j)
CellRec   the cell matrix h, the velocity gradient L the next step applies, L_last, the one the
          last step applied (the affine part of a force evaluation's relative velocities), and
          work space for the step's affine map F = exp(L dt) and rotation R = exp(W dt)
Knobs     scalars of the force law and the integrator
BuildRef  the neighbour list's reference (positions, inverse cell, skin, cutoff)

A parallel kernel takes every field it uses into a local with a statement of its own
(``pos = g.pos``): with a tuple assignment (``pos, vel = g.pos, g.vel``) numba's parfor
lowering (0.68) loses the writes made through those locals inside ``prange``.
"""

from __future__ import annotations

from collections import namedtuple

Bank = namedtuple(
    "Bank",
    [
        "is_disc",
        "disc_radius",
        "radius",
        "phi_flat",
        "phi_offset",
        "phi_shape",
        "phi_origin",
        "phi_spacing",
        "node_flat",
        "node_weight",
        "node_offset",
        "node_count",
    ],
)

#: izz: 2D moment of inertia (n,) (3D: empty); inertia_inv: 3D world-independent body-frame inverse
#: inertia (n, 3, 3) (2D: empty); rot: rotation matrices (n, dim, dim), also the 3D integrator's
#: scratch; force, torque: per-grain sums written by the force evaluation
Grains = namedtuple(
    "Grains",
    [
        "pos",
        "vel",
        "orient",
        "omega",
        "angmom",
        "rot",
        "template",
        "scale",
        "mass",
        "izz",
        "inertia_inv",
        "kn",
        "kt",
        "mu",
        "dof_free",
        "radius",
        "force",
        "torque",
    ],
)

Pairs = namedtuple("Pairs", ["i", "j", "shift"])

History = namedtuple("History", ["n", "key", "ft"])

PairOut = namedtuple("PairOut", ["f", "ti", "tj", "cp", "nrm", "kn", "kt", "nc", "nsl", "en", "dmax", "nchk"])

WallSet = namedtuple("WallSet", ["point", "normal", "velocity", "kn", "kt", "mu"])

WallOut = namedtuple("WallOut", ["f", "t", "kn", "nc", "nsl", "en"])

Csr = namedtuple("Csr", ["offsets", "pair", "side"])

CellRec = namedtuple("CellRec", ["h", "L", "L_last", "F", "R"])

#: law: the law's code (rve.engine.laws); zeta: normal damping ratio; dt: time step; alpha: local
#: damping; cglob: global damping [1/s]; gravity (3,); n_iter: 3D rotation fixed-point iterations
Knobs = namedtuple("Knobs", ["law", "zeta", "dt", "alpha", "cglob", "gravity", "n_iter"])

BuildRef = namedtuple("BuildRef", ["pos", "hinv", "skin", "cutoff", "max_overlap"])
