"""Batched RVE trials (femdem.materials.dem.batch): the answers of a pool of threads are the serial
loop's bit for bit, in job order, and the serial loop's are the cells' own trials."""

from __future__ import annotations

import threading
import time

import numba
import numpy as np
import pytest

from femdem.materials.dem import DEMModel
from femdem.materials.dem.batch import TrialBatch, run_trials
from rve.engine import OverlapError

N_POINTS = 5


def _model(threads, **kw):
    p = {q.name: q.default for q in DEMModel.PARAMS}
    p.update(
        n_grains=16,
        d_min=0.8e-3,
        d_max=1.2e-3,
        kn=1e6,
        kt=1e6,
        pressure=1e4,
        steps_per_increment=30,
        relax=True,
        unbalanced_tol=0.02,
        threads=threads,
    )
    p.update(kw)
    return DEMModel(2, N_POINTS, None, **p)


def _increments(scale):
    """A different strain at every point (so the clones diverge), one point at zero strain."""
    de = np.zeros((N_POINTS, 3))
    for k in range(1, N_POINTS):
        de[k] = scale * np.array([0.3 * k, -1.0, 0.2 * (-1) ** k])
    return de


def _path(m):
    """update, update, commit, update, rollback, update, commit: every answer and the final state.
    With the adaptive predictor on, points 1 and 3 count as having been near failure (a peak
    friction angle of 90 degrees), so that it advances them while their pending strain is small."""
    out = []
    if m.params["adaptive_strain"] > 0:
        for k in (1, 3):
            m.points[k].peak_phi = 90.0
    for scale in (1e-4, 2e-4, None, 1.5e-4, "rollback", 1e-4, None):
        if scale is None:
            m.commit()
        elif scale == "rollback":
            m.rollback()
        else:
            s, t = m.update(_increments(scale))
            out.append((s.copy(), t.copy()))
    return out, m.state_dict(), (m.dem_steps, m.rve_updates, m.tangent_updates)


def _assert_state_equal(a, b):
    assert a.keys() == b.keys()
    for k in a:
        va, vb = a[k], b[k]
        if isinstance(va, np.ndarray):
            np.testing.assert_array_equal(va, vb, err_msg=k)
        elif isinstance(va, (list, tuple)):
            assert len(va) == len(vb)
            for x, y in zip(va, vb):
                if isinstance(x, dict):
                    _assert_state_equal(x, y)
                else:
                    np.testing.assert_array_equal(np.asarray(x), np.asarray(y), err_msg=k)
        elif isinstance(va, dict):
            _assert_state_equal(va, vb)
        else:
            assert va == vb, k


def test_serial_update_is_the_cells_own_trials():
    """threads = 1: each point's answer is Cell.trial on a clone of the base packing (the
    independent reference: the cell contract called directly, no model, no batch)."""
    m = _model(1)
    ref = [c.clone() for c in m.cells]
    de = _increments(1e-4)
    s, t = m.update(de)
    for k, c in enumerate(ref):
        if not np.any(de[k]):
            r = c.response()
        else:
            r = c.trial(de[k], pressure=m.points[k].committed.diagnostics["p"], max_inertial_number=1e-3)
        np.testing.assert_array_equal(s[k], r.stress)
        np.testing.assert_array_equal(t[k], r.tangent)
    assert m.rve_updates == N_POINTS - 1  # the zero-strain point ran no DEM


@pytest.mark.parametrize("threads", [2, 3])
@pytest.mark.parametrize("extra", [{}, {"tangent_update": "broyden"}, {"adaptive_strain": 2.5e-4}])
def test_threads_give_the_serial_answers_bit_for_bit(threads, extra):
    ref = _path(_model(1, **extra))
    got = _path(_model(threads, **extra))
    for (s1, t1), (s2, t2) in zip(ref[0], got[0]):
        np.testing.assert_array_equal(s1, s2)
        np.testing.assert_array_equal(t1, t2)
    _assert_state_equal(ref[1], got[1])
    assert ref[2] == got[2]
    if extra.get("adaptive_strain"):
        assert ref[2][2] > 0 and ref[2][1] > 0  # the predictor advanced some points, DEM ran others


class _FakePoint:
    """A point whose trial sleeps (later jobs finish first) and records its thread."""

    def __init__(self, k, fail=None):
        self.k, self.fail, self.thread, self.numba_threads = k, fail, None, None

    def run_trial(self, de, max_inertial_number):
        self.thread = threading.get_ident()
        self.numba_threads = numba.get_num_threads()
        time.sleep(0.02 * (6 - self.k))
        if self.fail is not None:
            raise self.fail
        return ("response", self.k, float(de))


def test_outcomes_come_in_job_order_whatever_finishes_first():
    pts = [_FakePoint(k, OverlapError(f"overlap at {k}") if k in (2, 4) else None) for k in range(6)]
    jobs = [(k, 0.5 * k) for k in (5, 0, 3, 1, 2, 4)]  # not the point order
    out = run_trials(pts, jobs, 1e-3, threads=3)
    assert [o.response for o in out] == [
        ("response", 5, 2.5),
        ("response", 0, 0.0),
        ("response", 3, 1.5),
        ("response", 1, 0.5),
        None,
        None,
    ]
    assert [o.error for o in out][4:] == ["overlap at 2", "overlap at 4"]
    assert len({p.thread for p in pts}) > 1  # the jobs ran on more than one thread
    assert threading.get_ident() not in {p.thread for p in pts}
    # no oversubscription: each pool thread has its share of the caller's numba threads
    assert {p.numba_threads for p in pts} == {max(1, numba.get_num_threads() // 3)}


def test_other_errors_are_raised_first_in_job_order_after_every_job():
    pts = [_FakePoint(k, ValueError(f"bad {k}") if k in (1, 3) else None) for k in range(5)]
    b = TrialBatch(2)
    with pytest.raises(ValueError, match="bad 1"):
        b.run(pts, [(k, 0.0) for k in range(5)], 1e-3)
    assert all(p.thread is not None for p in pts)  # every job ran before the raise
    b.close()


def test_threads_below_one_is_refused():
    with pytest.raises(ValueError, match=r"threads = 0; allowed: an integer >= 1"):
        TrialBatch(0)


def test_compiled_step_loops_release_the_gil():
    from rve.engine import lean, neighbors, servo, step

    for f in (lean.chunk_lean, servo.chunk_servo, step.chunk, step.forces, neighbors._build_pairs):
        assert f.targetoptions.get("nogil") is True, f.__name__


@pytest.mark.parametrize("threads", [1, 2])
def test_a_packing_failure_answers_nan_at_its_point_only(threads, monkeypatch):
    """Points 1 and 3 fail (an OverlapError from their trial): they answer NaN, the others the
    answers of a run without failures, and last_error names the last failure in point order."""
    from femdem.materials.dem.point import PointRecord

    ref = _model(1)
    s_ref, t_ref = ref.update(_increments(1e-4))
    m = _model(threads)
    failing = {id(m.points[1]): 1, id(m.points[3]): 3}
    run = PointRecord.run_trial

    def trial(self, de, max_inertial_number):
        if id(self) in failing:
            raise OverlapError(f"crushed {failing[id(self)]}")
        return run(self, de, max_inertial_number)

    monkeypatch.setattr(PointRecord, "run_trial", trial)
    s, t = m.update(_increments(1e-4))
    for k in range(N_POINTS):
        if k in (1, 3):
            assert np.all(np.isnan(s[k])) and np.all(np.isnan(t[k]))
        else:
            np.testing.assert_array_equal(s[k], s_ref[k])
            np.testing.assert_array_equal(t[k], t_ref[k])
    assert m.last_error == "point 3: crushed 3"
    assert m.rve_updates == N_POINTS - 1 - 2  # the zero-strain point and the two failures ran none


def test_broyden_with_the_perturbation_tangent_starts_from_the_contact_tangent():
    """Before any trial a committed response has no perturbation tangent: the secant starts from
    the contact tangent of the consolidated state (computed here by the cell itself), and the
    updates that follow give finite tangents (this combination used to stop with a ValueError)."""
    m = _model(1, tangent="perturbation", tangent_update="broyden")
    for pt in m.points:
        assert pt.committed.tangent is None
        np.testing.assert_array_equal(pt.secant.B_c, pt.cell.response(tangent="contact").tangent)
    for scale in (1e-4, 2e-4):
        _, t = m.update(_increments(scale))
        m.commit()
        assert np.all(np.isfinite(t))
