"""Loading paths (rve.loading): each kind's strain increment, stress targets and spin."""

import numpy as np
import pytest

from rve.loading import stage_controls, stage_spin
from rve.scene import SceneError, load_rve_scene


@pytest.mark.parametrize("dim", [2, 3])
def test_stage_controls(dim):
    a = dim - 1
    sc = load_rve_scene(
        {
            "rve": {"dim": dim},
            "path": [
                {"kind": "isotropic", "pressure": 2e5},
                {"kind": "biaxial", "strain": 0.02, "confining": 5e4},
                {"kind": "pure_shear", "strain": 0.01},
                {"kind": "undrained", "strain": 0.01},
                {"kind": "simple_shear", "strain": 0.03},
                {"kind": "custom", "strain": {"xx": 0.001, "yy": -0.002}, "stress": {"xx": -3e4}},
            ]
            + ([{"kind": "triaxial", "strain": 0.02}] if dim == 3 else []),
        }
    )
    c = [stage_controls(s, dim) for s in sc.path]
    de, t = c[0]
    assert np.all(de == 0) and np.all(t[:dim] == -2e5) and np.all(np.isnan(t[dim:]))
    de, t = c[1]
    assert de[a] == -0.02 and t[0] == -5e4 and np.isnan(t[a])
    if dim == 3:  # plane strain: zero strain on the fixed axis (y)
        assert np.isnan(t[1]) and de[1] == 0
    for de, _ in c[2:4]:  # isochoric
        assert np.sum(de[:dim]) == pytest.approx(0.0, abs=1e-15) and de[a] == -0.01
    de, t = c[4]
    xy = 2 if dim == 2 else 5
    assert de[xy] == 0.03 and t[1] == -100e3 and np.count_nonzero(np.isfinite(t)) == 1
    de, t = c[5]
    assert de[0] == 0.0 and de[1] == -0.002 and t[0] == -3e4 and np.count_nonzero(np.isfinite(t)) == 1
    if dim == 3:
        de, t = c[6]
        assert de[2] == -0.02 and t[0] == t[1] == -100e3
    # only simple shear spins: u_x = gamma y has W_xy = gamma / 2
    spins = [stage_spin(st, dim) for st in sc.path]
    assert spins[4].tolist() == ([0.015] if dim == 2 else [0.0, 0.0, 0.015])
    assert all(not np.any(w) for k, w in enumerate(spins) if k != 4)


def test_the_registry_lists_the_scene_kinds_in_order():
    from rve.loading import kinds
    from rve.scene import KINDS

    assert (
        kinds()
        == KINDS
        == ("isotropic", "biaxial", "triaxial", "simple_shear", "pure_shear", "undrained", "custom")
    )


def test_a_registered_path_is_read_and_driven_by_a_scene():
    """A new kind is one class: the scene reads its keys (unknown ones refused) and its controls
    drive the stage (here: -strain on the axis, +strain/2 on each other axis in 3D)."""
    from rve.loading import PATHS, LoadingPath, register
    from rve.loading.base import blank_controls

    @register
    class HalfLateral(LoadingPath):
        kind = "half_lateral_test"
        summary = "test path"
        axial = True

        def parse(self, t, ctx):
            return {"strain": t.num("strain", lo=0)}

        def controls(self, stage, dim):
            de, tgt = blank_controls(dim)
            de[:dim] = 0.5 * stage.strain
            de[stage.axis] = -stage.strain
            return de, tgt

    try:
        sc = load_rve_scene({"rve": {"dim": 3}, "path": [{"kind": "half_lateral_test", "strain": 0.02}]})
        de, tgt = stage_controls(sc.path[0], 3)
        assert de.tolist() == [0.01, 0.01, -0.02, 0.0, 0.0, 0.0] and np.all(np.isnan(tgt))
        assert stage_spin(sc.path[0], 3).tolist() == [0.0, 0.0, 0.0]
        with pytest.raises(SceneError, match=r"path\[0\]\.confining: unknown key"):
            load_rve_scene({"path": [{"kind": "half_lateral_test", "strain": 0.02, "confining": 1.0}]})
        with pytest.raises(ValueError, match="registered already"):
            register(HalfLateral)
    finally:
        PATHS.pop("half_lateral_test")
    with pytest.raises(
        SceneError, match=r"path\[0\]\.kind = 'half_lateral_test'; allowed: one of 'isotropic'"
    ):
        load_rve_scene({"path": [{"kind": "half_lateral_test", "strain": 0.02}]})
