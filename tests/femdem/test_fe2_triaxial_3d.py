"""The tiny 3D FE² triaxial example at smoke size."""

import os
import sys

sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", "..", "examples"))
import fe2_triaxial_3d  # noqa: E402


def test_triaxial_3d_smoke(tmp_path):
    out = fe2_triaxial_3d.run(fe2_triaxial_3d.setup(smoke=True, out_dir=str(tmp_path)), progress=False)
    assert 0.0 < out["final_stress_ratio"] < 1.0
