"""The wall kernel against the naive disc-on-a-plane contact (tests/naive.py), random inputs."""

import numpy as np
import pytest

from rve.engine import ContactLaw, Simulation, State, Wall, disc_bank

import naive


@pytest.mark.parametrize("dim", [2, 3])
@pytest.mark.parametrize("law", ["linear", "volumetric", "hertz"])
def test_wall_kernel_matches_the_naive_contact(dim, law):
    rng = np.random.default_rng(7 * dim + len(law))
    for _trial in range(5):
        r = rng.uniform(0.3, 0.6)
        n = rng.normal(size=dim)
        n /= np.linalg.norm(n)
        point = rng.normal(size=dim)
        x = point + r * rng.uniform(0.9, 0.99) * n
        cl = ContactLaw(law, kn=1e5, kt=6e4, mu=0.35, restitution=0.5)
        st = State.create(x[None], law=cl, density=2.0)
        st.vel[:] = rng.normal(scale=0.5, size=(1, dim))
        st.omega[:] = rng.normal(scale=2.0, size=st.omega.shape)
        st.dof_free[:] = False
        wall = Wall(point, n, velocity=rng.normal(scale=0.2, size=dim), kn=2e5, kt=9e4, mu=0.5)
        sim = Simulation(disc_bank([r], dim), st, cl, walls=[wall], dt=1e-4)
        sim.compute_forces()

        def ref(ft_old=None, cl=cl, st=st, r=r, sim=sim, wall=wall):
            return naive.disc_wall_contact(
                dim,
                cl.code,
                st.pos[0],
                st.vel[0],
                st.omega[0],
                r,
                sim.mass[0],
                st.kn[0],
                wall.kn,
                st.kt[0],
                wall.kt,
                st.mu[0],
                wall.mu,
                wall.point,
                wall.normal,
                wall.velocity,
                sim.damping_ratio,
                sim.dt,
                ft_old,
            )

        a = ref()
        scale = np.linalg.norm(a["force"])
        rdim = 1 if dim == 2 else 3
        assert np.allclose(sim._wout["f"][0, 0], a["force"][:dim], rtol=0, atol=1e-10 * scale)
        assert np.allclose(sim._wout["t"][0, 0], a["torque"][3 - rdim :], rtol=0, atol=1e-10 * scale)
        assert sim._wout["en"][0, 0] == pytest.approx(a["energy"], rel=1e-10)
        ft0 = sim._whist[1]["ft"][0, 0, 0].copy()
        sim.step()  # prescribed motion, the wall moves with its velocity
        sim.compute_forces()
        b = ref(ft_old=ft0)
        assert np.allclose(sim._wout["f"][0, 0], b["force"][:dim], rtol=0, atol=1e-10 * scale)
