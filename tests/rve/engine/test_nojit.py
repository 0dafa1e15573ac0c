"""rve.engine imports and runs with NUMBA_DISABLE_JIT=1 (coverage.py can then trace the kernels).

Reference: the compiled kernels. Two discs pressed together on a periodic lattice and a few
steps: the interpreted run gives the compiled run's positions and forces (same operations; the
interpreter and the compiled code round the same IEEE operations alike, so to 1e-12 at most).
"""

import os
import subprocess
import sys

import numpy as np

SCRIPT = """
import numpy as np
from rve.engine import ContactLaw, PeriodicCell, Simulation, State, disc_bank
pos = np.array([[0.5, 0.5], [1.45, 0.52], [0.6, 1.48]])
law = ContactLaw("linear", kn=1e5, kt=5e4, mu=0.4)
st = State.create(pos, law=law)
st.vel[:] = [[0.1, 0.0], [-0.1, 0.05], [0.0, -0.1]]
sim = Simulation(disc_bank([0.5], 2), st, law, cell=PeriodicCell(np.eye(2) * 3.0), dt=1e-4)
sim.step(20)
np.save(OUT, np.concatenate([sim.state.pos.ravel(), sim.force.ravel()]))
"""


def _run(tmp_path, disable):
    out = str(tmp_path / f"r{disable}.npy")
    env = dict(os.environ, NUMBA_DISABLE_JIT="1" if disable else "0")
    root = os.path.dirname(os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__)))))
    subprocess.run(
        [sys.executable, "-c", f"OUT = {out!r}\n" + SCRIPT], env=env, cwd=root, check=True, timeout=600
    )
    return np.load(out)


def test_engine_runs_without_jit(tmp_path):
    interpreted = _run(tmp_path, True)
    compiled = _run(tmp_path, False)
    assert np.abs(interpreted[6:]).max() > 0  # the discs touch: forces are not all zero
    np.testing.assert_allclose(interpreted, compiled, rtol=1e-12, atol=1e-15)
