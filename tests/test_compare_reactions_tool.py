"""tools/compare_reactions.py on two hand-written reaction tables: the relative differences and
the first step beyond the tolerance are the ones worked out by hand."""

import os
import subprocess
import sys

TOOL = os.path.join(os.path.dirname(__file__), "..", "tools", "compare_reactions.py")


def test_first_differing_step(tmp_path):
    a, b = tmp_path / "a.csv", tmp_path / "b.csv"
    a.write_text("step,F_top_y\n0,-500.0\n1,-700.0\n2,-800.0\n")
    b.write_text("step,F_top_y\n0,-500.0\n1,-700.0\n2,-880.0\n")  # step 2: 80 / 800 = 0.1
    out = subprocess.run([sys.executable, TOOL, str(a), str(b)], capture_output=True, text=True, check=True)
    lines = out.stdout.splitlines()
    assert lines[3].endswith("| 0.1")
    assert lines[-1] == "3 common steps; first step differing by more than 1e-12: 2"


def test_a_missing_column_is_named(tmp_path):
    a = tmp_path / "a.csv"
    a.write_text("step,F_top_x\n0,1.0\n")
    out = subprocess.run([sys.executable, TOOL, str(a), str(a)], capture_output=True, text=True)
    assert out.returncode != 0 and "no column 'F_top_y'" in out.stderr
