"""The examples as the tests run them: one loader (``load_example``, also the FE² tests' under
tests/femdem and tests/mpi), the smoke-size setup of each, one run per session.

Every ``examples/*.py`` but the FE² ones (``examples/fe2_*``, tested under tests/femdem) follows one
protocol: ``setup(smoke=True, ...)`` gives its smoke-size configuration, ``run(config)`` returns a
dict, and where it documents a smoke number, ``SMOKE_RANGE = (lo, hi)`` bounds ``run(...)["number"]``.
"""

from __future__ import annotations

import importlib.util
import inspect
from pathlib import Path
from types import SimpleNamespace

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = tuple(sorted(p.stem for p in (ROOT / "examples").glob("*.py") if not p.stem.startswith("fe2_")))

#: the FE² examples, left out of EXAMPLES (tests/examples/test_smoke_numbers.py), and the test file
#: that runs each at its smoke size against its own reference (docs/testing.md, "Examples"): they
#: need DOLFINx and an FE² solve, and a second run in the parametrized smoke test would only repeat
#: the same run; fe2_band_study and fe2_mesh_dependence have no setup(smoke)/run protocol (a study
#: of several runs). fe2_mesh_dependence's runs are not run by the suite: its test checks the band
#: measures on fields made by hand (its numbers in docs/localization.md come from the example).
FE2_EXAMPLES = {
    "fe2_band_study": "tests/femdem/test_fe2_band_study.py",
    "fe2_biaxial_band": "tests/femdem/test_fe2_band_example.py",
    "fe2_biaxial_elastic": "tests/femdem/test_fe2_example.py",
    "fe2_demo": "tests/femdem/test_fe2_demo.py",
    "fe2_footing": "tests/femdem/test_fe2_footing.py",
    "fe2_mesh_dependence": "tests/examples/test_fe2_mesh_dependence.py",
    "fe2_triaxial_3d": "tests/femdem/test_fe2_triaxial_3d.py",
}

#: setup() keywords besides smoke=True: the size the tests need where it is below the example's own
SETUP = {"clones_vs_parents": {"dim": 2, "seeds": (0,)}}


def load_example(name: str):
    """The module ``examples/<name>.py``."""
    spec = importlib.util.spec_from_file_location(f"example_{name}", ROOT / "examples" / f"{name}.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def run_example(name: str, out_dir) -> SimpleNamespace:
    """module, config and output of one smoke-size run (outputs under ``out_dir`` where it takes one)."""
    mod = load_example(name)
    kw = {"smoke": True, **SETUP.get(name, {})}
    if "out_dir" in inspect.signature(mod.setup).parameters:
        kw["out_dir"] = str(out_dir)
    config = mod.setup(**kw)
    return SimpleNamespace(module=mod, config=config, out=mod.run(config))


#: per-seed smoke results of the RVE examples (peak friction angle, largest lateral stress error; a
#: seed whose run stops is recorded as failed), written by ``python tools/seed_scatter.py --json
#: tests/examples/seed_scatter.json`` (docs/testing.md, "Bounds from a seed scatter")
SCATTER_FILE = Path(__file__).parent / "examples" / "seed_scatter.json"


def seed_scatter(name: str):
    """(seeds that ran, (mean, sd) of the peak, (mean, sd) of the lateral error), sd with ddof = 1."""
    import json

    import numpy as np

    runs = [r for r in json.loads(SCATTER_FILE.read_text())[name].values() if "failed" not in r]
    peak = np.array([r["peak"] for r in runs])
    lat = np.array([r["lateral"] for r in runs])
    return len(runs), (peak.mean(), peak.std(ddof=1)), (lat.mean(), lat.std(ddof=1))


def number_scatter(name: str):
    """(seeds, mean, sd with ddof = 1) of the documented number over the seeds of SCATTER_FILE."""
    import json

    import numpy as np

    x = np.array([r["number"] for r in json.loads(SCATTER_FILE.read_text())[name].values()])
    return len(x), x.mean(), x.std(ddof=1)
