"""Bad inputs under ``mpiexec -n 2``: one rank prints one plain message, every rank exits with the
status, nothing hangs (tests/bad_inputs/cases.toml, the cases marked ``mpi``)."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from test_bad_inputs import CASES, check_output, prepare  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]
MPIEXEC = Path(sys.executable).with_name("mpiexec")
pytestmark = [
    pytest.mark.serial,
    pytest.mark.skipif(not MPIEXEC.exists(), reason="no mpiexec next to the Python"),
]


def mpirun(args: list[str], cwd: Path, timeout: float = 240) -> subprocess.CompletedProcess:
    env = dict(
        os.environ,
        PYTHONPATH=str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", ""),
        NUMBA_NUM_THREADS="1",
    )
    env.setdefault("NUMBA_CACHE_DIR", str(ROOT / ".numba_cache"))
    return subprocess.run(
        [str(MPIEXEC), "-n", "2", sys.executable, *args],
        cwd=cwd,
        env=env,
        capture_output=True,
        text=True,
        timeout=timeout,
    )


@pytest.mark.parametrize(
    "case", [c for c in CASES if c.get("mpi") or c.get("mpi_only")], ids=lambda c: c["name"]
)
def test_bad_input_under_mpi(case, tmp_path):
    argv = prepare(case, tmp_path)
    r = mpirun(["-m", "femdem.cli", *argv], tmp_path)
    check_output(case, r.returncode, r.stderr, ranks=2)


SCRIPT = """
import sys
from mpi4py import MPI
import femdem.cli as cli

def one_rank_fails(args):
    if MPI.COMM_WORLD.rank == 1:
        raise RuntimeError("only rank 1 failed")
    MPI.COMM_WORLD.barrier()   # rank 0 would wait here forever without the abort
    return 0

cli.cmd_run = one_rank_fails
sys.exit(cli.main(["run", "unused.toml"]))
"""


def test_an_error_on_one_rank_ends_every_rank(tmp_path):
    """Rank 1 fails while rank 0 waits in a collective: rank 1 prints, the job is aborted."""
    r = mpirun(["-c", SCRIPT], tmp_path, timeout=120)
    assert r.returncode != 0
    assert "Traceback" not in r.stderr
    lines = [ln for ln in r.stderr.splitlines() if ln.startswith("femdem: error:")]
    assert len(lines) == 1 and "only rank 1 failed" in lines[0] and "rank 1 of 2" in lines[0], r.stderr
