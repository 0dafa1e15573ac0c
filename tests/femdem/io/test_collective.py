"""femdem.io.collective: a write whose failure every rank learns. Two ranks are played by hand
(a fake communicator whose bcast / allgather return what the other rank would send), so the
reference is the protocol itself: every rank raises the same error, a full disk as DiskFullError,
anything else as a RuntimeError naming the failing rank, marked collective."""

import errno

import pytest

from femdem.io import collective
from femdem.io.collective import on_every_rank, on_rank0, raise_shared
from rve.util.files import DiskFullError


class FakeComm:
    """Rank ``rank`` of ``size``; ``others``: what the other ranks contribute to a collective."""

    def __init__(self, rank, size=2, others=()):
        self.rank, self.size, self.others = rank, size, list(others)
        self.calls = []

    def bcast(self, obj, root=0):
        self.calls.append("bcast")
        return obj if self.rank == root else self.others[0]

    def allgather(self, obj):
        self.calls.append("allgather")
        out = list(self.others)
        out.insert(self.rank, obj)
        return out


def _fail(exc):
    def fn():
        raise exc

    return fn


@pytest.fixture(autouse=True)
def plenty_of_space(monkeypatch):
    # _describe reports any failure in a nearly full folder as a full disk: not the case here
    monkeypatch.setattr(collective, "LOW_SPACE_BYTES", 0)


def test_raise_shared_without_problems_returns():
    assert raise_shared([None, None]) is None


def test_a_full_disk_on_rank0_is_a_disk_full_error_on_every_rank(tmp_path):
    path = str(tmp_path / "fields.h5")
    with pytest.raises(DiskFullError) as r0:
        on_rank0(FakeComm(0), _fail(OSError(errno.ENOSPC, "No space left on device")), path, "fields")
    assert r0.value.collective and "disk full while writing fields" in str(r0.value)
    problem = ("full", r0.value.strerror, 0)  # what rank 0 broadcasts
    with pytest.raises(DiskFullError) as r1:
        on_rank0(FakeComm(1, others=[problem]), lambda: pytest.fail("rank 1 must not write"), path)
    assert r1.value.collective and str(r1.value.strerror) == str(r0.value.strerror)


def test_another_failure_keeps_its_type_on_the_failing_rank_and_names_it_elsewhere(tmp_path):
    path = str(tmp_path / "reactions.csv")
    exc = PermissionError(errno.EACCES, "Permission denied")
    with pytest.raises(PermissionError) as own:
        on_rank0(FakeComm(0), _fail(exc), path)
    assert own.value is exc and own.value.collective
    with pytest.raises(
        RuntimeError, match=r"writing failed on rank 0: PermissionError: .*Permission denied"
    ) as r1:
        on_rank0(FakeComm(1, others=[("other", f"PermissionError: {exc}", 0)]), lambda: None, path)
    assert r1.value.collective


def test_on_rank0_returns_the_value_and_serial_runs_need_no_comm(tmp_path):
    assert on_rank0(None, lambda: 7, str(tmp_path)) == 7
    comm = FakeComm(0, size=1)
    assert on_rank0(comm, lambda: 8, str(tmp_path)) == 8 and comm.calls == []  # no collective on 1 rank


def test_on_every_rank_cleans_up_everywhere_and_raises_the_first_failure(tmp_path):
    path = str(tmp_path / "ck")
    cleaned = []
    # this rank (0) wrote; rank 1 failed with a full disk
    comm = FakeComm(0, others=[("full", "disk full while writing output", 1)])
    with pytest.raises(DiskFullError, match="disk full while writing output"):
        on_every_rank(comm, lambda: "ok", path, cleanup=lambda: cleaned.append(0))
    assert cleaned == [0] and comm.calls == ["allgather"]
    # nothing failed: no cleanup, the value comes back
    assert on_every_rank(FakeComm(1, others=[None]), lambda: 5, path, cleanup=lambda: cleaned.append(1)) == 5
    assert cleaned == [0]


def test_a_failure_in_a_nearly_full_folder_is_reported_as_a_full_disk(tmp_path, monkeypatch):
    monkeypatch.setattr(collective, "LOW_SPACE_BYTES", 1 << 62)  # every disk is "nearly full"
    with pytest.raises(DiskFullError):
        on_rank0(None, _fail(OSError("HDF5: cannot write")), str(tmp_path))
