"""The normal dashpot of level-set contacts: the pair's, shared among its nodes (issue 12, A).

A level-set contact of N nodes used to give each node its own dashpot 2 zeta sqrt(m k_a): about
sqrt(N) times the pair's, so that restitution depended on the node spacing (0.5 became 0.11 at
0.005 d) and a level-set lattice at the default time step went unstable. The reference here is
the analytic disc/sphere pair (and disc on a wall) under the same volumetric law.
"""

import numpy as np
import pytest

from rve import shapes
from rve.engine import ContactLaw, PeriodicCell, Simulation, State, Wall, disc_bank
from rve.template import GrainTemplate, pack_templates

LAW = ContactLaw("volumetric", kn=1e6, kt=1e6, mu=0.0, restitution=0.5)


def ls_bank(dim, node_fraction, cells):
    shape = shapes.disc(0.5, cells_across=cells) if dim == 2 else shapes.sphere(0.5, cells_across=cells)
    return pack_templates([GrainTemplate.from_levelset(shape, max_node_spacing_fraction=node_fraction)])


def normal_force(bank, dim, delta, v, wall=False):
    """Normal force of a pair (or a grain on a wall) at overlap delta, approaching at 2v (v)."""
    p = np.zeros((1 if wall else 2, dim))
    if wall:
        p[0, 0] = 0.5 - delta
    else:
        p[1, 0] = 1.0 - delta
    st = State.create(p, law=LAW)
    st.vel[0, 0] = -v if wall else v
    if not wall:
        st.vel[1, 0] = -v
    st.dof_free[:] = False
    walls = [Wall(np.zeros(dim), np.eye(dim)[0])] if wall else []
    sim = Simulation(bank, st, LAW, walls=walls, dt=1e-9)
    sim.compute_forces()
    return sim._wout["f"][0, 0, 0] if wall else -sim.force[0, 0]


def collide(bank, dim, wall=False, v=0.5):
    """Measured restitution of a head-on collision (or a bounce on a wall) at a small time step."""
    p = np.zeros((1 if wall else 2, dim))
    p[0, 0] = 0.505 if wall else 0.0
    if not wall:
        p[1, 0] = 1.01
    st = State.create(p, law=LAW)
    st.vel[0, 0] = -v if wall else v
    if not wall:
        st.vel[1, 0] = -v
    walls = [Wall(np.zeros(dim), np.eye(dim)[0])] if wall else []
    sim = Simulation(bank, st, LAW, walls=walls, dt_safety=0.02)
    gap = (lambda: st.pos[0, 0] - 0.5) if wall else (lambda: st.pos[1, 0] - st.pos[0, 0] - 1.0)
    touched = False
    for _ in range(20000):
        sim.step(5)
        touched |= gap() < 0
        if touched and gap() > 0.005:
            break
    assert touched
    return st.vel[0, 0] / v if wall else (st.vel[1, 0] - st.vel[0, 0]) / (2 * v)


@pytest.mark.parametrize("wall", [False, True])
def test_levelset_damping_force_is_the_pairs_at_every_node_spacing(wall):
    """2D, overlap 0.02 = 4 % of the radius (on a wall 0.01, 2 %): the viscous part of the normal force
    of level-set discs equals the analytic disc pair's within 2 % at node spacings 0.04, 0.01 and
    0.005 d (8 to 80 contacting nodes; it was 3.1 to 8.8 x). The remaining ~1.3 % of the pair is
    the spread of the nodes' normals over the lens (mean cos^2 of their angle to the centre line)."""
    delta = 0.01 if wall else 0.02
    an = disc_bank([0.5], 2)
    ref = normal_force(an, 2, delta, 0.1, wall) - normal_force(an, 2, delta, 0.0, wall)
    assert ref > 0
    for frac, cells in [(0.04, 60), (0.01, 160), (0.005, 240)]:
        b = ls_bank(2, frac, cells)
        damp = normal_force(b, 2, delta, 0.1, wall) - normal_force(b, 2, delta, 0.0, wall)
        assert damp == pytest.approx(ref, rel=0.02), frac


def test_levelset_sphere_damping_force():
    """3D, overlap 0.01 = 2 % of the radius: within 2 % at 0.02 d (114 nodes; the per-node dashpot
    gave 8.9 x at 90 nodes)."""
    an, b = disc_bank([0.5], 3), ls_bank(3, 0.02, 60)
    ref = normal_force(an, 3, 0.01, 0.1) - normal_force(an, 3, 0.01, 0.0)
    damp = normal_force(b, 3, 0.01, 0.1) - normal_force(b, 3, 0.01, 0.0)
    assert damp == pytest.approx(ref, rel=0.02)


@pytest.mark.parametrize("dim,wall", [(2, False), (2, True), (3, False)])
def test_levelset_restitution_is_the_pairs(dim, wall):
    """A head-on collision (and a bounce on a wall) of level-set discs/spheres at nominal
    restitution 0.5 rebounds as the analytic pair under the same law, within 3 %, at the coarse
    0.04 d and the fine 0.005 d (2D) spacing (it was 0.32 and 0.11)."""
    ref = collide(disc_bank([0.5], dim), dim, wall)
    spacings = [(0.04, 60), (0.005, 240)] if dim == 2 else [(0.04, 40)]
    for frac, cells in spacings:
        e = collide(ls_bank(dim, frac, cells), dim, wall)
        assert e == pytest.approx(ref, rel=0.03), frac


def test_levelset_lattice_is_stable_at_the_default_time_step():
    """A hexagonal lattice of level-set discs (0.01 d nodes) at the overlap the time step is set
    for (overlap_ref, 5 % of the radius), restitution 0.3, no other damping, at the default
    dt = 0.2 dt_crit (inside dt_stable): a velocity perturbation decays. With the per-node
    dashpot (zeta x ~6 here) the same run blew up: dt_stable assumes the nominal damping ratio,
    which now is the pair's."""
    nx, ny, a = 6, 4, 0.975
    pos = np.array([[a * (i + 0.5 * (j % 2)), a * np.sqrt(3) / 2 * j] for j in range(ny) for i in range(nx)])
    law = ContactLaw("volumetric", kn=1e6, kt=1e6, mu=0.5, restitution=0.3)
    st = State.create(pos + 0.1, law=law)
    rng = np.random.default_rng(0)
    st.vel[:] = rng.normal(scale=0.02, size=st.vel.shape)
    sim = Simulation(
        ls_bank(2, 0.01, 160), st, law, cell=PeriodicCell(np.diag([nx * a, ny * a * np.sqrt(3) / 2]))
    )
    assert sim.dt == pytest.approx(0.2 * sim.dt_critical)
    e0 = sim.kinetic_energy()
    worst = 0.0
    for _ in range(30):
        sim.step(100)
        worst = max(worst, sim.kinetic_energy())
    assert worst < 2 * e0  # no growth
    assert sim.kinetic_energy() < 0.5 * e0  # and the dashpot damps the perturbation
