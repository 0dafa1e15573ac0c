"""rve.scene.spec: one RVE description read outside a scene, and built by rve.scene.build_cell."""

import numpy as np
import pytest

from rve.scene import SceneError, build_cell, read_rve_spec


def test_fields_are_named_under_the_callers_table():
    with pytest.raises(
        SceneError, match=r"materials\.m\.rve\.packing\.pressure = -1\.0; allowed: a finite number > 0"
    ):
        read_rve_spec({"packing": {"pressure": -1.0}}, 2, where="materials.m.rve")
    with pytest.raises(SceneError, match=r"^packing\.pressure = -1\.0"):
        read_rve_spec({"packing": {"pressure": -1.0}}, 2)
    with pytest.raises(
        SceneError, match=r"x\.path: unknown table 'path'; allowed tables here: grains, contact"
    ):
        read_rve_spec({"path": []}, 2, where="x")


def test_given_templates_build_the_cell_that_generate_and_consolidate_build():
    """The reference is the packing primitives called by hand with the same numbers."""
    from rve.contact import ContactLaw
    from rve.geometry import GrainTemplate, ellipse, pack_templates
    from rve.packing import PackingSpec, SizeDistribution, consolidate, generate

    tpl = GrainTemplate.from_levelset(ellipse(0.5, 0.35, cells_across=12), name="e")
    tables = {
        "grains": {"n": 8, "density": 1.0, "sizes": {"kind": "uniform", "low": 0.8, "high": 1.2}},
        "contact": {"law": "volumetric", "kn": 1e5, "mu": 0.5},
        "packing": {
            "pressure": 100.0,
            "initial_solid_fraction": 0.3,
            "shear_free": False,
            "stall_checks": 20,
        },
    }
    spec = read_rve_spec(tables, 2, seed=5, templates=[tpl])
    assert spec.packing["stall_checks"] == 20 and not spec.all_analytic
    cell, summ = build_cell(spec)
    law = ContactLaw("volumetric", kn=1e5, kt=1e5, mu=0.5, restitution=0.5)
    ps = PackingSpec(
        n=8, sizes=SizeDistribution("uniform", low=0.8, high=1.2), seed=5, initial_solid_fraction=0.3
    )
    ref = generate(pack_templates([tpl]), ps, law, density=1.0, local_damping=0.3)
    ref_summ = consolidate(ref, 100.0, compaction_mu=0.1, stall_checks=20)
    assert summ["steps"] == ref_summ["steps"]
    a, b = cell.state_arrays(), ref.state_arrays()
    for k in a:
        if k != "cell.strain":
            assert np.array_equal(np.asarray(a[k]), np.asarray(b[k])), k
    assert not np.any(cell.strain)


def test_given_templates_exclude_a_templates_table():
    with pytest.raises(
        SceneError, match=r"grains\.templates = .*; allowed: nothing when the templates are given"
    ):
        read_rve_spec({"grains": {"templates": [{"shape": "disc"}]}}, 2, templates=[object()])
