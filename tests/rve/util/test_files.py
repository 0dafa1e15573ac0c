"""rve.util.files: atomic writes, the file mode a user expects, a plain "disk full", staged files.

References: the POSIX rules themselves (a new file's mode is 0666 less the umask; rename replaces
a file at once), and failures injected by hand (a writer that raises half-way, an ENOSPC OSError).
"""

import errno
import os
import stat

import numpy as np
import pytest

from rve.util.files import (
    DiskFullError,
    StagedFile,
    atomic_savez,
    atomic_write,
    file_mode,
    is_disk_full,
    output_dir_problem,
)


@pytest.fixture
def umask_027():
    old = os.umask(0o027)
    yield
    os.umask(old)


def _leftovers(folder, keep):
    return sorted(f for f in os.listdir(folder) if f not in keep)


def test_file_mode_is_0666_less_the_umask(umask_027):
    assert file_mode() == 0o640
    assert os.umask(0o027) == 0o027  # file_mode leaves the umask as it was


def test_atomic_write_gives_the_mode_open_gives_not_mkstemps_0600(tmp_path, umask_027):
    p = tmp_path / "a.txt"
    atomic_write(p, "hello\n")
    assert p.read_text() == "hello\n"
    assert stat.S_IMODE(os.stat(p).st_mode) == 0o640
    assert _leftovers(tmp_path, {"a.txt"}) == []


def test_text_is_written_without_newline_translation_and_bytes_as_bytes(tmp_path):
    p = tmp_path / "a.csv"
    atomic_write(p, "x\r\ny\n")
    assert p.read_bytes() == b"x\r\ny\n"
    atomic_write(p, b"\x00\x01")
    assert p.read_bytes() == b"\x00\x01"
    atomic_write(p, lambda fh: fh.write("by callable"))
    assert p.read_text() == "by callable"


def test_a_writer_that_fails_half_way_leaves_the_old_file_and_no_temporary(tmp_path):
    p = tmp_path / "state.txt"
    p.write_text("old")

    def half(fh):
        fh.write("new, but only half")
        raise RuntimeError("killed")

    with pytest.raises(RuntimeError, match="killed"):
        atomic_write(p, half)
    assert p.read_text() == "old"
    assert _leftovers(tmp_path, {"state.txt"}) == []


def test_a_full_disk_becomes_one_plain_message_naming_the_file(tmp_path):
    p = tmp_path / "out.npz"

    def full(fh):
        raise OSError(errno.ENOSPC, "No space left on device")

    with pytest.raises(DiskFullError) as exc:
        atomic_write(p, full, binary=True, what="checkpoint")
    msg = str(exc.value)
    assert "disk full while writing checkpoint" in msg and str(p) in msg
    assert exc.value.errno == errno.ENOSPC
    assert not p.exists() and _leftovers(tmp_path, set()) == []


@pytest.mark.parametrize(
    "exc, full",
    [
        (OSError(errno.ENOSPC, "x"), True),
        (OSError(errno.EDQUOT, "x"), True),
        (OSError("HDF5 error: errno = 28, error message = 'No space left on device'"), True),
        (OSError(errno.EACCES, "Permission denied"), False),
        (ValueError("No space left on device"), False),  # not an OSError
    ],
)
def test_is_disk_full(exc, full):
    assert is_disk_full(exc) is full


def test_by_name_writers_open_the_temporary_themselves(tmp_path):
    p = tmp_path / "b.bin"

    def writer(name):
        assert os.path.dirname(name) == str(tmp_path) and name != str(p)
        with open(name, "wb") as fh:
            fh.write(b"abc")

    atomic_write(p, writer, by_name=True, fsync=True)
    assert p.read_bytes() == b"abc"


def test_atomic_savez_round_trip(tmp_path):
    a = {"x": np.arange(5.0), "n": np.array([3])}
    for compressed in (False, True):
        p = tmp_path / f"a{compressed}.npz"
        atomic_savez(p, a, compressed=compressed)
        with np.load(p) as z:
            assert np.array_equal(z["x"], a["x"]) and np.array_equal(z["n"], a["n"])


def test_a_staged_file_replaces_the_target_at_publish_only(tmp_path):
    p = tmp_path / "series.csv"
    p.write_text("previous run\n")
    s = StagedFile(p)
    s.fh.write("row 1\n")
    s.fh.flush()
    assert p.read_text() == "previous run\n"  # not yet published
    s.publish()
    s.fh.write("row 2\n")  # the open handle keeps writing to the published file
    s.publish()  # a second publish does nothing
    s.close()
    assert p.read_text() == "row 1\nrow 2\n"
    assert _leftovers(tmp_path, {"series.csv"}) == []


def test_a_staged_file_closed_unpublished_keeps_the_previous_version(tmp_path):
    p = tmp_path / "series.csv"
    p.write_text("previous run\n")
    s = StagedFile(p)
    s.fh.write("never published\n")
    s.close()
    s.close()  # idempotent
    assert p.read_text() == "previous run\n"
    assert _leftovers(tmp_path, {"series.csv"}) == []


def test_output_dir_problem(tmp_path):
    f = tmp_path / "file"
    f.write_text("")
    assert "empty folder name" in output_dir_problem("  ")
    assert "existing file" in output_dir_problem(str(f))
    assert "is a file" in output_dir_problem(str(f / "sub"))
    new = tmp_path / "a" / "b"
    assert output_dir_problem(str(new), create=False) is None and not new.exists()
    assert output_dir_problem(str(new)) is None and new.is_dir()
    assert os.listdir(new) == []  # the probe file is removed
