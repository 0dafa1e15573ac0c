"""The full-size band example (examples/fe2_biaxial_band.py) at smoke size."""

import os
import sys

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", "..", "examples"))
import fe2_biaxial_band  # noqa: E402


def test_localization_index_is_one_for_uniform_strain_and_large_for_a_band():
    uniform = np.tile([1e-3, -2e-3, 4e-4], (10, 1))
    assert fe2_biaxial_band.localization_index(uniform) == 1.0
    band = uniform.copy()
    band[:2, 2] = 2e-2
    assert fe2_biaxial_band.localization_index(band) > 5.0


def test_band_example_smoke(tmp_path):
    out = fe2_biaxial_band.run(fe2_biaxial_band.setup(smoke=True, out_dir=str(tmp_path)), progress=False)
    assert 0.0 < out["peak_stress_ratio"] < 0.9
    assert np.isfinite(out["localization_index"]) and out["localization_index"] >= 1.0
    h = out["result"].history
    assert all(r["residual_ratio"] <= 1e-2 for r in h[1:])
