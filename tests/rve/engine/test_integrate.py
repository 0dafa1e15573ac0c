"""The leapfrog kernels against the naive one-grain step (tests/naive.py) on random inputs."""

import dataclasses

import numpy as np
import pytest

from rve.engine import ContactLaw, PeriodicCell, Simulation, State, disc_bank
from rve.engine import step as S

import naive


def random_grains(rng, dim, n=6):
    bank = disc_bank([0.1], dim)
    if dim == 3:  # a full, rotated body inertia: the implicit-midpoint iteration runs
        Q = np.linalg.qr(rng.normal(size=(3, 3)))[0]
        Ib = Q @ np.diag([1.0, 2.0, 3.0]) @ Q.T * 1e-3
        bank = dataclasses.replace(bank, inertia=Ib[None], inertia_inv=np.linalg.inv(Ib)[None])
    law = ContactLaw("linear", kn=1.0, kt=1.0)
    pos = np.array([[3.0 * k + 1.0] + [1.0] * (dim - 1) for k in range(n)])  # far apart: no contacts
    orient = rng.normal(size=(n, 1 if dim == 2 else 4))
    st = State.create(pos, law=law, density=rng.uniform(1, 3, n), orient=orient)
    st.vel[:] = rng.normal(size=st.vel.shape)
    st.omega[:] = rng.normal(size=st.omega.shape)
    st.dof_free[:] = rng.uniform(size=st.dof_free.shape) > 0.2
    L = rng.normal(scale=0.5, size=(dim, dim))
    sim = Simulation(
        bank,
        st,
        law,
        cell=PeriodicCell(np.eye(dim) * 3 * n, L=L),
        dt=1e-3,
        local_damping=0.3,
        global_damping=0.7,
        gravity=rng.normal(size=dim),
    )
    if dim == 3:
        sim.set_angular_velocity(st.omega.copy())
    sim.force[:] = rng.normal(size=sim.force.shape)
    sim.torque[:] = rng.normal(size=sim.torque.shape) * 1e-3
    return sim


@pytest.mark.parametrize("dim", [2, 3])
def test_leapfrog_matches_the_naive_step(dim):
    rng = np.random.default_rng(dim)
    sim = random_grains(rng, dim)
    st = sim.state
    before = {k: getattr(st, k).copy() for k in ("pos", "vel", "orient", "omega", "angmom")}
    g = sim._records()[0]
    S.advance(g, sim._records()[3], sim._knobs(), True)
    for k in range(st.n):
        args = (sim.force[k], sim.torque[k] if dim == 3 else sim.torque[k, 0], sim.mass[k])
        if dim == 2:
            x, v, th, w = naive.leapfrog_2d(
                before["pos"][k],
                before["vel"][k],
                before["orient"][k, 0],
                before["omega"][k, 0],
                *args,
                sim.inertia[k],
                st.dof_free[k],
                sim.gravity,
                sim.cell.L,
                sim.dt,
                0.3,
                0.7,
            )
            assert st.orient[k, 0] == pytest.approx(th, rel=1e-13, abs=1e-15)
            assert st.omega[k, 0] == pytest.approx(w, rel=1e-13, abs=1e-15)
        else:
            x, v, q, am, w = naive.leapfrog_3d(
                before["pos"][k],
                before["vel"][k],
                before["orient"][k],
                before["angmom"][k],
                before["omega"][k],
                *args,
                sim.inertia_inv[k],
                st.dof_free[k],
                sim.gravity,
                sim.cell.L,
                sim.dt,
                0.3,
                0.7,
                sim.rot_iterations,
            )
            assert np.allclose(st.orient[k], q, rtol=0, atol=1e-13)
            assert np.allclose(st.angmom[k], am, rtol=0, atol=1e-15)
            assert np.allclose(st.omega[k], w, rtol=1e-12, atol=1e-14)
        assert np.allclose(st.pos[k], x, rtol=0, atol=1e-13)
        assert np.allclose(st.vel[k], v, rtol=0, atol=1e-13)
