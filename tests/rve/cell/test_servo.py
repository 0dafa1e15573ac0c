"""rve.cell.servo: mixed (stress) control of a cell through the servo on its velocity gradient."""

import numpy as np
import pytest


def test_servo_after_restore_sees_the_restored_stress(packed):
    """restore() used to leave the contact buffers empty, so the servo's first step read zero
    stress and a floor modulus: it compressed the cell by ~3e-3 in one step and the stress jumped
    to ~30x its target (a shock at the start of every test begun from a snapshot). A drained
    increment begun from a restored snapshot must now be the one begun without it, bit for bit."""
    cell, _ = packed
    cell.response()  # forces valid for this configuration, as after consolidate
    snap = cell.snapshot()
    s0 = cell.stress_tensor(fresh=True).copy()
    target = np.array([-100.0, np.nan, np.nan])
    r1 = cell.deform(np.array([0.0, -2e-3, 0.0]), stress_target=target, steps=200)
    cell.restore(snap)
    assert np.array_equal(cell.stress_tensor(fresh=False), s0)
    r2 = cell.deform(np.array([0.0, -2e-3, 0.0]), stress_target=target, steps=200)
    assert np.array_equal(r1.stress, r2.stress)
    assert abs(r2.stress[0] + 100.0) < 10.0
    # a neighbour-list rebuild also replaces the buffers: the last evaluation is recomputed
    cell.sim._rebuild()
    assert np.allclose(cell.stress_tensor(fresh=False), cell.stress_tensor(fresh=True), rtol=0, atol=1e-9)
    cell.restore(snap)


def test_mixed_control_holds_lateral_stress(packed):
    """Drained biaxial: compress yy, hold sigma_xx at -100 with the servo."""
    cell, _ = packed
    snap = cell.snapshot()
    target = np.array([-100.0, np.nan, np.nan])
    for _ in range(5):
        r = cell.deform(np.array([0.0, -2e-3, 0.0]), stress_target=target, steps=400)
    assert r.stress[0] == pytest.approx(-100.0, rel=0.05)
    assert r.stress[1] < -110.0  # deviatoric loading happened
    cell.restore(snap)
