"""Small RVE samples built by hand that several test folders use (importable from every test
folder: tests/conftest.py puts tests/ on the path)."""

import numpy as np

from rve.boundaries import PeriodicCell
from rve.cell import Cell, CellKnobs
from rve.contact import ContactLaw
from rve.engine import Simulation, State, disc_bank


def hex_cell(nx=6, ny=4, r=0.5, squeeze=1e-4, kn=1e5, kt=5e4, mu=10.0):
    """A periodic hexagonal packing of equal discs, compressed isotropically by `squeeze`."""
    a = 2 * r * (1 - squeeze)
    pos = []
    for j in range(ny):
        for i in range(nx):
            pos.append([a * (i + 0.5 * (j % 2)), a * np.sqrt(3) / 2 * j])
    pos = np.array(pos) + [0.1 * a, 0.1 * a]
    h = np.diag([nx * a, ny * a * np.sqrt(3) / 2])
    law = ContactLaw("linear", kn=kn, kt=kt, mu=mu)
    st = State.create(pos, law=law)
    sim = Simulation(disc_bank([r]), st, law, cell=PeriodicCell(h), dt_safety=0.1, local_damping=0.5)
    return Cell(
        sim, CellKnobs(steps_per_increment=100, relax=True, unbalanced_tol=1e-6, max_relax_steps=2000)
    )
