"""The tracker (rve.diagnostics.tracker): names refused, laziness, rates and detectors over a
synthetic series, checkpoints."""

import math
from types import SimpleNamespace

import numpy as np
import pytest

from rve import diagnostics as D
from rve.diagnostics import ccb
from rve.engine import ContactSet


def test_unknown_and_2d_only_names_are_refused():
    with pytest.raises(ValueError, match="'nope'.*allowed: .*friction_angle"):
        D.DiagnosticsTracker(["friction_angle", "nope"], dim=2)
    with pytest.raises(ValueError, match="2D only"):
        D.DiagnosticsTracker(["ccb_strain_rate"], dim=3)
    tr = D.DiagnosticsTracker(["peak_sums", "fabric"], dim=3)
    assert "sum_f3" in tr.outputs and "rate_sum_f3" in tr.outputs
    assert set(D.NAMES) >= {
        "friction_angle",
        "stress_contacts",
        "peak_sums",
        "peak",
        "critical_state",
        "ccb_strain_rate",
        "dilation_angle",
        "critical_state_criterion",
        "sliding",
        "mechanisms",
        "coordination",
        "fabric",
        "void_ratio",
    }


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
    return ContactSet(
        i=np.array([0, 1]),
        j=np.array([2, 3]),
        shift=np.zeros((2, 3), np.int8),
        branch=n.copy(),
        force=f,
        normal=n,
        point=0.5 * n,
        kn=np.ones(2),
        kt=np.ones(2),
        n_nodes=z + 1,
        n_sliding=z,
    )


def test_rates_and_detectors_on_synthetic_series():
    sim = _StubSim(_contacts(1.0))
    cell = _StubCell(sim)
    tr = D.DiagnosticsTracker(
        ["peak_sums", "friction_angle", "peak", "critical_state", "strain"],
        2,
        D.DiagnosticKnobs(peak_drop_deg=1.0, cs_window=0.04, cs_friction_tol_deg=0.5, cs_dilatancy_tol=0.05),
    )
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
