"""The built-in diagnostics (rve.diagnostics.measures) on a lattice with known sums and on a packing."""

import math

import numpy as np
import pytest

from rve import diagnostics as D
from rve.boundaries import PeriodicCell
from rve.cell import Cell, CellKnobs
from rve.contact import ContactLaw
from rve.engine import Simulation, State, disc_bank


def hex_cell(nx=6, ny=4, r=0.5, squeeze=1e-3, kn=1e5, kt=5e4, mu=0.5):
    a = 2 * r * (1 - squeeze)
    pos = [[a * (i + 0.5 * (j % 2)), a * np.sqrt(3) / 2 * j] for j in range(ny) for i in range(nx)]
    pos = np.array(pos) + [0.1 * a, 0.1 * a]
    h = np.diag([nx * a, ny * a * np.sqrt(3) / 2])
    law = ContactLaw("linear", kn=kn, kt=kt, mu=mu)
    sim = Simulation(disc_bank([r]), State.create(pos, law=law), law, cell=PeriodicCell(h), dt_safety=0.1)
    return Cell(sim, CellKnobs(steps_per_increment=50))


def test_hexagonal_lattice_known_sums():
    """Isotropically squeezed hexagonal lattice: equal normal forces f, no shear, Phi = 0."""
    cell = hex_cell()
    c = cell.sim.contacts()
    N = cell.sim.state.n
    assert c.n == 3 * N
    f = float(np.linalg.norm(c.force, axis=1).mean())
    tr = D.DiagnosticsTracker(["peak_sums", "stress_contacts", "friction_angle", "coordination", "fabric"], 2)
    v = tr.evaluate(cell)
    assert v["sum_fr"] == pytest.approx(3 * N * f, rel=1e-9)
    assert v["sum_ft"] == pytest.approx(0.0, abs=1e-9 * f)
    assert v["sum_f1"] == pytest.approx(2 * N * f, rel=1e-9)
    assert v["sum_f2"] == pytest.approx(np.sqrt(3) * N * f, rel=1e-9)
    assert v["friction_angle"] == pytest.approx(0.0, abs=1e-6)
    assert v["friction_angle_contacts"] == pytest.approx(0.0, abs=1e-6)
    dlen = float(np.linalg.norm(c.branch, axis=1).mean())
    assert v["p_contacts"] == pytest.approx(3 * N * dlen * f / (2 * cell.volume()), rel=1e-9)
    assert v["coordination"] == pytest.approx(6.0) and v["mechanical_coordination"] == pytest.approx(6.0)
    assert v["fabric_anisotropy"] == pytest.approx(0.0, abs=1e-12)
    assert math.isnan(v["rate_sum_fr"])  # the first evaluation is the reference


def test_ccb_strain_rate_equals_imposed_affine_rate(packed):
    """An affinely deformed periodic packing: the CCB rate (Eq. 2.8) is the imposed one, and the
    micro dilation angle (Eq. 2.10) equals the macro one (Eq. 2.9)."""
    cell = packed
    snap = cell.snapshot()
    sim = cell.sim
    tr = D.DiagnosticsTracker(["ccb_strain_rate", "dilation_angle", "critical_state_criterion"], 2)
    v0 = tr.evaluate(cell)
    assert math.isnan(v0["ccb_rate_xx"])
    assert tr._loop is not None and len(np.unique(tr._loop["grains"])) >= 10
    de = np.array([-4e-4, 1.5e-4, 2e-4])  # Voigt, engineering shear
    F = np.eye(2) + np.array([[de[0], 0.5 * de[2]], [0.5 * de[2], de[1]]])
    dt = 0.01
    sim.state.pos[:] = sim.state.pos @ F.T
    sim.cell.h = F @ sim.cell.h
    sim.time += dt
    sim._forces_valid = False
    v = tr.evaluate(cell, strain_increment=de)
    rate = np.array([v["ccb_rate_xx"], v["ccb_rate_yy"], v["ccb_rate_xy"]])
    want = np.array([de[0], de[1], 0.5 * de[2]]) / dt
    assert np.allclose(rate, want, rtol=2e-3, atol=1e-3 * np.abs(want).max())
    assert v["ccb_rate_error"] < 2e-3
    assert v["dilation_angle_micro"] == pytest.approx(v["dilation_angle_macro"], abs=0.05)
    # Eq. 2.11: A - B = V eps_v_dot
    assert v["cs_sum_d_ut_rate"] - v["cs_sum_d_ddelta_ur"] == pytest.approx(
        v["ccb_area"] * (rate[0] + rate[1]), rel=2e-3
    )
    cell.restore(snap)


def test_sliding_percentage_low_and_high_friction(packed):
    cell = packed
    snap = cell.snapshot()
    tr = D.DiagnosticsTracker(["sliding", "mechanisms"], 2)
    # a layer sheared at very low friction: almost every contact at the Coulomb limit
    cell.sim.state.mu[:] = 1e-4
    tr.evaluate(cell)
    cell.deform(np.array([0.0, 0.0, 4e-3]), steps=300)
    v = tr.evaluate(cell)
    assert v["sliding_percentage"] > 90.0
    assert v["percentage_sliding"] == pytest.approx(v["sliding_percentage"], abs=1e-9)
    cell.restore(snap)
    # small isotropic load with high friction: nothing slides
    cell.sim.state.mu[:] = 10.0
    tr.reset()
    tr.evaluate(cell)
    cell.deform(np.array([-2e-4, -2e-4, 0.0]), steps=200)
    v = tr.evaluate(cell)
    assert v["sliding_percentage"] < 3.0
    total = sum(
        v[k] for k in ("percentage_sliding", "percentage_rolling", "percentage_rotation", "percentage_static")
    )
    assert total == pytest.approx(100.0)
    cell.restore(snap)


def test_sliding_thresholds_against_a_naive_count(packed):
    """sliding_thresholds on a sheared packing: each percentage equals a direct count over the
    contact list (|f_t| >= (1 - eps) mu f_n, computed here from the forces), eps = 0 counts the
    engine's sliding flags (discs: one node per contact), the counts grow with eps, and the
    force-weighted share is the f_n-weighted mean of the flags."""
    cell = packed
    snap = cell.snapshot()
    cell.sim.state.mu[:] = 0.2
    cell.deform(np.array([0.0, 0.0, 2e-3]), steps=200)
    tr = D.DiagnosticsTracker(["sliding", "sliding_thresholds"], 2)
    v = tr.evaluate(cell)
    c = cell.sim.contacts()
    fn = np.array([f @ n for f, n in zip(c.force, c.normal)])
    ft = np.array([np.linalg.norm(f - (f @ n) * n) for f, n in zip(c.force, c.normal)])
    ratio = ft / (0.2 * fn)
    for eps in (0.0, 0.01, 0.05, 0.10):
        naive = 100.0 * np.count_nonzero(ratio >= (1 - eps) * (1 - 1e-9)) / c.n
        assert v[f"sliding_eps{int(round(100 * eps)):02d}"] == pytest.approx(naive, abs=1e-9)
    assert 0.0 < v["sliding_eps00"] == pytest.approx(v["sliding_percentage"], abs=1e-9)
    assert v["sliding_eps00"] <= v["sliding_eps01"] <= v["sliding_eps05"] <= v["sliding_eps10"]
    fl = c.n_sliding > 0
    assert v["sliding_force_weighted"] == pytest.approx(100.0 * fn[fl].sum() / fn.sum(), rel=1e-12)
    cell.restore(snap)
