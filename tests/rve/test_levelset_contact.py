"""Level-set contact (node-to-surface, thesis B.6-B.22) against analytic answers."""

import numpy as np
import pytest

from rve import shapes
from rve.boundaries import Wall
from rve.contact import ContactLaw
from rve.engine import Simulation, State, disc_bank
from rve.template import GrainTemplate, pack_templates


def ls_disc_template(r, node_fraction=0.02, cells=60):
    return GrainTemplate.from_levelset(
        shapes.disc(r, cells_across=cells), max_node_spacing_fraction=node_fraction
    )


def pair_force(bank, dim, sep, law, offset_dir=None):
    p = np.zeros((2, dim))
    d = np.zeros(dim)
    d[0] = 1.0
    if offset_dir is not None:
        d = np.asarray(offset_dir, float) / np.linalg.norm(offset_dir)
    p[1] = sep * d
    st = State.create(p, law=law)
    st.dof_free[:] = False
    sim = Simulation(bank, st, law, dt=1e-9)
    c = sim.contacts()
    return c, sim


@pytest.mark.parametrize("delta", [0.01, 0.02])
def test_levelset_disc_matches_analytic_disc(delta):
    """Volumetric law: the LS node sum equals k_n x lens area of the analytic path within 1 %.

    At this accuracy the contact patch needs ~10 nodes and the grid must resolve the overlap:
    bilinear interpolation of a circle's distance errs by about g^2 / (8 r)."""
    law = ContactLaw("volumetric", kn=1e6, kt=1e6, mu=0.5)
    r = 0.5
    ls_bank = pack_templates([ls_disc_template(r, node_fraction=0.01, cells=120)])
    c_ls, _ = pair_force(ls_bank, 2, 2 * r - delta, law, offset_dir=[0.6, 0.8])
    c_an, _ = pair_force(disc_bank([r]), 2, 2 * r - delta, law, offset_dir=[0.6, 0.8])
    assert c_ls.n == 1 and c_an.n == 1
    f_ls, f_an = c_ls.force[0], c_an.force[0]
    assert np.linalg.norm(f_ls - f_an) < 0.01 * np.linalg.norm(f_an)
    # direction along the centre line
    assert np.allclose(f_an / np.linalg.norm(f_an), [0.6, 0.8], atol=1e-12)


def test_levelset_sphere_matches_analytic_sphere():
    law = ContactLaw("volumetric", kn=1e6, kt=1e6, mu=0.5)
    r = 0.5
    tpl = GrainTemplate.from_levelset(shapes.sphere(r, cells_across=40), max_node_spacing_fraction=0.03)
    c_ls, _ = pair_force(pack_templates([tpl]), 3, 2 * r - 0.02, law)
    c_an, _ = pair_force(disc_bank([r], dim=3), 3, 2 * r - 0.02, law)
    assert np.linalg.norm(c_ls.force[0] - c_an.force[0]) < 0.02 * np.linalg.norm(c_an.force[0])


def test_contact_force_converges_under_refinement():
    """Two fixed overlapping ellipses: the volumetric force converges as nodes and grid refine,
    while the thesis' per-node law grows with the node count."""
    law_v = ContactLaw("volumetric", kn=1e6, kt=1e6)
    law_n = ContactLaw("node", kn=1e3, kt=1e3)
    vol, node = [], []
    for frac, cells in [(0.08, 30), (0.04, 60), (0.02, 120)]:
        tpl = GrainTemplate.from_levelset(
            shapes.ellipse(0.5, 0.3, cells_across=cells), max_node_spacing_fraction=frac
        )
        bank = pack_templates([tpl])
        c, _ = pair_force(bank, 2, 0.97, law_v)
        vol.append(np.linalg.norm(c.force[0]))
        c, _ = pair_force(bank, 2, 0.97, law_n)
        node.append(np.linalg.norm(c.force[0]))
    vol, node = np.array(vol), np.array(node)
    # successive differences shrink: a converging sequence
    assert abs(vol[2] - vol[1]) < 0.5 * abs(vol[1] - vol[0]) + 1e-3 * vol[2]
    assert abs(vol[2] - vol[1]) < 0.02 * vol[2]
    # the per-node law roughly doubles with each halving of the node spacing
    assert node[2] / node[0] > 2.5


def test_levelset_objectivity_under_rigid_rotation():
    """Rotating a configuration of two ellipses rotates forces and leaves torques unchanged (2D)."""
    law = ContactLaw("volumetric", kn=1e6, kt=1e6, mu=0.5)
    tpl = GrainTemplate.from_levelset(
        shapes.ellipse(0.5, 0.3, cells_across=40), max_node_spacing_fraction=0.05
    )
    bank = pack_templates([tpl])

    def forces(t):
        Q = np.array([[np.cos(t), -np.sin(t)], [np.sin(t), np.cos(t)]])
        p = np.array([[0.0, 0.0], [0.75, 0.35]]) @ Q.T
        st = State.create(p + 5.0, law=law, orient=np.array([[0.3], [1.2]]) + t)
        st.vel[:] = np.array([[0.1, 0.0], [-0.2, 0.05]]) @ Q.T
        st.omega[:] = [[0.3], [-0.1]]
        sim = Simulation(bank, st, law, dt=1e-5)
        sim.compute_forces()
        return sim.force.copy(), sim.torque.copy(), Q

    f0, t0, _ = forces(0.0)
    f1, t1, Q = forces(1.1)
    assert np.linalg.norm(f0) > 0
    assert np.allclose(f1, f0 @ Q.T, rtol=1e-6, atol=1e-8 * np.abs(f0).max())
    assert np.allclose(t1, t0, rtol=1e-6, atol=1e-8 * np.abs(t0).max())
    # Newton's third law and the moment balance about the origin
    assert np.allclose(f0.sum(0), 0.0, atol=1e-9 * np.abs(f0).max())


def test_block_sliding_on_incline_obeys_coulomb():
    """A rounded square on a wall tilted by theta: sticks for mu > tan(theta), slides with
    a = g (sin - mu cos) otherwise."""
    theta = np.radians(25)
    tpl = GrainTemplate.from_levelset(
        shapes.rounded_polygon(
            np.array([[-0.2, -0.2], [0.2, -0.2], [0.2, 0.2], [-0.2, 0.2]]),
            corner_radius=0.05,
            cells_across=40,
        ),
        max_node_spacing_fraction=0.05,
    )
    bank = pack_templates([tpl])
    n = np.array([-np.sin(theta), np.cos(theta)])
    down = -np.array([np.cos(theta), np.sin(theta)])
    res = {}
    for mu in (0.2, 0.7):
        law = ContactLaw("volumetric", kn=1e8, kt=1e8, mu=mu, restitution=0.3)
        # the square's flat side on the plane: rotate it by theta, centre at its half width
        st = State.create((0.25 - 1e-4) * n[None, :], law=law, density=1000.0, orient=[[theta]])
        wall = Wall(np.zeros(2), n, mu=mu)
        sim = Simulation(bank, st, law, walls=[wall], gravity=[0.0, -9.81], dt_safety=0.2)
        sim.step(3000)
        v0, t0 = st.vel[0] @ down, sim.time
        sim.step(3000)
        res[mu] = ((st.vel[0] @ down) - v0) / (sim.time - t0)
        assert abs(st.omega[0, 0]) < 1e-2  # slides without tumbling
    assert res[0.2] == pytest.approx(9.81 * (np.sin(theta) - 0.2 * np.cos(theta)), rel=0.03)
    assert abs(res[0.7]) < 0.01 * 9.81


def test_levelset_3d_ellipsoid_pair_is_balanced():
    law = ContactLaw("volumetric", kn=1e6, kt=1e6, mu=0.5)
    tpl = GrainTemplate.from_levelset(
        shapes.ellipsoid(0.5, 0.35, 0.25, cells_across=24), max_node_spacing_fraction=0.1
    )
    bank = pack_templates([tpl])
    st = State.create(
        [[0.0, 0.0, 0.0], [0.95, 0.05, 0.02]], law=law, orient=[[1.0, 0.0, 0.0, 0.0], [1.0, 0.05, 0.1, 0.08]]
    )
    sim = Simulation(bank, st, law, dt=1e-6)
    sim.compute_forces()
    assert sim.contacts().n == 1
    assert np.allclose(sim.force.sum(0), 0.0, atol=1e-9 * np.abs(sim.force).max())
    # angular momentum balance: total moment about the origin vanishes
    M = np.cross(st.pos, sim.force).sum(0) + sim.torque.sum(0)
    assert np.allclose(M, 0.0, atol=1e-8 * np.abs(sim.torque).max() + 1e-12)
