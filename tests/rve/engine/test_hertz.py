"""Hertz-Mindlin (rve/engine/laws/hertz.py) against Hertz's collision of two spheres.

Johnson, Contact Mechanics (1985), Sec. 11.4: two elastic spheres approaching at V, reduced mass
m*, reduced radius R*, E* the contact modulus: the largest overlap is
delta_max = (15 m* V^2 / (16 E* R*^(1/2)))^(2/5) (kinetic energy = 8/15 E* R*^(1/2) delta^(5/2)) and
the contact lasts t_c = 2 (delta_max / V) int_0^1 (1 - x^(5/2))^(-1/2) dx = 2.94 delta_max / V
(Johnson's 2.87 (m*^2 / (R* E*^2 V))^(1/5)). The dashpot grows as delta^(1/4) (Tsuji, Tanaka &
Ishida 1992), so the restitution does not depend on V.
"""

import math

import numpy as np
import pytest

from rve.engine import ContactLaw, Simulation, State, disc_bank

R, RHO, KN = 0.5, 2.0, 2e6  # grain radius, density, E / (1 - nu^2) of each grain


def collide(dim, restitution, v, dt_safety=0.01):
    """(restitution, contact time, largest overlap) of a head-on collision at relative speed 2 v."""
    law = ContactLaw("hertz", kn=KN, kt=0.8 * KN, mu=0.0, restitution=restitution)
    p = np.zeros((2, dim))
    p[1, 0] = 2 * R + 1e-3
    st = State.create(p, law=law, density=RHO)
    st.vel[0, 0], st.vel[1, 0] = v, -v
    sim = Simulation(disc_bank([R], dim), st, law, dt_safety=dt_safety)
    t_contact, dmax, touched = 0.0, 0.0, False
    for _ in range(400000):
        sim.step()
        d = 2 * R - (st.pos[1, 0] - st.pos[0, 0])
        if d > 0:
            touched = True
            t_contact += sim.dt
            dmax = max(dmax, d)
        elif touched:
            break
    return (st.vel[1, 0] - st.vel[0, 0]) / (2 * v), t_contact, dmax, sim.mass[0]


@pytest.mark.parametrize("dim", [2, 3])
def test_elastic_collision_is_hertzs(dim):
    v = 0.5
    e, tc, dmax, m = collide(dim, 1.0, v)
    mstar, rstar, estar, V = 0.5 * m, 0.5 * R, 0.5 * KN, 2 * v
    dmax_ref = (15 * mstar * V**2 / (16 * estar * math.sqrt(rstar))) ** 0.4
    integral = 0.4 * math.gamma(0.4) * math.gamma(0.5) / math.gamma(0.9)  # int_0^1 (1 - x^2.5)^-1/2 dx
    tc_ref = 2 * integral * dmax_ref / V
    assert tc_ref == pytest.approx(2.87 * (mstar**2 / (rstar * estar**2 * V)) ** 0.2, rel=2e-3)  # Johnson's
    assert dmax == pytest.approx(dmax_ref, rel=5e-3)
    assert tc == pytest.approx(tc_ref, rel=5e-3)
    assert e == pytest.approx(1.0, abs=2e-3)


@pytest.mark.parametrize("dim", [2, 3])
@pytest.mark.parametrize("restitution", [0.7, 0.3, 0.05])
def test_restitution_is_the_requested_one_at_every_speed(dim, restitution):
    """The damping ratio of the p = 3/2 collision (laws.damping): the requested restitution within
    1.5 % (3 % at 0.05), the same at a 16 times faster impact."""
    slow = collide(dim, restitution, 0.1, dt_safety=0.005)[0]
    fast = collide(dim, restitution, 1.6, dt_safety=0.005)[0]
    tol = 0.03 if restitution < 0.1 else 0.015
    assert slow == pytest.approx(restitution, rel=tol)
    assert fast == pytest.approx(restitution, rel=tol)


def test_hertz_is_for_discs_and_spheres():
    from rve import shapes
    from rve.template import GrainTemplate, pack_templates

    law = ContactLaw("hertz", kn=KN, kt=KN)
    bank = pack_templates([GrainTemplate.from_levelset(shapes.ellipse(0.5, 0.3, cells_across=20))])
    with pytest.raises(ValueError, match="'hertz' is defined for discs/spheres only"):
        Simulation(bank, State.create([[0.0, 0.0]], law=law), law)
