"""The band study (examples/fe2_band_study.py) at smoke size: dynamic relaxation passes the peak
of the band scene's own load curve into a softening branch, where Newton with the scene's knobs
stays inside the first step past the peak (docs/localization.md)."""

import numpy as np
import pytest

from example_runs import load_example

study = load_example("fe2_band_study")


@pytest.fixture(scope="module")
def band(tmp_path_factory):
    out = tmp_path_factory.mktemp("band_study")
    sc = study.setup_size(study.SMOKE, str(out / "band"))
    return study.band_run(sc, threshold=2.0)


def test_passes_its_peak_into_softening(band):
    q = band["q"]
    assert band["why"] == "end of the load path"  # every load step completed
    k = int(np.argmax(q))
    assert 0 < k < len(q) - 1  # the peak is inside the load path
    # softening: the last q is below the peak by more than the relaxation leaves out of balance:
    # ||R_free|| <= relaxation_rtol F_ref = 5 % of F_ref, F_ref of the order of the platen force
    # s1 W = (q + p) W, with q ~ 1.3 p at the peak: 5 % x 2.3 q, about 12 % of q
    assert q[-1] < 0.85 * q[k]
