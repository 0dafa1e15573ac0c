"""What the volumetric law converges to (issue 12, F): k_n times the boundary integral of the
penetration depth, both ways, halved (tests/naive.py computes it on the exact ellipses)."""

import numpy as np
import pytest

from rve import shapes
from rve.engine import ContactLaw, Simulation, State
from rve.template import GrainTemplate, pack_templates

import naive

KN = 1e6


def levelset_force(frac, cells, xj, ti, tj):
    """Force on j of two level-set ellipses (0.5 x 0.3) at rest, i at the origin."""
    law = ContactLaw("volumetric", kn=KN, kt=KN, mu=0.5)
    tpl = GrainTemplate.from_levelset(
        shapes.ellipse(0.5, 0.3, cells_across=cells), max_node_spacing_fraction=frac
    )
    st = State.create([[0.0, 0.0], xj], law=law, orient=[[ti], [tj]])
    st.dof_free[:] = False
    sim = Simulation(pack_templates([tpl]), st, law, dt=1e-9)
    c = sim.contacts()
    assert c.n == 1
    return c.force[0]


@pytest.mark.parametrize("xj,ti,tj", [([0.97, 0.0], 0.0, 0.0), ([0.8, 0.25], 0.3, 1.2)])
def test_volumetric_force_is_the_depth_integral(xj, ti, tj):
    """At node spacing 0.01 d and 240 grid cells the node sum is k_n x the depth integral within
    0.1 % (it converges to it: 0.02 d and 120 cells are within 0.5 %)."""
    ref = KN * naive.ellipse_pair_depth_integral(0.5, 0.3, [0.0, 0.0], ti, xj, tj)
    for frac, cells, tol in [(0.02, 120, 5e-3), (0.01, 240, 1e-3)]:
        f = levelset_force(frac, cells, xj, ti, tj)
        assert np.linalg.norm(f - ref) < tol * np.linalg.norm(ref), frac


def test_the_depth_integral_is_not_the_overlap_area():
    """The depth integral weights each boundary point's depth by its own normal; it equals
    k_n x the overlap area only for thin lenses. For the ellipses at 0.97 (3 % overlap along the
    major axis) it is 2.1 % below k_n x area (area by a fine grid count)."""
    ref = KN * np.linalg.norm(naive.ellipse_pair_depth_integral(0.5, 0.3, [0.0, 0.0], 0.0, [0.97, 0.0], 0.0))
    x, y = np.meshgrid(np.linspace(0.47, 0.5, 1500), np.linspace(-0.3, 0.3, 3000))
    h = (0.03 / 1499) * (0.6 / 2999)
    area = np.sum(((x / 0.5) ** 2 + (y / 0.3) ** 2 < 1) & (((x - 0.97) / 0.5) ** 2 + (y / 0.3) ** 2 < 1)) * h
    assert ref / (KN * area) == pytest.approx(0.979, abs=0.002)
