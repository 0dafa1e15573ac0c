"""Closed-connected boundaries (rve.diagnostics.ccb): the outer face of a contact graph and Eq. 2.8."""

import numpy as np
import pytest

from rve import diagnostics as D
from rve.contact import ContactLaw
from rve.diagnostics import ccb
from rve.engine import disc_bank
from rve.packing import PackingSpec, SizeDistribution, consolidate, generate


def test_outer_face_walks_the_boundary_once_and_skips_rattlers():
    P = np.array([[x, y] for y in range(3) for x in range(3)], float)
    E = []
    for y in range(3):
        for x in range(3):
            k = 3 * y + x
            if x < 2:
                E.append((k, k + 1))
            if y < 2:
                E.append((k, k + 3))
    E += [(0, 4), (5, 9)]  # a diagonal and a dangling grain
    P = np.vstack([P, [3.0, 1.0], [10.0, 10.0], [11.0, 10.0]])
    E += [(10, 11)]  # a separate pair: not in the largest component
    E = np.array(E)
    br = P[E[:, 1]] - P[E[:, 0]]
    loop = ccb.build(P, E[:, 0], E[:, 1], br)
    assert loop.n_component == 10
    assert loop.area == pytest.approx(4.0)
    assert list(loop.grains) == [0, 1, 2, 5, 9, 5, 8, 7, 6, 3]  # counterclockwise, bridge walked twice
    # Eq. 2.8 of an affine displacement: the bridge cancels, the answer is the mean gradient
    G = np.array([[1e-3, 4e-4], [-2e-4, -5e-4]])
    eps, grad, _ = ccb.strain_increment(loop.points, loop.points @ (np.eye(2) + G).T)
    # measured on the mid polygon: grad = G (I + G/2)^-1
    assert np.allclose(grad, G @ np.linalg.inv(np.eye(2) + 0.5 * G), rtol=1e-10, atol=1e-15)


def test_ccb_of_a_sheared_box_tracks_the_wall_strain():
    """A real DEM run in a wall-bounded box: the boundary loop sees roughly the applied rate."""
    law = ContactLaw("linear", kn=1e5, kt=1e5, mu=0.5, restitution=0.5)
    spec = PackingSpec(
        n=60, sizes=SizeDistribution("uniform", low=0.8, high=1.2), seed=7, initial_solid_fraction=0.5
    )
    cell = generate(disc_bank([0.5]), spec, law, mode="box", local_damping=0.3)
    consolidate(cell, 100.0, compaction_mu=0.1)
    tr = D.DiagnosticsTracker(["ccb_strain_rate"], 2)
    tr.evaluate(cell)
    cell.deform(np.array([0.0, -5e-3, 0.0]), stress_target=np.array([-100.0, np.nan, np.nan]), steps=1500)
    v = tr.evaluate(cell)
    assert v["applied_rate_yy"] < 0
    assert v["ccb_rate_yy"] == pytest.approx(v["applied_rate_yy"], rel=0.25)
