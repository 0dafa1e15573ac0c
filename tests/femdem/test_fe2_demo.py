"""The main job (make demo) at smoke size: its documented number."""

import os
import sys

sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", "..", "examples"))
import fe2_demo  # noqa: E402


def test_demo_smoke_peak_stress_ratio(tmp_path):
    out = fe2_demo.run(fe2_demo.setup(smoke=True, out_dir=str(tmp_path)), progress=False)
    # the platen force rises above the confining pressure: 0 < (s1 - s3)/(s1 + s3) < 1
    assert 0.02 < out["peak_stress_ratio"] < 0.9
    assert fe2_demo.plot(out, str(tmp_path / "p.png"))
