"""The volumetric law at a corner: why angular 3D grains sink deep (docs/tradeoffs.md, safe envelope).

Under the volumetric law the normal force is k_n times the overlap volume (rve/contact.py). A cube
corner pressed along its body diagonal a depth delta into a flat face cuts off a tetrahedron with
legs delta sqrt(3): volume (sqrt(3) / 2) delta^3, so F grows as delta^3 and the depth that carries
a force F is (2 F / (sqrt(3) k_n))^(1/3). A face pressed into a face overlaps A delta. These tests
check both against the level-set node sums.
"""

import numpy as np
import pytest

from rve import shapes
from rve.contact import ContactLaw
from rve.engine import Simulation, State
from rve.template import GrainTemplate, pack_templates

KN = 1e6
SIDE = 0.5


def _box(hx, hy, hz):
    return np.array([[sx * hx, sy * hy, sz * hz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)])


def _diagonal_rotation():
    """The rotation that takes the body diagonal (1, 1, 1) / sqrt(3) to +x (Rodrigues)."""
    a = np.ones(3) / np.sqrt(3.0)
    b = np.array([1.0, 0.0, 0.0])
    v, c = np.cross(a, b), float(a @ b)
    vx = np.array([[0, -v[2], v[1]], [v[2], 0, -v[0]], [-v[1], v[0], 0]])
    return np.eye(3) + vx + vx @ vx / (1.0 + c)


@pytest.fixture(scope="module")
def bank():
    cube = _box(SIDE / 2, SIDE / 2, SIDE / 2)
    corner_first = cube @ _diagonal_rotation().T  # a corner at x = sqrt(3) SIDE / 2
    slab = _box(0.25, 0.6, 0.6)  # its face at x = -0.25 from its centre
    tpl = [
        GrainTemplate.from_levelset(
            shapes.rounded_polyhedron(v, corner_radius=0.005, cells_across=48), max_node_spacing_fraction=0.02
        )
        for v in (corner_first, cube, slab)
    ]
    return pack_templates(tpl)


def _normal_force(bank, shape, delta):
    """Grain `shape` (0: corner first, 1: face first) at the origin, the slab's face delta into it."""
    law = ContactLaw("volumetric", kn=KN, kt=KN, mu=0.5)
    # the tip (sqrt(3) SIDE / 2) or face (SIDE / 2) and the slab's face, each 5e-3 further out
    # for the rounding of the corners and edges; measured on the templates' surface nodes
    reach = bank.templates[shape].nodes[:, 0].max()
    face = -bank.templates[2].nodes[:, 0].min()
    st = State.create([[0.0, 0.0, 0.0], [reach - delta + face, 0.0, 0.0]], law=law, template=[shape, 2])
    st.dof_free[:] = False
    sim = Simulation(bank, st, law, dt=1e-9, max_overlap=0.9)  # the corner goes deep on purpose
    c = sim.contacts()
    assert c.n == 1
    return float(np.linalg.norm(c.force[0])), float(np.max(sim._pout["dmax"]))


@pytest.mark.parametrize("delta", [0.06, 0.12])
def test_corner_force_is_kn_times_the_cut_off_tetrahedron(bank, delta):
    f, depth = _normal_force(bank, 0, delta)
    # the rounded tip (corner radius 5e-3) adds a little volume: 13 % at 0.06, 8 % at 0.12
    assert f == pytest.approx(KN * np.sqrt(3.0) / 2 * delta**3, rel=0.2)
    assert depth == pytest.approx(delta, rel=0.05)  # the deepest node is the corner's depth


def test_corner_depth_grows_as_the_cube_root_of_the_force(bank):
    """Doubling the depth multiplies the corner's force by about 8, the face's by 2: at the force a
    face-to-face contact carries at depth delta, a corner sinks much deeper."""
    fc1, _ = _normal_force(bank, 0, 0.05)
    fc2, _ = _normal_force(bank, 0, 0.10)
    ff1, _ = _normal_force(bank, 1, 0.005)
    ff2, _ = _normal_force(bank, 1, 0.010)
    assert fc2 / fc1 == pytest.approx(8.0, rel=0.12)
    assert ff2 / ff1 == pytest.approx(2.0, rel=0.05)
    assert ff1 == pytest.approx(KN * SIDE**2 * 0.005, rel=0.05)
    # the face's force at 0.5 % of its size needs a corner depth of (2 F / (sqrt 3 k_n))^(1/3)
    d_corner = (2 * ff1 / (np.sqrt(3.0) * KN)) ** (1 / 3)
    assert d_corner > 10 * 0.005
