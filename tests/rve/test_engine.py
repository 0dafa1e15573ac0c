"""Engine physics on the disc/sphere fast path: collisions, energy, friction, periodicity, files."""

import dataclasses

import numpy as np
import pytest

from rve.boundaries import PeriodicCell, Wall
from rve.contact import ContactLaw
from rve.engine import OverlapError, Simulation, State, disc_bank
from rve.integrate import matrix_to_quat, quat_to_matrix


def two_discs(dim, law, v=1.0, gap=0.1, offset=0.0, r=0.5):
    b = disc_bank([r], dim=dim)
    p = np.zeros((2, dim))
    p[1, 0] = 2 * r + gap
    p[1, 1] = offset
    st = State.create(p, law=law, density=2.0)
    st.vel[0, 0] = v
    st.vel[1, 0] = -v
    return b, st


@pytest.mark.parametrize("dim", [2, 3])
def test_head_on_collision_matches_linear_spring(dim):
    """Contact duration pi sqrt(m*/k), peak overlap v_rel sqrt(m*/k), elastic rebound."""
    law = ContactLaw("linear", kn=1e5, kt=1e5, mu=0.0)
    b, st = two_discs(dim, law)
    sim = Simulation(b, st, law, dt_safety=0.01)
    m = sim.mass[0]
    meff = 0.5 * m
    t_contact, dmax, touching = 0.0, 0.0, False
    for _ in range(20000):
        sim.step()
        d = 1.0 - (st.pos[1, 0] - st.pos[0, 0])
        if d > 0:
            touching = True
            t_contact += sim.dt
            dmax = max(dmax, d)
        elif touching:
            break
    w = np.sqrt(law.kn / meff)
    assert t_contact == pytest.approx(np.pi / w, rel=5e-3)
    assert dmax == pytest.approx(2.0 / w, rel=5e-3)
    assert st.vel[0, 0] == pytest.approx(-1.0, rel=2e-3)
    assert st.vel[1, 0] == pytest.approx(1.0, rel=2e-3)


@pytest.mark.parametrize("e", [0.9, 0.5])
def test_restitution_coefficient(e):
    law = ContactLaw("linear", kn=1e5, kt=1e5, mu=0.0, restitution=e)
    b, st = two_discs(2, law)
    sim = Simulation(b, st, law, dt_safety=0.01)
    for _ in range(20000):
        sim.step()
        if st.pos[1, 0] - st.pos[0, 0] > 1.05 and st.vel[1, 0] > 0:
            break
    assert st.vel[1, 0] - st.vel[0, 0] == pytest.approx(2.0 * e, rel=1e-2)


@pytest.mark.parametrize("dim", [2, 3])
def test_energy_conserved_in_a_periodic_gas(dim):
    """Frictionless, undamped grains in a periodic box: E_kin + E_el within 0.1 % over 1e4 steps."""
    rng = np.random.default_rng(3)
    n = 16 if dim == 2 else 27
    side = 4.0 if dim == 2 else 3.3
    k = int(round(n ** (1 / dim)))
    g = (np.indices((k,) * dim).reshape(dim, -1).T + 0.5) * side / k
    law = ContactLaw("linear", kn=1e4, kt=1e4, mu=0.0)
    b = disc_bank([0.45, 0.35], dim=dim)
    st = State.create(g, template=rng.integers(0, 2, n), law=law)
    st.vel[:] = rng.normal(size=(n, dim))
    cell = PeriodicCell(np.eye(dim) * side)
    sim = Simulation(b, st, law, cell=cell, dt_safety=0.02)
    e0 = sim.kinetic_energy() + sim.elastic_energy()
    p0 = (sim.mass[:, None] * st.vel).sum(0)
    worst, n_contacts = 0.0, 0
    for _ in range(100):
        sim.step(100)
        e = sim.kinetic_energy() + sim.elastic_energy()
        worst = max(worst, abs(e / e0 - 1.0))
        n_contacts += sim.contacts().n
    assert n_contacts > 0  # collisions did happen
    assert worst < 1e-3
    assert np.allclose((sim.mass[:, None] * st.vel).sum(0), p0, atol=1e-9 * np.abs(p0).max() + 1e-12)


def incline(theta, mu, dim=2):
    """A disc/sphere resting on a frictional wall tilted by theta, under gravity."""
    law = ContactLaw("linear", kn=1e6, kt=1e6, mu=mu)
    b = disc_bank([0.1], dim=dim)
    n = np.zeros(dim)
    n[0], n[1] = -np.sin(theta), np.cos(theta)
    g = np.zeros(dim)
    g[1] = -9.81
    pos = 0.1 * n  # resting on the plane
    st = State.create(pos[None, :], law=law, density=1000.0)
    wall = Wall(np.zeros(dim), n, mu=mu)
    sim = Simulation(b, st, law, walls=[wall], gravity=g, dt_safety=0.05, local_damping=0.0)
    return sim, n


@pytest.mark.parametrize("dim", [2, 3])
def test_rolling_and_sliding_on_an_incline(dim):
    theta = np.radians(30)
    down = np.array([np.cos(theta), np.sin(theta)] + [0.0] * (dim - 2)) * -1.0
    # rolling without slipping: a = g sin(theta) / (1 + I/(m r^2)); disc 2/3, sphere 5/7
    sim, _ = incline(theta, mu=0.8, dim=dim)
    # let the normal contact settle first (a small bounce), then measure
    sim.step(2000)
    v0, t0 = sim.state.vel[0].copy(), sim.time
    sim.step(4000)
    a = (sim.state.vel[0] - v0) @ down / (sim.time - t0)
    expected = 9.81 * np.sin(theta) * (2 / 3 if dim == 2 else 5 / 7)
    assert a == pytest.approx(expected, rel=2e-2)
    # sliding: mu < tan(theta) / 3 (disc) -> a = g (sin - mu cos)
    mu = 0.1
    sim, _ = incline(theta, mu=mu, dim=dim)
    sim.step(2000)
    v0, t0 = sim.state.vel[0].copy(), sim.time
    sim.step(4000)
    a = (sim.state.vel[0] - v0) @ down / (sim.time - t0)
    assert a == pytest.approx(9.81 * (np.sin(theta) - mu * np.cos(theta)), rel=2e-2)


def test_torque_free_asymmetric_top_conserves_energy_and_angular_momentum():
    """A body with a full (rotated, non-diagonal) inertia tensor spinning near its middle axis."""
    rng = np.random.default_rng(0)
    Ip = np.diag([1.0, 2.0, 3.0])
    Q = np.linalg.qr(rng.normal(size=(3, 3)))[0]
    if np.linalg.det(Q) < 0:
        Q[:, 0] *= -1
    Ib = Q @ Ip @ Q.T
    bank = dataclasses.replace(
        disc_bank([1.0], dim=3), inertia=Ib[None], inertia_inv=np.linalg.inv(Ib)[None], volume=np.array([1.0])
    )
    law = ContactLaw("linear", kn=1.0, kt=1.0, mu=0.0)
    st = State.create(np.zeros((1, 3)), law=law, density=1.0)
    sim = Simulation(bank, st, law, dt=1e-3)
    # spin mostly about the (unstable) middle principal axis, plus a perturbation
    w_body = Q @ np.array([0.05, 1.0, 0.05])
    sim.set_angular_velocity(w_body[None])
    L0 = st.angmom[0].copy()
    E0 = sim.kinetic_energy(synchronized=False)
    worstE = 0.0
    for _ in range(100):
        sim.step(100)
        R = quat_to_matrix(st.orient)[0]
        Iw = R @ Ib @ R.T
        E = 0.5 * st.angmom[0] @ np.linalg.solve(Iw, st.angmom[0])
        worstE = max(worstE, abs(E / E0 - 1))
    assert np.allclose(st.angmom[0], L0, rtol=0, atol=1e-12)
    assert worstE < 1e-3
    # the middle-axis spin is unstable: the body really tumbled (orientation far from a pure spin)
    assert abs(np.linalg.norm(st.omega[0]) - np.linalg.norm(w_body)) > 1e-3


def test_periodic_image_keeps_contact_and_force():
    """Two overlapping discs translating together across the periodic boundary."""
    law = ContactLaw("linear", kn=1e4, kt=1e4, mu=0.5)
    b = disc_bank([0.5])
    st = State.create([[3.3, 1.0], [4.25, 1.0]], law=law)
    st.vel[:] = [2.0, 0.3]
    st.dof_free[:] = False  # prescribed velocities: the pair keeps its overlap
    sim = Simulation(b, st, law, cell=PeriodicCell(np.diag([4.0, 3.0])), dt=1e-4)
    sim.compute_forces()
    f0 = sim.contacts().force.copy()
    crossed = False
    for _ in range(100):
        sim.step(20)
        c = sim.contacts()
        assert c.n == 1
        assert np.allclose(c.force, f0, rtol=1e-9, atol=1e-9)
        crossed |= bool(np.any(c.shift != 0))
    assert crossed
    assert f0[0, 0] == pytest.approx(law.kn * 0.05, rel=1e-9)


def test_same_input_same_arrays_and_snapshot_restore(tmp_path):
    def run():
        rng = np.random.default_rng(7)
        law = ContactLaw("linear", kn=1e4, kt=1e4, mu=0.4, restitution=0.8)
        b = disc_bank([0.3, 0.25])
        pos = (np.indices((8, 5)).reshape(2, -1).T + 0.5) * [6 / 8, 4 / 5]
        st = State.create(pos, template=rng.integers(0, 2, 40), law=law)
        st.vel[:] = rng.normal(size=(40, 2))
        return Simulation(b, st, law, cell=PeriodicCell(np.diag([6.0, 4.0])), dt_safety=0.2)

    a, b_ = run(), run()
    a.step(300)
    b_.step(300)
    for name in ("pos", "vel", "orient", "omega"):
        assert np.array_equal(getattr(a.state, name), getattr(b_.state, name))
    snap = a.snapshot()
    a.step(200)
    ref = a.state.pos.copy()
    a.restore(snap)
    a.step(200)
    assert np.array_equal(a.state.pos, ref)
    # a file round trip continues identically
    a.restore(snap)
    a.save(tmp_path / "sim.npz")
    c = Simulation.load(tmp_path / "sim.npz")
    c.step(200)
    assert np.array_equal(c.state.pos, ref)
    a.step(200)
    assert np.array_equal(c.state.vel, a.state.vel)


def test_time_step_above_critical_is_refused():
    law = ContactLaw("linear", kn=1e5)
    b, st = two_discs(2, law)
    sim = Simulation(b, st, law)
    with pytest.raises(ValueError, match="critical time step"):
        Simulation(b, st, law, dt=1.01 * sim.dt_critical)


def test_overlap_beyond_bound_is_an_error():
    law = ContactLaw("linear", kn=1e5)
    b, st = two_discs(2, law, gap=-0.3)
    with pytest.raises(OverlapError, match="max_overlap"):
        Simulation(b, st, law).step()


def test_quaternion_matrix_round_trip():
    rng = np.random.default_rng(1)
    q = rng.normal(size=(5, 4))
    q /= np.linalg.norm(q, axis=1)[:, None]
    R = quat_to_matrix(q)
    for k in range(5):
        assert np.allclose(R[k] @ R[k].T, np.eye(3))
        q2 = matrix_to_quat(R[k])
        assert np.allclose(np.abs(q2 @ q[k]), 1.0)
