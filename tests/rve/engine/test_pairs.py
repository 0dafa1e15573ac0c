"""The pair kernels against the naive two-disc contact (tests/naive.py) on random small inputs."""

import numpy as np
import pytest

from rve.engine import ContactLaw, PeriodicCell, Simulation, State, disc_bank

import naive


def random_pair(rng, dim, law_name, periodic):
    """Two overlapping discs/spheres with random sizes, materials, velocities and spins."""
    r = rng.uniform(0.3, 0.6, 2)
    side = 4.0
    n = rng.normal(size=dim)
    xi = rng.uniform(1.5, 2.5, dim)
    if periodic:  # j's image across the boundary: j stored on the far side
        xi[0] = 0.2
        n[0] = -abs(n[0]) - 1.0
    n /= np.linalg.norm(n)
    xj = xi + r.sum() * rng.uniform(0.93, 0.995) * n
    law = ContactLaw(law_name, kn=1e5, kt=7e4, mu=0.4, restitution=0.6)
    st = State.create(np.array([xi, xj % side]), template=[0, 1], law=law, density=rng.uniform(1, 3, 2))
    st.kn[:] = rng.uniform(0.5e5, 2e5, 2)
    st.kt[:] = rng.uniform(0.5e5, 2e5, 2)
    st.mu[:] = rng.uniform(0.1, 0.6, 2)
    st.vel[:] = rng.normal(scale=0.5, size=(2, dim))
    st.omega[:] = rng.normal(scale=2.0, size=st.omega.shape)
    st.dof_free[:] = False  # prescribed motion: a second evaluation sees a known history
    L = rng.normal(scale=0.3, size=(dim, dim))
    cell = PeriodicCell(np.eye(dim) * side, L=L)
    sim = Simulation(disc_bank(r, dim), st, law, cell=cell, dt=1e-4)
    return sim


def naive_of(sim, ft_old=None):
    st, dim = sim.state, sim.state.dim
    pi, pj, ps = sim._pairs
    c = sim.contacts(fresh=False)
    k = int(np.flatnonzero((pi == c.i[0]) & (pj == c.j[0]))[0])
    i, j = pi[k], pj[k]
    xj = st.pos[j] + ps[k, :dim] @ sim.cell.h.T
    r = sim.bank.disc_radius[st.template] * st.scale
    return (
        naive.two_disc_contact(
            dim,
            sim.law.code,
            st.pos[i],
            xj,
            st.vel[i],
            st.vel[j],
            st.omega[i],
            st.omega[j],
            r[i],
            r[j],
            sim.mass[i],
            sim.mass[j],
            st.kn[i],
            st.kn[j],
            st.kt[i],
            st.kt[j],
            st.mu[i],
            st.mu[j],
            sim.damping_ratio,
            sim.dt,
            sim._L_last,
            ft_old,
        ),
        k,
        c,
    )


@pytest.mark.parametrize("dim", [2, 3])
@pytest.mark.parametrize("law", ["linear", "volumetric", "hertz"])
@pytest.mark.parametrize("periodic", [False, True])
def test_pair_kernel_matches_the_naive_contact(dim, law, periodic):
    rng = np.random.default_rng([dim, len(law), int(periodic)])
    for _trial in range(5):
        sim = random_pair(rng, dim, law, periodic)
        sim.compute_forces()
        ref, k, c = naive_of(sim)
        assert c.n == 1 and np.any(sim._pairs[2][k] != 0) == periodic
        rdim = 1 if dim == 2 else 3
        scale = np.linalg.norm(ref["force"])
        assert np.allclose(c.force[0], ref["force"][:dim], rtol=0, atol=1e-10 * scale)
        assert np.allclose(sim._pout["ti"][k], ref["torque_i"][3 - rdim :], rtol=0, atol=1e-10 * scale)
        assert np.allclose(sim._pout["tj"][k], ref["torque_j"][3 - rdim :], rtol=0, atol=1e-10 * scale)
        assert sim._pout["en"][k] == pytest.approx(ref["energy"], rel=1e-10)
        assert c.kn[0] == pytest.approx(ref["kn"], rel=1e-10)
        # one step of prescribed motion: the second evaluation turns the first's shear force
        ft0 = sim._hist[1]["ft"][k, 0].copy()
        assert np.allclose(ft0, ref["ft"][:dim], rtol=0, atol=1e-10 * scale)
        sim.step()
        sim.compute_forces()
        ref2, k2, c2 = naive_of(sim, ft_old=ft0)
        assert np.allclose(c2.force[0], ref2["force"][:dim], rtol=0, atol=1e-10 * scale)
        assert bool(c2.n_sliding[0]) == ref2["sliding"]
