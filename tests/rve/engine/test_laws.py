"""Contact laws: restitution and damping ratio (issue 12, D and the volumetric calibration)."""

import math

import numpy as np
import pytest

from rve.engine import ContactLaw, Simulation, State, disc_bank
from rve.engine.laws import damping


@pytest.mark.parametrize("zeta", [0.1, 0.5, 0.9, 1.0, 1.5, 4.0])
def test_closed_form_restitution_is_the_collision_equations(zeta):
    """p = 1: Schwager & Poschel's closed forms (under- and over-damped, and e^-2 at zeta = 1)
    against the no-tension collision integrated numerically."""
    assert damping.restitution(zeta, 1.0) == pytest.approx(damping._restitution_ode(zeta, 1.0), rel=1e-8)
    assert damping.restitution(1.0, 1.0) == pytest.approx(math.exp(-2.0), rel=1e-12)


@pytest.mark.parametrize("p", [1.0, 1.5, 2.0])
def test_every_restitution_has_one_damping_ratio(p):
    """e(zeta) falls from 1 to 0: each requested e (down to 0.01, over-damped below ~e^-2) is
    reached, and the restitution of the damping ratio found is the one requested."""
    zetas = [damping.damping_ratio(e, p) for e in (0.9, 0.5, 0.2, 0.135, 0.1, 0.05, 0.01)]
    assert all(a < b for a, b in zip(zetas, zetas[1:]))
    for e, z in zip((0.9, 0.5, 0.2, 0.135, 0.1, 0.05, 0.01), zetas):
        assert damping.restitution(z, p) == pytest.approx(e, rel=1e-9)
    assert zetas[-1] > 1.0  # over-damped
    with pytest.raises(ValueError, match="restitution"):
        damping.damping_ratio(0.0, p)


def collide(dim, law, v=0.5, dt_safety=0.01):
    """Measured restitution of a head-on collision of two equal discs/spheres."""
    p = np.zeros((2, dim))
    p[1, 0] = 1.01
    st = State.create(p, law=law)
    st.vel[0, 0], st.vel[1, 0] = v, -v
    sim = Simulation(disc_bank([0.5], dim), st, law, dt_safety=dt_safety)
    touched = False
    for _ in range(100000):
        sim.step(5)
        gap = st.pos[1, 0] - st.pos[0, 0] - 1.0
        touched |= gap < 0
        if touched and gap > 0.005:
            break
    return (st.vel[1, 0] - st.vel[0, 0]) / (2 * v)


@pytest.mark.parametrize("e", [0.1, 0.05, 0.01])
def test_low_restitution_is_reached(e):
    """Below e^-2 the damping ratio exceeds 1: an over-damped contact that still ends when its
    force vanishes. Linear discs at e = 0.1, 0.05, 0.01 rebound with that restitution within 3 %
    (it was capped: each gave 0.134)."""
    law = ContactLaw("linear", kn=1e5, kt=1e5, mu=0.0, restitution=e)
    assert collide(2, law, dt_safety=0.002) == pytest.approx(e, rel=0.03)


@pytest.mark.parametrize("dim", [2, 3])
@pytest.mark.parametrize("e", [0.5, 0.1])
def test_volumetric_restitution_is_the_requested_one(dim, e):
    """The volumetric law's force grows as delta^(3/2) (2D) or delta^2 (3D): its dashpot's damping
    ratio is the one of that collision (laws.damping), so a collision of discs/spheres rebounds
    with the requested restitution within 1 % (with the linear spring's damping ratio, nominal
    0.5 gave 0.472 and 0.456)."""
    law = ContactLaw("volumetric", kn=1e6, kt=1e6, mu=0.0, restitution=e)
    assert collide(dim, law) == pytest.approx(e, rel=0.01)
