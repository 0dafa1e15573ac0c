"""The RVE of a ``dem`` material as an :class:`rve.scene.spec.RVESpec`.

A ``rve`` table (``[materials.X.rve]``) has the keys of an RVE scene: its ``grains``, ``contact``,
``engine``, ``packing`` and ``cell`` tables (:mod:`rve.scene.spec`, docs/scenes.md). The older
flat keys (``n_grains``, ``d_min``, ``kn``, ``grains = "polygon"``, ...: :data:`ALIASES`) still
work: :func:`legacy_rve_table` translates them into such a table (they may not be mixed with one).
"""

from __future__ import annotations

__all__ = ["ALIASES", "legacy_rve_table", "rve_spec"]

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
    ca = p["cells_across"]
    if g == "disc":
        tpl = {"shape": "disc" if dim == 2 else "sphere"}
    elif g == "ellipse":
        b = 0.5 * p["aspect_ratio"]
        tpl = (
            {"shape": "ellipse", "a": 0.5, "b": b}
            if dim == 2
            else {"shape": "ellipsoid", "a": 0.5, "b": b, "c": b}
        )
        tpl["cells_across"] = ca
    elif g == "polygon":
        tpl = dict(_LEGACY_HEXAGON if dim == 2 else _LEGACY_TETRAHEDRON, cells_across=ca)
    else:
        tpl = {"shape": "library", "file": p["library"], "stored": True}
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


def rve_spec(p: dict, dim: int):
    """The :class:`rve.scene.spec.RVESpec` of validated parameters ``p`` (their ``rve`` table, or
    the table of their flat keys); messages name the fields under the material's table."""
    from rve.scene.spec import read_rve_spec

    where = p.get("_where", "materials.dem")
    if p.get("rve") is not None:
        return read_rve_spec(p["rve"], dim, seed=p["seed"], where=f"{where}.rve")
    return read_rve_spec(legacy_rve_table(p, dim), dim, seed=p["seed"], where=where)
