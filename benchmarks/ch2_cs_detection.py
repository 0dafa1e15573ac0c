"""How often the critical-state criterion finds an onset in saved Chapter 2 tests, with the default
knobs (set for the thesis' 1438-disc core) and with those of the sample's size
(``DiagnosticKnobs.for_sample(n)``), and how much the tests' friction angle fluctuates.

    python benchmarks/ch2_cs_detection.py RUN.json [RUN.json ...] [--write]

Each RUN.json is a saved ``--seeds`` run of examples/ch2_critical_state.py or
examples/ch2_friction_sweep.py with its .npz beside it (the series). Per run it prints the sample
size, the number of tests, the onsets found with either knob set, and, over the second half of
each test, the friction angle's standard deviation and lag-one autocorrelation (means over the
tests): the fluctuation that the size-scaled tolerances account for (docs/diagnostics.md, "The
suite's critical-state sample"). Nothing is simulated; the runs' series are re-scored.
"""

from __future__ import annotations

import json
import os
import sys

import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, ROOT)

from rve import diagnostics as D  # noqa: E402


def _tests(path: str):
    """(n discs, mode, list of series) of a saved run."""
    with open(path) as fh:
        res = json.load(fh)
    cfg = res.get("config") or res["runs"][0]["config"]
    z = np.load(os.path.splitext(path)[0] + ".npz")
    n_tests = 1 + max(int(k.rsplit("_", 1)[1]) for k in z.files)
    keys = ("equivalent_strain", "volumetric_strain", "friction_angle")
    return cfg, [{k: z[f"{k}_{i}"] for k in keys} for i in range(n_tests)]


def fluctuation(phi) -> tuple[float, float]:
    """Standard deviation and lag-one autocorrelation of the second half of a series."""
    x = np.asarray(phi, float)[len(phi) // 2 :]
    d = x - x.mean()
    return float(x.std()), float(np.sum(d[1:] * d[:-1]) / np.sum(d * d))


def main(argv=None) -> int:
    args = sys.argv[1:] if argv is None else list(argv)
    write = "--write" in args
    paths = [a for a in args if a != "--write"]
    if not paths:
        print(__doc__)
        return 2
    lines = [
        "| run | discs | cell | axial strain | tests | found, default knobs | found, for_sample(n) | "
        "std of Phi, 2nd half [deg] | lag-1 autocorrelation |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for p in paths:
        cfg, tests = _tests(p)
        kn = D.DiagnosticKnobs.for_sample(cfg["n"])
        found = [0, 0]
        flu = []
        for s in tests:
            found[0] += D.summarize_test(s)["cs_found"]
            found[1] += D.summarize_test(s, kn)["cs_found"]
            flu.append(fluctuation(s["friction_angle"]))
        f = np.array(flu)
        lines.append(
            f"| {os.path.basename(os.path.dirname(os.path.abspath(p)))}/{os.path.basename(p)} | {cfg['n']} | "
            f"{cfg['mode']} | {100 * cfg['axial_strain']:.0f} % | {len(tests)} | {found[0]}/{len(tests)} | "
            f"{found[1]}/{len(tests)} | {f[:, 0].mean():.2f} | {f[:, 1].mean():.2f} |"
        )
    lines += [
        "",
        "Printed by `python benchmarks/ch2_cs_detection.py "
        + " ".join(
            os.path.join(os.path.basename(os.path.dirname(os.path.abspath(p))), os.path.basename(p))
            for p in paths
        )
        + "` (the saved --seeds runs of this file's tables; nothing re-simulated).",
    ]
    text = "\n".join(lines)
    print(text)
    if write:
        D.write_doc_block(os.path.join(ROOT, "docs", "diagnostics.md"), "ch2_cs_detection", text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
