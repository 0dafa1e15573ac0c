"""femdem.estimate counts the RVE updates of the scene's macro driver: UPDATES_PER_STEP (4)
Newton iterates per load step, ``relaxation_steps`` macro steps per load step under dynamic
relaxation. Everything else in the estimate (consolidation, memory) does not depend on the
driver, so the cost is A + B x updates; from that, on paper:
S(DR, 20) - S(DR, 10) = 10 B and S(DR, 10) - S(Newton) = (10 - 4) B."""

import copy
import math
import os
import tomllib

import pytest

from femdem.estimate import UPDATES_PER_STEP, estimate_scene
from femdem.scene import load_scene

SCENE = os.path.join(os.path.dirname(__file__), "..", "..", "scenes", "fe2_band_softening.toml")


def _cost(method: str, relaxation_steps: int = 10):
    with open(SCENE, "rb") as f:
        sc = tomllib.load(f)
    sc = copy.deepcopy(sc)
    sc["solver"] = {"method": method}
    if method == "dynamic_relaxation":
        sc["solver"]["relaxation_steps"] = relaxation_steps
    return estimate_scene(load_scene(sc))


def test_updates_follow_the_driver():
    newton, dr10, dr20 = _cost("newton"), _cost("dynamic_relaxation", 10), _cost("dynamic_relaxation", 20)
    b = (dr20.seconds - dr10.seconds) / 10
    assert b > 0
    assert math.isclose(dr10.seconds - newton.seconds, (10 - UPDATES_PER_STEP) * b, rel_tol=1e-9)
    assert dr10.bytes == pytest.approx(newton.bytes)  # memory does not depend on the driver
