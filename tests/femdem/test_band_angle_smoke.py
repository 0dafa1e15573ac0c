"""The band angle at smoke size (issue 13 acceptance): a 4 x 8 mesh of triangles (64 RVEs of 64
discs, one per cell; the band scene's weak-element imperfection; dynamic relaxation to 10 % axial
strain) localizes, and the kinematic angle of the localized cells lies inside the Roscoe-Coulomb
range of the same packing's RVE-alone biaxial test (examples/fe2_band_study.py: element_test,
band_run; docs/localization.md). The localized cells form a zone rather than a line at this size
(their elongation, printed in docs/localization.md, is below 2): the test does not claim a line."""

import pytest

from example_runs import load_example

study = load_example("fe2_band_study")

pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    out = tmp_path_factory.mktemp("band_angle")
    sc = study.setup_size(study.BAND_SMOKE, str(out / "band"))
    el = study.element_test(study.element_scene(sc, str(out / "element")))
    return study.band_run(sc, threshold=2.0), el


def test_the_specimen_localizes_past_its_peak(runs):
    band, _ = runs
    assert band["why"] == "end of the load path"
    q = band["q"]
    assert q.argmax() < len(q) - 1  # the peak is inside the load path
    # localized: at least 3 cells (shear_band's minimum) above twice the median shear strain, and
    # a minority of the specimen (a uniform field has none above twice its median)
    assert 3 <= band["n_band"] < band["n_cells"] / 2


def test_band_angle_inside_roscoe_coulomb(runs):
    band, el = runs
    assert el["roscoe"] < el["coulomb"]
    assert el["roscoe"] <= band["kinematic_angle"] <= el["coulomb"], (band["kinematic_angle"], el)
