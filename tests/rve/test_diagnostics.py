"""Chapter 2 micromechanical diagnostics: contact sums, CCB strain rate, detectors, examples.

Small packings on the disc fast path; hand-built configurations where the answer is known.
"""

import importlib.util
import math
import os
from types import SimpleNamespace

import numpy as np
import pytest

import rve.ccb as ccb
from rve import diagnostics as D
from rve.boundaries import PeriodicCell
from rve.cell import Cell, CellKnobs
from rve.contact import ContactLaw
from rve.engine import ContactSet, Simulation, State, disc_bank
from rve.homogenize import contact_stress, invariants
from rve.packing import PackingSpec, SizeDistribution, consolidate, generate

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))


# ----------------------------------------------------------------------------- fixtures
@pytest.fixture(scope="module")
def packed():
    law = ContactLaw("linear", kn=1e5, kt=1e5, mu=0.5, restitution=0.5)
    spec = PackingSpec(n=70, sizes=SizeDistribution("uniform", low=0.8, high=1.2), seed=3, initial_solid_fraction=0.5)
    cell = generate(disc_bank([0.5]), spec, law, local_damping=0.3)
    consolidate(cell, 100.0, compaction_mu=0.1)
    return cell


def hex_cell(nx=6, ny=4, r=0.5, squeeze=1e-3, kn=1e5, kt=5e4, mu=0.5):
    a = 2 * r * (1 - squeeze)
    pos = [[a * (i + 0.5 * (j % 2)), a * np.sqrt(3) / 2 * j] for j in range(ny) for i in range(nx)]
    pos = np.array(pos) + [0.1 * a, 0.1 * a]
    h = np.diag([nx * a, ny * a * np.sqrt(3) / 2])
    law = ContactLaw("linear", kn=kn, kt=kt, mu=mu)
    sim = Simulation(disc_bank([r]), State.create(pos, law=law), law, cell=PeriodicCell(h), dt_safety=0.1)
    return Cell(sim, CellKnobs(steps_per_increment=50))


# ----------------------------------------------------------------------------- registry
def test_unknown_and_2d_only_names_are_refused():
    with pytest.raises(ValueError, match="'nope'.*allowed: .*friction_angle"):
        D.DiagnosticsTracker(["friction_angle", "nope"], dim=2)
    with pytest.raises(ValueError, match="2D only"):
        D.DiagnosticsTracker(["ccb_strain_rate"], dim=3)
    tr = D.DiagnosticsTracker(["peak_sums", "fabric"], dim=3)
    assert "sum_f3" in tr.outputs and "rate_sum_f3" in tr.outputs
    assert set(D.NAMES) >= {"friction_angle", "stress_contacts", "peak_sums", "peak", "critical_state",
                            "ccb_strain_rate", "dilation_angle", "critical_state_criterion", "sliding",
                            "mechanisms", "coordination", "fabric", "void_ratio"}


# ----------------------------------------------------------------------------- contact sums
def test_contact_frame_sums_and_p_tau_hand_built():
    """Three contacts with known components; p, tau equal the symmetric part of Eq. 2.1."""
    n = np.array([[1.0, 0.0], [0.0, 1.0], [np.sqrt(0.5), np.sqrt(0.5)]])
    t = np.stack([-n[:, 1], n[:, 0]], axis=1)
    fr = np.array([3.0, 2.0, 1.0])
    ft = np.array([0.5, -0.25, 0.0])
    f = fr[:, None] * n + ft[:, None] * t
    d = np.array([1.0, 2.0, 0.5])[:, None] * n
    c = D.contact_frame(d, f, n)
    assert np.allclose(c["fr"], fr) and np.allclose(c["ft"], ft)
    # discs: r along d, so phi = delta + 90 deg
    assert np.allclose(np.cos(c["phi"] - c["delta"]), 0.0, atol=1e-12)
    s = D.force_sums(f, n)
    assert s["sum_fr"] == pytest.approx(6.0) and s["sum_ft"] == pytest.approx(0.75)
    assert s["sum_f1"] == pytest.approx(np.abs(f[:, 0]).sum()) and s["sum_f2"] == pytest.approx(np.abs(f[:, 1]).sum())
    V = 7.0
    p, tau = D.contact_p_tau(d, f, n, V)
    assert p == pytest.approx(np.sum(np.linalg.norm(d, axis=1) * fr) / (2 * V))
    inv = invariants(contact_stress(d, f, V))
    assert p == pytest.approx(inv["p"], rel=1e-12) and tau == pytest.approx(inv["q"], rel=1e-12)
    # a single normal contact along x: uniaxial, Phi = 90 deg
    p1, t1 = D.contact_p_tau(np.array([[1.0, 0.0]]), np.array([[4.0, 0.0]]), np.array([[1.0, 0.0]]), 2.0)
    assert p1 == pytest.approx(1.0) and t1 == pytest.approx(1.0)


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


# ----------------------------------------------------------------------------- CCB geometry
def test_outer_face_walks_the_boundary_once_and_skips_rattlers():
    P = np.array([[x, y] for y in range(3) for x in range(3)], float)
    E = []
    for y in range(3):
        for x in range(3):
            k = 3 * y + x
            if x < 2:
                E.append((k, k + 1))
            if y < 2:
                E.append((k, k + 3))
    E += [(0, 4), (5, 9)]  # a diagonal and a dangling grain
    P = np.vstack([P, [3.0, 1.0], [10.0, 10.0], [11.0, 10.0]])
    E += [(10, 11)]  # a separate pair: not in the largest component
    E = np.array(E)
    br = P[E[:, 1]] - P[E[:, 0]]
    loop = ccb.build(P, E[:, 0], E[:, 1], br)
    assert loop.n_component == 10
    assert loop.area == pytest.approx(4.0)
    assert list(loop.grains) == [0, 1, 2, 5, 9, 5, 8, 7, 6, 3]  # counterclockwise, bridge walked twice
    # Eq. 2.8 of an affine displacement: the bridge cancels, the answer is the mean gradient
    G = np.array([[1e-3, 4e-4], [-2e-4, -5e-4]])
    eps, grad, _ = ccb.strain_increment(loop.points, loop.points @ (np.eye(2) + G).T)
    # measured on the mid polygon: grad = G (I + G/2)^-1
    assert np.allclose(grad, G @ np.linalg.inv(np.eye(2) + 0.5 * G), rtol=1e-10, atol=1e-15)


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
        v["ccb_area"] * (rate[0] + rate[1]), rel=2e-3)
    cell.restore(snap)


def test_ccb_of_a_sheared_box_tracks_the_wall_strain():
    """A real DEM run in a wall-bounded box: the boundary loop sees roughly the applied rate."""
    law = ContactLaw("linear", kn=1e5, kt=1e5, mu=0.5, restitution=0.5)
    spec = PackingSpec(n=60, sizes=SizeDistribution("uniform", low=0.8, high=1.2), seed=7, initial_solid_fraction=0.5)
    cell = generate(disc_bank([0.5]), spec, law, mode="box", local_damping=0.3)
    consolidate(cell, 100.0, compaction_mu=0.1)
    tr = D.DiagnosticsTracker(["ccb_strain_rate"], 2)
    tr.evaluate(cell)
    cell.deform(np.array([0.0, -5e-3, 0.0]), stress_target=np.array([-100.0, np.nan, np.nan]), steps=1500)
    v = tr.evaluate(cell)
    assert v["applied_rate_yy"] < 0
    assert v["ccb_rate_yy"] == pytest.approx(v["applied_rate_yy"], rel=0.25)


def test_eq_2_10_on_a_hand_built_loop():
    """A regular 12-gon loop under affine motions: sin(psi) = (e1 + e2)/(e1 - e2) (Eq. 2.9), the
    contact-term form (Eq. 2.10) agrees, and isochoric motion gives A = B (Eq. 2.11)."""
    th = np.linspace(0, 2 * np.pi, 12, endpoint=False)
    P = 3.0 * np.stack([np.cos(th), np.sin(th)], axis=1) + [1.0, 2.0]
    u0 = 0.5 * np.stack([np.sin(3 * th), np.cos(2 * th)], axis=1)  # some prior displacement
    for e1, e2, want in ((2e-4, -1e-4, 1.0 / 3.0), (1e-4, -1e-4, 0.0), (1e-4, 0.0, 1.0)):
        ang = 0.3
        R = np.array([[np.cos(ang), -np.sin(ang)], [np.sin(ang), np.cos(ang)]])
        E = R @ np.diag([e1, e2]) @ R.T + np.array([[0, 1e-5], [-1e-5, 0]])  # plus a small spin
        du = P @ E.T
        k = D.ccb_kinematics(P, u0, du, dt=1.0)
        assert k["sin_psi"] == pytest.approx(want, abs=2e-3)
        eps, _, area = ccb.strain_increment(P, P + du)
        assert D.dilation_angle_of(eps) == pytest.approx(np.degrees(np.arcsin(want)), abs=0.2)
        assert k["A"] - k["B"] == pytest.approx(area * np.trace(eps), rel=1e-3, abs=1e-9)
        if want == 0.0:  # isochoric to first order: A = B up to the second-order area change
            assert abs(k["A"] - k["B"]) < 0.01 * abs(k["B"])


# ----------------------------------------------------------------------------- sliding, mechanisms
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
    total = sum(v[k] for k in ("percentage_sliding", "percentage_rolling", "percentage_rotation", "percentage_static"))
    assert total == pytest.approx(100.0)
    cell.restore(snap)


def test_mechanism_classification_hand_built():
    """Two equal discs (r = 1, touching along x): rigid pair rotation, gear-like rolling, rest,
    and a sliding contact."""
    a = 1e-3
    c, s = np.cos(a), np.sin(a)
    # 0: rigid rotation of the pair about i by a: j moves, both spin a
    dxj0 = np.array([2 * c - 2, 2 * s])
    # 1: rolling in place: branch fixed, spins opposite (rho_i w_i = -rho_j w_j)
    dx_i = np.zeros((4, 2))
    dx_j = np.array([dxj0, [0, 0], [0, 0], [0, 0]])
    d_end = np.array([[2 * c, 2 * s], [2, 0], [2, 0], [2, 0]])
    pt_end = np.array([[c, s], [1, 0], [1, 0], [1, 0]])  # contact point relative to grain i
    dth_i = np.array([a, a, 0.0, a])
    dth_j = np.array([a, -a, 0.0, -a])
    sliding = np.array([False, False, False, True])
    code = D.classify_mechanisms(d_end, pt_end, dx_i, dx_j, dth_i, dth_j, sliding, l_ref=1e-3)
    assert list(code) == [2, 1, 3, 0]  # rotation, rolling, static, sliding


# ----------------------------------------------------------------------------- laziness
def test_a_diagnostic_not_requested_is_not_computed(packed, monkeypatch):
    cell = packed
    calls = {"ccb": 0, "contacts": 0}
    real_ccb = ccb.from_cell
    real_contacts = cell.sim.contacts

    def count_ccb(*a, **k):
        calls["ccb"] += 1
        return real_ccb(*a, **k)

    def count_contacts(*a, **k):
        calls["contacts"] += 1
        return real_contacts(*a, **k)

    monkeypatch.setattr(ccb, "from_cell", count_ccb)
    monkeypatch.setattr(cell.sim, "contacts", count_contacts)
    tr = D.DiagnosticsTracker(["void_ratio", "strain"], 2)
    for _ in range(3):
        tr.evaluate(cell)
    assert calls == {"ccb": 0, "contacts": 0}
    assert tr._xu is None and tr._loop is None  # no displacement tracking either
    tr = D.DiagnosticsTracker(["sliding", "peak_sums", "fabric"], 2)
    tr.evaluate(cell)
    assert calls["ccb"] == 0 and calls["contacts"] == 1  # one shared contact list
    tr = D.DiagnosticsTracker(["dilation_angle"], 2)
    tr.evaluate(cell)
    tr.evaluate(cell)
    assert calls["ccb"] == 2


# ----------------------------------------------------------------------------- synthetic series
class _StubSim:
    def __init__(self, contacts):
        n = 4
        self.state = SimpleNamespace(pos=np.zeros((n, 2)), orient=np.zeros((n, 1)), n=n, dim=2)
        self.cell = SimpleNamespace(h=np.eye(2) * 10, periodic=(False, False), L=np.zeros((2, 2)))
        self.walls = []
        self.time = 0.0
        self.cs = contacts

    def contacts(self, fresh=True):
        return self.cs


class _StubCell:
    """Just what the tracker reads: a contact list, a stress, strain, volume and void ratio."""

    mode = "periodic"

    def __init__(self, sim):
        self.sim = sim
        self.dim = 2
        self.strain = np.zeros(3)
        self.sig = -np.eye(2)
        self.e = 0.2

    def volume(self):
        return 100.0

    def void_ratio(self):
        return self.e

    def stress_tensor(self, fresh=True):
        return self.sig


def _contacts(scale):
    n = np.array([[1.0, 0.0], [0.0, 1.0]])
    f = scale * np.array([[2.0, 0.5], [-0.25, 1.0]])
    z = np.zeros(2, np.int64)
    return ContactSet(i=np.array([0, 1]), j=np.array([2, 3]), shift=np.zeros((2, 3), np.int8), branch=n.copy(),
                      force=f, normal=n, point=0.5 * n, kn=np.ones(2), kt=np.ones(2), n_nodes=z + 1, n_sliding=z)


def test_rates_and_detectors_on_synthetic_series():
    sim = _StubSim(_contacts(1.0))
    cell = _StubCell(sim)
    tr = D.DiagnosticsTracker(["peak_sums", "friction_angle", "peak", "critical_state", "strain"], 2,
                              D.DiagnosticKnobs(peak_drop_deg=1.0, cs_window=0.04, cs_friction_tol_deg=0.5,
                                                cs_dilatancy_tol=0.05))
    des, n = 0.002, 150
    es = des * np.arange(n + 1)
    # friction: up to 30 deg at eps_s = 0.05, softening to 20 deg at 0.15, then flat
    phi = np.where(es < 0.05, 30 * es / 0.05, np.where(es < 0.15, 30 - 10 * (es - 0.05) / 0.1, 20.0))
    phi = np.maximum(phi, 0.5)
    # dilatancy d eps_v / d eps_s = 0.4 up to eps_s = 0.1, then isochoric
    dev = np.where(es[1:] <= 0.1, 0.4 * des, 0.0)
    rows = []
    for k in range(n + 1):
        if k:
            dv = dev[k - 1]
            cell.strain = cell.strain + np.array([-des + 0.5 * dv, des + 0.5 * dv, 0.0])
            sim.time += 0.5
        sim.cs = _contacts(1.0 + 0.1 * k)
        s = math.sin(math.radians(phi[k]))
        cell.sig = -100.0 * np.diag([1 - s, 1 + s])
        rows.append(tr.evaluate(cell))
    # rates: sum f_r grows by 0.1 x (2 + 1) per 0.5 time
    assert rows[0]["sum_fr"] == pytest.approx(3.0)
    assert math.isnan(rows[0]["rate_sum_fr"])
    assert rows[5]["rate_sum_fr"] == pytest.approx(0.3 / 0.5)
    assert rows[5]["rate_sum_f1"] == pytest.approx(0.1 * 2.25 / 0.5)
    # the equivalent strain and volumetric strain follow the increments
    assert rows[-1]["equivalent_strain"] == pytest.approx(es[-1])
    assert rows[-1]["volumetric_strain"] == pytest.approx(dev.sum())
    # the peak: confirmed once phi has dropped 1 deg, at eps_s = 0.05
    got = np.array([r["peak_reached"] for r in rows])
    first = int(np.argmax(got))
    assert es[first] == pytest.approx(0.05 + 0.01, abs=2 * des)
    assert rows[-1]["friction_angle_peak"] == pytest.approx(30.0, abs=0.01)
    assert rows[-1]["strain_at_peak"] == pytest.approx(0.05, abs=des)
    # critical state: flat friction and no dilatancy over a 0.04 window -> onset near 0.15
    onset = rows[-1]["strain_at_critical_state"]
    assert 0.13 <= onset <= 0.16
    assert rows[-1]["friction_angle_cs"] == pytest.approx(20.0, abs=0.3)
    ev = np.concatenate([[0.0], np.cumsum(dev)])
    k = D.detect_critical_state(es, phi, ev, tr.knobs)
    assert es[k] == pytest.approx(onset)
    assert D.detect_peak(phi, 1.0) == int(np.argmax(phi))
    assert D.detect_peak(np.linspace(0, 1, 10), 0.1) == -1  # still hardening: no peak
    assert np.allclose(D.rates(np.arange(4.0), [0, 1, 4, 9])[1:], [1, 3, 5])


def test_state_dict_round_trip(packed):
    cell = packed
    snap = cell.snapshot()
    names = ["friction_angle", "peak_sums", "dilation_angle", "mechanisms", "peak", "critical_state"]
    a = D.DiagnosticsTracker(names, 2)
    a.evaluate(cell)
    cell.deform(np.array([0.0, -1e-3, 0.0]), stress_target=np.array([-100.0, np.nan, np.nan]), steps=100)
    a.evaluate(cell)
    b = D.DiagnosticsTracker(names, 2)
    b.load_state_dict(a.state_dict())
    cell.deform(np.array([0.0, -1e-3, 0.0]), stress_target=np.array([-100.0, np.nan, np.nan]), steps=100)
    va, vb = a.evaluate(cell), b.evaluate(cell)
    assert va.keys() == vb.keys()
    for k in va:
        assert (va[k] == vb[k]) or (math.isnan(va[k]) and math.isnan(vb[k])), k
    with pytest.raises(ValueError, match="differ"):
        D.DiagnosticsTracker(["void_ratio"], 2).load_state_dict(a.state_dict())
    cell.restore(snap)


# ----------------------------------------------------------------------------- tables, CSL, fields
def test_stress_dilatancy_relations_reproduce_the_thesis_row():
    """Table 2.1, mu = 0.3: Phi_peak 42.3, Phi_cv 21.98, psi_max 24.41 -> sawtooth 9.67 %,
    Taylor 5.77 % (the thesis measures Taylor's error on tangents), Bolton 1.87 %."""
    sd = D.stress_dilatancy(42.3, 21.98, 24.41)
    assert sd["sawtooth"]["error_percent"] == pytest.approx(9.67, abs=0.01)
    assert sd["bolton"]["error_percent"] == pytest.approx(1.87, abs=0.01)
    assert sd["taylor"]["error_percent_tan"] == pytest.approx(5.77, abs=0.01)
    recs, text = D.stress_dilatancy_table([{"mu": 0.3, "phi_peak": 42.3, "phi_cv": 21.98, "psi_max": 24.41}])
    assert "best: bolton" in text


def test_csl_fit_and_pressures():
    p = np.array(D.csl_pressures(100.0))
    assert p[3] == pytest.approx(100.0) and p[0] == pytest.approx(10.0)
    e = 0.3 - 0.05 * np.log10(p / 100.0)
    fit = D.fit_csl(p, e, 100.0)
    assert fit["lambda"] == pytest.approx(0.05) and fit["Gamma"] == pytest.approx(0.3) and fit["r2"] == pytest.approx(1)


def _small_box(p):
    from rve.packing import chapter2_recipe

    return chapter2_recipe(n=40, mode="box", seed=2, pressure=p)[0]


def test_critical_state_line_sweep_runs_and_fits():
    """Two pressures, tiny cells: the sweep returns one critical state per pressure and the line
    through them (two points: an exact fit)."""
    res = D.critical_state_line(_small_box, (50.0, 200.0), axial_strain=0.03, increments=4, steps_per_increment=300,
                                p_ref=100.0)
    assert res["p_cs"].shape == (2,) and np.all(np.isfinite(res["e_cs"]))
    assert res["p_cs"][1] > res["p_cs"][0] > 0
    assert res["r2"] == pytest.approx(1.0)
    line = res["Gamma"] - res["lambda"] * np.log10(res["p_cs"] / 100.0)
    assert np.allclose(line, res["e_cs"])
    assert 0 < res["Phi_cs"] < 60


def test_fluctuating_velocity_recovers_the_fluctuation():
    rng = np.random.default_rng(0)
    x = rng.uniform(0, 10, (400, 2))
    fl = 0.01 * rng.normal(size=(400, 2))
    fl -= fl.mean(axis=0)
    v = x @ np.array([[0.1, 0.0], [0.0, -0.2]]).T + fl
    got, mean = D.fluctuating_velocity(x, v, mode="affine")
    assert np.allclose(got, fl, atol=3e-3)
    got, _ = D.fluctuating_velocity(x, v, mode="strips", bins=10)
    assert np.sqrt(np.mean((got - fl) ** 2)) < 0.2 * np.sqrt(np.mean(fl**2)) + 0.005


# ----------------------------------------------------------------------------- examples
def _load(name):
    path = os.path.join(ROOT, "examples", name)
    spec = importlib.util.spec_from_file_location(name[:-3], path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


@pytest.mark.parametrize("name", ["ch2_peak_strength.py", "ch2_friction_sweep.py", "ch2_critical_state.py"])
def test_example_smoke_number(name):
    ex = _load(name)
    out = ex.run(ex.setup(smoke=True))
    lo, hi = ex.SMOKE_RANGE
    assert lo <= out["number"] <= hi, (name, out["number"])


def test_save_run_writes_the_numbers_and_every_series(tmp_path):
    import json

    series = [{"axial_strain": np.linspace(0, 0.1, 5), "label": "not an array"}, {"axial_strain": np.arange(3.0)}]
    out = {"number": np.float64(31.5), "rows": [{"mu": 0.5, "ok": np.bool_(True)}], "series": series,
           "config": {"n": np.int64(64), "tracker": object()}, "when": object}
    D.save_run(out, str(tmp_path / "new"), "study")
    tmp_path = tmp_path / "new"
    data = json.loads((tmp_path / "study.json").read_text())
    assert data["number"] == 31.5 and data["rows"] == [{"mu": 0.5, "ok": True}]
    assert data["config"] == {"n": 64} and "series" not in data and isinstance(data["when"], str)
    with np.load(tmp_path / "study.npz") as z:
        assert sorted(z.files) == ["axial_strain_0", "axial_strain_1"]
        assert np.array_equal(z["axial_strain_1"], np.arange(3.0))
