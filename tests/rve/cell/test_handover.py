"""rve.cell.handover: exact state (snapshot / restore, files) and the FE² trial / commit / rollback."""

import numpy as np

from rve.cell import Cell


def test_snapshot_restore_is_bit_identical(packed):
    cell, _ = packed
    snap = cell.snapshot()
    de = np.array([-1e-3, 5e-4, 2e-4])
    pos0 = cell.sim.state.pos.copy()
    r1 = cell.deform(de, steps=100)
    pos1 = cell.sim.state.pos.copy()
    assert not np.array_equal(pos1, pos0)  # the increment moved the grains
    cell.restore(snap)
    assert np.array_equal(cell.sim.state.pos, pos0)  # restore() put them back
    r2 = cell.deform(de, steps=100)
    assert np.array_equal(r1.stress, r2.stress)
    assert np.array_equal(cell.sim.state.pos, pos1)  # and the second run ends where the first did
    cell.restore(snap)


def test_save_load_round_trip(packed, tmp_path):
    cell, _ = packed
    snap = cell.snapshot()
    cell.save(tmp_path / "cell.npz")
    other = Cell.load(tmp_path / "cell.npz")
    de = np.array([-1e-3, 0.0, 0.0])
    a = cell.deform(de, steps=50)
    b = other.deform(de, steps=50)
    assert np.array_equal(a.stress, b.stress)
    cell.restore(snap)


def test_perturbation_tangent_reports_the_steps_of_its_probes(packed):
    """One probe at zero strain plus one per Voigt component, each of ``steps`` DEM steps; the
    tangent itself does not depend on asking for the count (FE² counts these steps as work)."""
    cell, _ = packed
    snap = cell.snapshot()
    D = cell.perturbation_tangent(steps=20)
    D2, taken = cell.perturbation_tangent(steps=20, return_steps=True)
    assert taken == (cell.nv + 1) * 20
    assert np.array_equal(D, D2)
    assert np.array_equal(cell.sim.state.pos, snap["sim"]["state"].pos)  # state restored


def test_steps_for_bounds_the_inertial_number_of_the_imposed_rate(packed):
    """n = max(steps_per_increment, |de|_max d_mean sqrt(rho / p) / (I_max dt)), derived on paper
    from I = rate d sqrt(rho / p) with rate = |de|_max / (n dt)."""
    import math

    cell, _ = packed
    sim = cell.sim
    d, rho, dt = 2 * float(np.mean(sim.radius)), float(np.mean(sim.state.density)), sim.dt
    n0 = cell.knobs.steps_per_increment
    de = np.array([0.0, -1e-2, 0.0])
    want = math.ceil(1e-2 * d * math.sqrt(rho / 100.0) / (1e-3 * dt))
    assert want > n0  # the bound is what decides here
    assert cell.steps_for(de, 100.0, 1e-3) == want
    assert cell.steps_for(de * 1e-9, 100.0, 1e-3) == n0
    assert cell.steps_for(de, 0.0, 1e-3) == n0  # no pressure, no bound


def test_a_trial_starts_from_the_committed_state(packed):
    """trial() = rollback of the pending trial + deform over steps_for steps: a second trial
    repeats the first bit for bit, and equals the hand-written sequence; rollback drops it."""
    cell, _ = packed
    snap = cell.snapshot()
    cell.commit()
    de = np.array([-2e-4, 0.0, 0.0])
    r1 = cell.trial(de, pressure=100.0, max_inertial_number=1e-3)
    r2 = cell.trial(de, pressure=100.0, max_inertial_number=1e-3)  # rolls r1 back first
    assert np.array_equal(r1.stress, r2.stress) and r1.steps == r2.steps
    cell.rollback()
    r3 = cell.deform(de, steps=cell.steps_for(de, 100.0, 1e-3))
    assert np.array_equal(r1.stress, r3.stress)
    cell.rollback()
    assert np.array_equal(cell.sim.state.pos, snap["sim"]["state"].pos)
    cell.restore(snap)
