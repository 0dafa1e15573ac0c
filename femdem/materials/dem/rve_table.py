"""The RVE of a ``dem`` material as an :class:`rve.scene.spec.RVESpec`.

A ``rve`` table (``[materials.X.rve]``) has the keys of an RVE scene: its ``grains``, ``contact``,
``engine``, ``packing`` and ``cell`` tables (:mod:`rve.scene.spec`, docs/scenes.md). The older
flat keys (``n_grains``, ``d_min``, ``kn``, ``grains = "polygon"``, ...: :data:`ALIASES`) still
work: :func:`legacy_rve_table` translates them into such a table (they may not be mixed with one).

Presets reach both through the one expander, :func:`rve.presets.expand_rve_table`: an ``rve``
table directly, the flat keys through the table of the flat vocabulary (:func:`flat_preset_keys`).
One knob differs, on purpose and by a named value: the flat vocabulary has no node-spacing key,
its level-set grains (ellipse, polygon) keep :data:`FLAT_NODE_SPACING_FRACTION` (0.08, the
template default) whatever the preset, where an ``rve`` table without ``node_spacing_fraction``
gets the preset's ``max_node_spacing_fraction`` (0.04 in every preset). Giving the flat keys the
preset's value would change the RVEs (and every number) of flat-key scenes run with a preset.
"""

from __future__ import annotations

__all__ = ["ALIASES", "FLAT_NODE_SPACING_FRACTION", "flat_preset_keys", "legacy_rve_table", "rve_spec"]

#: the flat keys of the older vocabulary -> the key of the ``rve`` table they stand for
ALIASES = {
    "n_grains": "grains.n",
    "grains": "grains.templates",
    "aspect_ratio": "grains.templates[0].b",
    "library": "grains.templates[0].file",
    "cells_across": "grains.templates[0].cells_across",
    "d_min": "grains.sizes.low",
    "d_max": "grains.sizes.high",
    "density": "grains.density",
    "kn": "contact.kn",
    "kt": "contact.kt",
    "mu": "contact.mu",
    "restitution": "contact.restitution",
    "pressure": "packing.pressure",
    "compaction_mu": "packing.compaction_mu",
    "local_damping": "engine.local_damping",
    "dt_safety": "engine.dt_safety",
    "steps_per_increment": "cell.steps_per_increment",
    "relax": "cell.relax",
    "unbalanced_tol": "cell.unbalanced_tol",
    "tangent": "cell.tangent",
}

#: surface-node spacing / equivalent diameter of the flat vocabulary's level-set grains (ellipse,
#: polygon): the template default (``rve.scene.grain_specs.TemplateSpec``), which no preset changes
#: (the flat keys have no node-spacing key; a preset's max_node_spacing_fraction fills ``rve``
#: tables only: see the module docstring)
FLAT_NODE_SPACING_FRACTION = 0.08

#: the RVE-table keys a preset fills that have no flat key (what flat_preset_keys leaves out)
_NOT_FLAT = ("grains.templates[0].node_spacing_fraction",)

#: the older vocabulary's grain shapes: a unit-diameter template per dimension
_LEGACY_HEXAGON = {"shape": "polygon", "sides": 6, "circumradius": 0.4, "corner_radius": 0.1}
_LEGACY_TETRAHEDRON = {
    "shape": "polyhedron",
    "corner_radius": 0.12,
    "vertices": [[0.35 * a for a in v] for v in ([1, 1, 1], [1, -1, -1], [-1, 1, -1], [-1, -1, 1])],
}


def legacy_rve_table(p: dict, dim: int) -> dict:
    """The ``rve`` table (RVE-scene keys) that the flat keys of :data:`ALIASES` in ``p`` describe:
    one template (exact discs / spheres, ellipses / ellipsoids of minor/major ``aspect_ratio``, a
    rounded hexagon / tetrahedron, or the templates stored in a clone library), uniform sizes in
    [d_min, d_max], the linear law for discs and the volumetric one otherwise, an initial solid
    fraction of 0.45 (2D) / 0.3 (3D) for discs and 0.55 times that for the bounding circles of
    other grains, no shear release."""
    g = p["grains"]
    tpl = _flat_template(g, dim, p["aspect_ratio"], p["library"])
    if g in ("ellipse", "polygon"):
        tpl["cells_across"] = p["cells_across"]
    return {
        "grains": {
            "n": p["n_grains"],
            "density": p["density"],
            "templates": [tpl],
            "sizes": {"kind": "uniform", "low": p["d_min"], "high": p["d_max"]},
        },
        "contact": {
            "law": "linear" if g == "disc" else "volumetric",
            "kn": p["kn"],
            "kt": p["kt"],
            "mu": p["mu"],
            "restitution": p["restitution"],
        },
        "engine": {"dt_safety": p["dt_safety"], "local_damping": p["local_damping"]},
        "packing": {
            "pressure": p["pressure"],
            "compaction_mu": p["compaction_mu"],
            "shear_free": False,
            "initial_solid_fraction": (0.45 if dim == 2 else 0.3) * (1.0 if g == "disc" else 0.55),
        },
        "cell": {
            "steps_per_increment": p["steps_per_increment"],
            "relax": p["relax"],
            "unbalanced_tol": p["unbalanced_tol"],
            "tangent": p["tangent"],
        },
    }


def _flat_template(g, dim, aspect_ratio=0.7, library=""):
    """The template of the flat key ``grains = g`` (no cells_across: the caller sets it)."""
    if g == "disc":
        return {"shape": "disc" if dim == 2 else "sphere"}
    if g == "ellipse":
        b = 0.5 * aspect_ratio
        tpl = (
            {"shape": "ellipse", "a": 0.5, "b": b}
            if dim == 2
            else {"shape": "ellipsoid", "a": 0.5, "b": b, "c": b}
        )
    elif g == "polygon":
        tpl = dict(_LEGACY_HEXAGON if dim == 2 else _LEGACY_TETRAHEDRON)
    else:
        return {"shape": "library", "file": library, "stored": True}
    tpl["node_spacing_fraction"] = FLAT_NODE_SPACING_FRACTION
    return tpl


def _leaves(d, prefix=""):
    """{dotted key (lists as [i]): value} of the scalars of a nested dict."""
    out = {}
    items = d.items() if isinstance(d, dict) else enumerate(d)
    for k, v in items:
        key = f"{prefix}[{k}]" if isinstance(d, list) else (f"{prefix}.{k}" if prefix else k)
        if isinstance(v, (dict, list)):
            out.update(_leaves(v, key))
        else:
            out[key] = v
    return out


def flat_preset_keys(name: str, grains="disc") -> dict:
    """The flat keys preset ``name`` gives a ``dem`` material whose flat key ``grains`` is
    ``grains``: the one expander (:func:`rve.presets.expand_rve_table`) fills the table of the
    flat vocabulary, and each key it filled goes back to its flat key (:data:`ALIASES`). The only
    filled key without a flat key is the level-set node spacing (:data:`FLAT_NODE_SPACING_FRACTION`
    is set in that table, so the expander leaves it). Unknown preset: ValueError."""
    from rve.presets import expand_rve_table

    shape = grains if grains in ("disc", "ellipse", "polygon", "library") else "disc"
    probe = {"grains": {"templates": [_flat_template(shape, 2)]}}
    given = _leaves(probe)
    filled = {k: v for k, v in _leaves(expand_rve_table(probe, name)).items() if k not in given}
    flat = {v: k for k, v in ALIASES.items()}
    lost = sorted(k for k in filled if k not in flat and k not in _NOT_FLAT)
    if lost:  # a new preset knob must get a flat key in ALIASES or be named in _NOT_FLAT
        raise RuntimeError(f"preset keys without a flat key (ALIASES) nor a place in _NOT_FLAT: {lost}")
    return {flat[k]: v for k, v in filled.items() if k in flat}


def rve_spec(p: dict, dim: int):
    """The :class:`rve.scene.spec.RVESpec` of validated parameters ``p`` (their ``rve`` table, or
    the table of their flat keys); messages name the fields under the material's table."""
    from rve.scene.spec import read_rve_spec

    where = p.get("_where", "materials.dem")
    if p.get("rve") is not None:
        return read_rve_spec(p["rve"], dim, seed=p["seed"], where=f"{where}.rve")
    return read_rve_spec(legacy_rve_table(p, dim), dim, seed=p["seed"], where=where)
