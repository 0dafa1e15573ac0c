"""One dem point's committed/trial record (femdem/materials/dem/point.py) and the checkpoint layout
(state.py) on a fake cell that records what it is asked: the FE² hand-over rules written out."""

from types import SimpleNamespace

import numpy as np
import pytest

from femdem.materials.dem import state
from femdem.materials.dem.point import PointRecord
from femdem.materials.dem.secant import BroydenSecant


class FakeCell:
    """A 'cell' whose stress is 10 x its strain; counts commits and rollbacks like rve.cell.Cell."""

    def __init__(self):
        self.strain = np.zeros(3)
        self.committed_strain = np.zeros(3)
        self.in_trial = False
        self.calls = []

    def response(self, tangent=None):
        phi = 100.0 * abs(self.strain[1])
        return SimpleNamespace(
            stress=10.0 * self.strain,
            tangent=10.0 * np.eye(3),
            diagnostics={"friction_angle": phi, "p": 1e4},
            indicators={},
        )

    def trial(self, de, *, pressure, max_inertial_number):
        self.calls.append(("trial", pressure, max_inertial_number))
        self.in_trial = True
        self.strain = self.committed_strain + de
        return self.response()

    def steps_for(self, de, pressure, max_inertial_number):
        return (de, pressure, max_inertial_number)

    def commit(self):
        self.calls.append("commit")
        self.committed_strain = self.strain.copy()
        self.in_trial = False

    def rollback(self):
        self.calls.append("rollback")
        self.strain = self.committed_strain.copy()
        self.in_trial = False

    def state_arrays(self):
        return {"cell.strain": self.committed_strain.copy()}

    def load_state_arrays(self, d):
        self.strain = np.array(d["cell.strain"])


def test_the_trial_starts_from_the_committed_pressure():
    pt = PointRecord(FakeCell(), 3)
    r = pt.run_trial(np.array([0.0, -1e-3, 0.0]), 1e-3)
    assert pt.cell.calls == [("trial", 1e4, 1e-3)]
    assert pt.trial is r
    assert pt.steps_for("de", 2e-3) == ("de", 1e4, 2e-3)


def test_a_dem_trial_commits_into_the_record():
    pt = PointRecord(FakeCell(), 3)
    pt.pending = np.array([1e-5, 0, 0])
    pt.run_trial(np.array([0.0, -0.2, 0.0]), 1e-3)
    pt.commit()
    assert pt.cell.calls[-1] == "commit"
    np.testing.assert_array_equal(pt.committed.stress, [0.0, -2.0, 0.0])
    np.testing.assert_array_equal(pt.pending, np.zeros(3))  # the cell has seen the strain
    assert pt.peak_phi == pytest.approx(20.0)
    # a smaller friction angle later does not lower the peak
    pt.run_trial(np.array([0.0, 0.1, 0.0]), 1e-3)
    pt.commit()
    assert pt.peak_phi == pytest.approx(20.0)


def test_a_prediction_commits_as_pending_strain_and_leaves_the_cell():
    pt = PointRecord(FakeCell(), 3)
    pt.run_trial(np.array([0.0, -0.2, 0.0]), 1e-3)  # an earlier iterate ran DEM ...
    pt.predict(np.array([0.0, -1e-5, 0.0]))  # ... this one is predicted: the cell rolls back
    assert pt.cell.calls[-1] == "rollback" and not pt.cell.in_trial
    pt.commit()
    assert "commit" not in pt.cell.calls
    np.testing.assert_array_equal(pt.pending, [0.0, -1e-5, 0.0])
    assert not pt.predicted


def test_rollback_restores_the_cell_only_when_a_trial_is_pending():
    pt = PointRecord(FakeCell(), 3)
    pt.rollback()
    assert pt.cell.calls == []
    pt.secant = BroydenSecant(pt.committed.tangent, pt.committed.stress, 1e-9)
    pt.run_trial(np.array([1e-3, 0.0, 0.0]), 1e-3)
    pt.secant.update(np.array([1e-3, 0, 0]), np.array([5e-2, 0, 0]))
    pt.rollback()
    assert pt.cell.calls[-1] == "rollback"
    np.testing.assert_array_equal(pt.secant.B, 10.0 * np.eye(3))


def test_checkpoint_layout_and_round_trip():
    """The keys restart files have: p<k>, pending (n, nv), peak_phi (n), broyden (n, nv, nv)."""
    pts = [PointRecord(FakeCell(), 3) for _ in range(2)]
    for k, pt in enumerate(pts):
        pt.secant = BroydenSecant(pt.committed.tangent, pt.committed.stress, 1e-9)
        pt.run_trial(np.array([0.0, -0.1 * (k + 1), 0.0]), 1e-3)
        pt.commit()
    pts[1].pending = np.array([1e-6, 2e-6, 3e-6])
    pts[1].secant.B_c[0, 1] = 7.0
    with pytest.raises(RuntimeError, match="trial is pending"):
        pts[0].run_trial(np.array([0.0, 1e-3, 0.0]), 1e-3)
        state.state_dict(pts, 3, broyden=True)
    pts[0].rollback()
    d = state.state_dict(pts, 3, broyden=True)
    assert sorted(d) == ["broyden", "p0", "p1", "peak_phi", "pending"]
    assert d["pending"].shape == (2, 3) and d["peak_phi"].shape == (2,) and d["broyden"].shape == (2, 3, 3)
    np.testing.assert_allclose(d["peak_phi"], [10.0, 20.0])
    fresh = [PointRecord(FakeCell(), 3) for _ in range(2)]
    for pt in fresh:
        pt.secant = BroydenSecant(pt.committed.tangent, pt.committed.stress, 1e-9)
    state.load_state_dict(fresh, 3, True, d)
    for a, b in zip(fresh, pts):
        np.testing.assert_array_equal(a.committed.stress, b.committed.stress)
        np.testing.assert_array_equal(a.pending, b.pending)
        np.testing.assert_array_equal(a.secant.B_c, b.secant.B_c)
        assert a.peak_phi == b.peak_phi
    with pytest.raises(ValueError, match="state has 2 points, expected 1"):
        state.load_state_dict(fresh[:1], 3, True, d)
    with pytest.raises(ValueError, match="no 'broyden' tangents"):
        state.load_state_dict(fresh, 3, True, {k: v for k, v in d.items() if k != "broyden"})
