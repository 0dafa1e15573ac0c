"""Restitution and the damping ratio of the normal dashpot, for a contact force F = A delta^p.

Every law's dashpot is c = 2 zeta sqrt(m_eff k), k = dF/d delta its normal stiffness, and the
normal force never pulls (it is clipped at zero, so the contact ends when F - c v = 0, before
delta = 0). For F = A delta^p the collision in units of the contact's own time and length is

    s'' = -s^p - 2 zeta sqrt(p) s^((p-1)/2) s',   s(0) = 0, s'(0) = 1,

which does not depend on the impact speed: its coefficient of restitution e = -s'(end) is a
function of zeta and p alone. p = 1 (the linear spring) has the closed form of Schwager & Poschel
(Phys. Rev. E 75, 051304, 2007), e = exp(-zeta/sqrt(1-zeta^2) (pi - arctan(2 zeta sqrt(1-zeta^2)
/ (1 - 2 zeta^2)))) below zeta = 1 (arctan on the branch continuous through 1/sqrt 2), e^-2 at
1, and exp(-zeta/sqrt(zeta^2-1) ln((zeta + sqrt(zeta^2-1)) / (zeta - sqrt(zeta^2-1)))) above
(over-damped: the contact still ends when the force vanishes); other p integrate the equation
above. e falls from 1 at zeta = 0 to 0 as zeta grows without bound, so every 0 < e <= 1 has one
damping ratio; below e^-2 the contact is over-damped.
"""

from __future__ import annotations

import functools
import math


def restitution(zeta: float, p: float = 1.0) -> float:
    """Coefficient of restitution of the normal collision with damping ratio zeta, F ~ delta^p."""
    if zeta <= 0.0:
        return 1.0
    if p == 1.0:
        if zeta < 1.0:
            s = math.sqrt(1.0 - zeta * zeta)
            return math.exp(-zeta / s * (math.pi - math.atan2(2.0 * zeta * s, 1.0 - 2.0 * zeta * zeta)))
        if zeta == 1.0:
            return math.exp(-2.0)
        q = math.sqrt(zeta * zeta - 1.0)
        return math.exp(-zeta / q * math.log((zeta + q) / (zeta - q)))
    return _restitution_ode(zeta, p)


def _restitution_ode(zeta, p):
    from scipy.integrate import solve_ivp

    c = 2.0 * zeta * math.sqrt(p)

    def rhs(t, y):
        s = max(y[0], 0.0)
        return [y[1], -(s**p) - c * s ** (0.5 * (p - 1.0)) * y[1]]

    def force(t, y):  # the normal force over s^((p-1)/2): positive until the contact ends
        s = max(y[0], 0.0)
        return s ** (0.5 * (p + 1.0)) + c * y[1]

    force.terminal = True
    force.direction = -1
    sol = solve_ivp(rhs, (0.0, 1e6), [0.0, 1.0], method="DOP853", events=force, rtol=1e-11, atol=1e-14)
    return float(-sol.y_events[0][0][1])


@functools.lru_cache(maxsize=256)
def damping_ratio(e: float, p: float = 1.0) -> float:
    """The damping ratio zeta whose collision rebounds with restitution e (0 < e <= 1)."""
    if not 0.0 < e <= 1.0:
        raise ValueError(f"restitution: {e!r}; allowed: 0 < e <= 1")
    if e == 1.0:
        return 0.0
    from scipy.optimize import brentq

    hi = 1.0
    while restitution(hi, p) > e:
        hi *= 2.0
    return float(brentq(lambda z: restitution(z, p) - e, 0.0, hi, xtol=1e-14, rtol=1e-13))
