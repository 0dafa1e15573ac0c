"""The dem material's RVE: one description (an RVE scene's tables) and one builder (rve.scene.builder)."""

import numpy as np
import pytest

from femdem.materials import create, validate
from femdem.materials.base import PointContext
from femdem.materials.dem import legacy_rve_table
from rve.util.validation import SceneError

FLAT = {
    "n_grains": 12,
    "kn": 1e6,
    "kt": 1e6,
    "mu": 0.5,
    "pressure": 1e4,
    "density": 1000.0,
    "steps_per_increment": 20,
    "d_min": 0.8,
    "d_max": 1.2,
}


def _same_state(a, b):
    sa, sb = a.state_arrays(), b.state_arrays()
    assert sorted(sa) == sorted(sb)
    for k in sa:
        assert np.array_equal(np.asarray(sa[k]), np.asarray(sb[k])), k


def _point(params, dim=2):
    return create("dem", dim, 1, validate("dem", params, "materials.sand"), PointContext.empty())


def test_flat_keys_build_the_cell_of_the_old_hand_written_recipe():
    """The reference is the recipe the material hard-coded before it used the RVE builder:
    linear law, uniform sizes, initial solid fraction 0.45, isotropic consolidation."""
    from rve.cell import CellKnobs
    from rve.contact import ContactLaw
    from rve.engine import disc_bank
    from rve.packing import PackingSpec, SizeDistribution, consolidate, generate

    m = _point(FLAT)
    law = ContactLaw("linear", kn=1e6, kt=1e6, mu=0.5, restitution=0.5)
    spec = PackingSpec(
        n=12, sizes=SizeDistribution("uniform", low=0.8, high=1.2), seed=0, initial_solid_fraction=0.45
    )
    ref = generate(disc_bank([0.5], dim=2), spec, law, density=1000.0, dt_safety=0.2, local_damping=0.3)
    consolidate(ref, 1e4, compaction_mu=0.1)
    ref.knobs = CellKnobs(steps_per_increment=20, unbalanced_tol=0.02)  # the flat keys' defaults
    ref.strain[:] = 0.0
    _same_state(m.cells[0], ref)
    assert m.cells[0].knobs == ref.knobs


def test_an_rve_table_equal_to_the_flat_keys_gives_the_same_response():
    p = validate("dem", FLAT, "materials.sand")
    table = legacy_rve_table(p, 2)
    a, b = _point(FLAT), _point({"rve": table})
    de = np.array([[-1e-3, 0.0, 0.0]])
    sa, ta = a.update(de)
    sb, tb = b.update(de)
    assert np.array_equal(sa, sb) and np.array_equal(ta, tb)


def test_an_rve_scene_is_placed_at_a_gauss_point_unchanged():
    """The tables of an RVE scene, given as [materials.X.rve], build the cell the scene builds."""
    from rve.scene import build_cell, load_rve_scene

    tables = {
        "grains": {"n": 10, "density": 2000.0, "sizes": {"kind": "uniform", "low": 1e-3, "high": 1.5e-3}},
        "contact": {"mu": 0.4, "stiffness_ratio": 500.0},
        "packing": {"pressure": 2e4, "compaction_mu": 0.2},
        "cell": {"steps_per_increment": 25},
    }
    scene = load_rve_scene({**tables, "rve": {"seed": 3}, "path": [{"kind": "biaxial", "strain": 0.01}]})
    ref, _ = build_cell(scene)
    m = _point({"rve": tables, "seed": 3})
    _same_state(m.cells[0], ref)
    assert m.knobs.steps_per_increment == 25


def test_flat_keys_beside_an_rve_table_are_refused_naming_the_key():
    with pytest.raises(
        SceneError,
        match=r"materials\.sand\.n_grains = 10; allowed: nothing when "
        r"materials\.sand\.rve is given \(set materials\.sand\.rve\.grains\.n\)",
    ):
        validate("dem", {"rve": {}, "n_grains": 10}, "materials.sand")


@pytest.mark.parametrize(
    "table, message",
    [
        ({"grains": {"n": 1}}, r"materials\.sand\.rve\.grains\.n = 1; allowed: an integer >= 2"),
        (
            {"grians": {}},
            r"materials\.sand\.rve\.grians: unknown table 'grians'; allowed tables here: grains",
        ),
        (
            {"contact": {"mu": -1.0}},
            r"materials\.sand\.rve\.contact\.mu = -1\.0; allowed: a finite number >= 0",
        ),
        ({"cell": {"tangent": "secant"}}, r"materials\.sand\.rve\.cell\.tangent = 'secant'"),
    ],
)
def test_a_bad_rve_table_names_its_field_under_the_material(table, message):
    with pytest.raises(SceneError, match=message):
        _point({"rve": table})


def test_a_preset_fills_an_rve_table_with_the_rve_scenes_expander():
    from femdem.presets import PRESETS
    from femdem.scene import expand_presets

    data = {
        "scene": {"preset": "fast"},
        "materials": {
            "sand": {"model": "dem", "rve": {"grains": {"n": 20}}},
            "loose": {"model": "dem", "rve": {}},
        },
    }
    out = expand_presets(data)
    fast = PRESETS["fast"]
    assert out["materials"]["sand"]["rve"]["grains"]["n"] == 20  # set by hand: kept
    assert out["materials"]["loose"]["rve"]["grains"]["n"] == fast["n_grains"]
    assert out["materials"]["loose"]["rve"]["cell"]["steps_per_increment"] == fast["steps_per_increment"]
    assert "n_grains" not in out["materials"]["loose"]  # no flat key added
    assert out["solver"]["rtol"] == fast["newton_rtol"]
