"""femdem.materials.dem.rve_table: the flat keys as an RVE table, and one preset expander.

A preset reaches an RVE through one function, rve.presets.expand_rve_table: an RVE scene
(rve.scene.expand_rve_preset), a dem material's [materials.X.rve] table and its flat keys
(femdem.scene.expand_presets). The reference here is the RVE spec (rve.scene.spec.RVESpec) that
the RVE scene path builds from the same RVE written as scene tables; the flat keys' one
difference (the level-set node spacing, FLAT_NODE_SPACING_FRACTION) is checked by its value.
"""

import copy
import dataclasses

import pytest

from femdem.materials import validate
from femdem.materials.dem import legacy_rve_table, rve_spec
from femdem.materials.dem.rve_table import ALIASES, FLAT_NODE_SPACING_FRACTION, flat_preset_keys
from femdem.presets import PRESETS
from femdem.scene import DEM_PRESET_KNOBS, expand_presets
from rve.scene import load_rve_scene
from rve.scene.spec import RVESpec

#: flat keys that no preset fills (a preset fills the rest)
FLAT = {"kn": 1e6, "kt": 1e6, "mu": 0.4, "pressure": 1e4, "density": 1000.0, "d_min": 0.8, "d_max": 1.2}
#: the RVE-table keys (ALIASES' values) that a preset fills ("cell": the whole table)
PRESET_TABLE_KEYS = ("grains.n", "grains.templates[0].cells_across", "engine.dt_safety", "cell")


def _spec_fields(spec):
    """The RVESpec fields of ``spec`` (an RVEScene is an RVESpec plus more); a template's
    ``where`` (the scene field named in messages) is left out: it depends on where the table sits."""
    out = {f.name: getattr(spec, f.name) for f in dataclasses.fields(RVESpec)}
    out["templates"] = tuple(dataclasses.replace(t, where="") for t in spec.templates)
    return out


def _drop(table, dotted):
    """``table`` without the key ``dotted`` (a.b[0].c or a whole table)."""
    node, parts = table, dotted.replace("[", ".").replace("]", "").split(".")
    for k in parts[:-1]:
        node = node[int(k)] if isinstance(node, list) else node[k]
    node.pop(parts[-1])


def _flat_material(grains, name):
    """The dem params of the flat keys FLAT + ``grains`` with preset ``name`` filled by femdem's
    scene expander (as a scene's [materials.sand] would be read)."""
    m = {"model": "dem", "grains": grains, **FLAT}
    out = expand_presets({"scene": {"preset": name}, "materials": {"sand": m}})
    m = dict(out["materials"]["sand"])
    m.pop("model")
    return validate("dem", m, "materials.sand")


@pytest.mark.parametrize("grains", ["disc", "ellipse", "polygon"])
@pytest.mark.parametrize("name", list(PRESETS))
def test_a_preset_gives_the_same_rve_spec_through_the_rve_scene_and_the_dem_material(name, grains):
    # the RVE of the flat keys written as scene tables, without the keys a preset fills
    tables = legacy_rve_table(validate("dem", {"grains": grains, **FLAT}, "materials.sand"), 2)
    for key in PRESET_TABLE_KEYS:
        if key != "grains.templates[0].cells_across" or grains != "disc":
            _drop(tables, key)
    scene = load_rve_scene({**copy.deepcopy(tables), "rve": {"preset": name}})  # the RVE scene path
    flat = rve_spec(_flat_material(grains, name), 2)  # the dem material's flat keys
    mat = expand_presets({"scene": {"preset": name}, "materials": {"sand": {"model": "dem", "rve": tables}}})
    p = validate("dem", {"rve": mat["materials"]["sand"]["rve"]}, "materials.sand")
    table = rve_spec(p, 2)  # the dem material's rve table
    assert _spec_fields(flat) == _spec_fields(scene) == _spec_fields(table)
    knobs = PRESETS[name]
    assert scene.n == knobs["n_grains"] and scene.engine["dt_safety"] == knobs["dt_safety"]
    assert scene.knobs.steps_per_increment == knobs["steps_per_increment"]
    assert scene.knobs.unbalanced_tol == knobs["unbalanced_tol"] and scene.knobs.tangent == knobs["tangent"]
    if grains != "disc":
        (t,) = scene.templates
        assert t.cells_across == knobs["cells_across"]
        assert t.node_spacing_fraction == FLAT_NODE_SPACING_FRACTION  # the flat vocabulary's value


def test_an_rve_table_without_a_node_spacing_gets_the_presets_the_flat_keys_keep_theirs():
    """The one documented difference: 0.04 (every preset's max_node_spacing_fraction) for an
    rve table that leaves node_spacing_fraction unset, 0.08 for the flat keys."""
    assert FLAT_NODE_SPACING_FRACTION == 0.08
    for name, knobs in PRESETS.items():
        tpl = {"shape": "ellipse", "a": 0.5, "b": 0.35}
        d = {"grains": {"templates": [tpl]}, "rve": {"preset": name}}
        (t,) = load_rve_scene(d).templates
        assert t.node_spacing_fraction == knobs["max_node_spacing_fraction"] == 0.04
        (t,) = rve_spec(_flat_material("ellipse", name), 2).templates
        assert t.node_spacing_fraction == FLAT_NODE_SPACING_FRACTION


@pytest.mark.parametrize("name", list(PRESETS))
def test_flat_preset_keys_are_the_presets_knobs_under_their_flat_names(name):
    k = PRESETS[name]
    level_set = flat_preset_keys(name, "ellipse")
    assert set(level_set) == set(DEM_PRESET_KNOBS)  # what docs/scenes.md lists as preset-filled
    assert level_set == {key: k[key] for key in DEM_PRESET_KNOBS}
    # discs and library grains have no level-set template: no cells_across to fill
    for g in ("disc", "library"):
        assert flat_preset_keys(name, g) == {key: k[key] for key in DEM_PRESET_KNOBS if key != "cells_across"}


def test_a_preset_never_replaces_a_flat_key_set_by_hand():
    p = _flat_material("ellipse", "accurate")  # FLAT sets none of the preset's keys
    assert p["n_grains"] == PRESETS["accurate"]["n_grains"] == 128
    m = {"model": "dem", "grains": "ellipse", "n_grains": 9, "cells_across": 16, "relax": True}
    out = expand_presets({"scene": {"preset": "accurate"}, "materials": {"sand": m}})["materials"]["sand"]
    assert (out["n_grains"], out["cells_across"], out["relax"]) == (9, 16, True)
    assert out["steps_per_increment"] == PRESETS["accurate"]["steps_per_increment"]


@pytest.mark.parametrize("dim", [2, 3])
def test_legacy_table_holds_every_flat_key_at_its_alias(dim):
    """Each flat key's value sits at the rve-table key ALIASES names (values chosen distinct)."""
    flat = {
        "grains": "ellipse",
        "n_grains": 11,
        "aspect_ratio": 0.6,
        "cells_across": 18,
        "d_min": 0.7,
        "d_max": 1.3,
        "density": 1234.0,
        "kn": 2e6,
        "kt": 3e6,
        "mu": 0.45,
        "restitution": 0.55,
        "pressure": 2e4,
        "compaction_mu": 0.15,
        "local_damping": 0.25,
        "dt_safety": 0.15,
        "steps_per_increment": 33,
        "relax": True,
        "unbalanced_tol": 0.03,
        "tangent": "contact_all",
    }
    t = legacy_rve_table(validate("dem", flat, "materials.sand"), dim)
    (tpl,) = t["grains"]["templates"]
    assert tpl["shape"] == ("ellipse" if dim == 2 else "ellipsoid")
    assert tpl["b"] == pytest.approx(0.5 * 0.6) and tpl["a"] == 0.5  # minor / major = aspect_ratio
    assert tpl["cells_across"] == 18
    for key, alias in ALIASES.items():
        if key in ("grains", "aspect_ratio", "library", "cells_across"):
            continue
        section, field = alias.split(".", 1)
        node = t[section]
        for part in field.split(".")[:-1]:
            node = node[part]
        assert node[field.split(".")[-1]] == flat[key], key
    # the flat vocabulary's fixed choices: volumetric law for level-set grains, no shear release,
    # 0.55 x 0.45 (2D) / 0.3 (3D) initial solid fraction for bounding circles of non-round grains
    assert t["contact"]["law"] == "volumetric" and t["packing"]["shear_free"] is False
    assert t["packing"]["initial_solid_fraction"] == pytest.approx((0.45 if dim == 2 else 0.3) * 0.55)
