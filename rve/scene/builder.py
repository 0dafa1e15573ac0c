"""The grains of a scene: its template bank (analytic discs / spheres, or level sets), and its cost.

:func:`build_bank` makes one template per ``[[grains.templates]]`` entry (a library entry is one
template per grain of the library); :func:`estimate_rve_scene` bounds the memory and time of a run
before any work.
"""

from __future__ import annotations

import numpy as np

from ..util.validation import SceneError
from .grain_specs import read_library, read_mask
from .schema import RVEScene

__all__ = ["build_bank", "estimate_rve_scene"]


def _template_levelset(spec, dim, cache):
    from .. import geometry

    p, c = spec.params, spec.cells_across
    s = spec.shape
    if s == "disc":
        return geometry.disc(0.5, cells_across=c)
    if s == "sphere":
        return geometry.sphere(0.5, cells_across=c)
    if s == "ellipse":
        return geometry.ellipse(p["a"], p["b"], cells_across=c)
    if s == "ellipsoid":
        return geometry.ellipsoid(p["a"], p["b"], p["c"], cells_across=c)
    if s == "superellipse":
        return geometry.superellipse(p["a"], p["b"], p["n"], cells_across=c)
    if s == "superquadric":
        return geometry.superquadric(p["a"], p["b"], p["c"], p["e1"], p["e2"], cells_across=c)
    if s == "polygon":
        poly = (p["sides"], p["circumradius"]) if "sides" in p else np.array(p["vertices"])
        return geometry.rounded_polygon(poly, p["corner_radius"], cells_across=c)
    if s == "polyhedron":
        return geometry.rounded_polyhedron(np.array(p["vertices"]), p["corner_radius"], cells_across=c)
    if s == "image":
        mask = read_mask(spec.file, p["key"], p["label"])
        if not mask.any():
            raise ValueError(f"label {p['label']!r} selects no voxel")
        f = geometry.from_image if dim == 2 else geometry.from_voxels
        return f(mask, spacing=p["spacing"], smooth=p["smooth"])
    if s == "library":
        if spec.file not in cache:
            cache[spec.file] = read_library(spec.file)
        return cache[spec.file][p["index"]]
    raise ValueError(f"shape {s!r}")


def build_bank(scene: RVEScene):
    """The template bank of a scene: :func:`rve.engine.disc_bank` when every grain is an analytic
    disc / sphere, else a :class:`rve.geometry.TemplateBank` of level-set templates (analytic
    ones as exact disc / sphere templates)."""
    from ..engine import disc_bank

    dim = scene.dim
    if scene.all_analytic:
        return disc_bank([0.5] * len(scene.templates), dim=dim)
    from ..geometry import GrainTemplate, disc_template, pack_templates, sphere_template

    temps, cache = [], {}
    for spec in scene.templates:
        try:
            if not spec.levelset:
                make = disc_template if dim == 2 else sphere_template
                t = make(
                    0.5,
                    cells_across=spec.cells_across,
                    max_node_spacing_fraction=spec.node_spacing_fraction,
                    name=spec.name,
                )
            else:
                ls = _template_levelset(spec, dim, cache)
                t = GrainTemplate.from_levelset(
                    ls, max_node_spacing_fraction=spec.node_spacing_fraction, name=spec.name
                )
        except ValueError as exc:
            raise SceneError(f"{spec.where} (shape {spec.shape!r}): {exc}") from None
        temps.append(t)
    return pack_templates(temps)


def estimate_rve_scene(sc: RVEScene):
    """An :class:`rve.util.cost.Estimate` of a validated scene: memory of its grains and templates,
    time of its packing and loading path (grains x steps at the engine's measured rate)."""
    from ..util.cost import PACKING_STEPS, Estimate, rve_cost

    steps = min(sc.packing["max_steps"], PACKING_STEPS) + sum(
        s.increments * (s.steps_per_increment or sc.knobs.steps_per_increment) for s in sc.path
    )
    grids = sum(t.cells_across**sc.dim * 8.0 for t in sc.templates if t.levelset)
    b, sec = rve_cost(sc.dim, sc.n, steps, not sc.all_analytic, grids)
    kind = "level-set grains" if not sc.all_analytic else ("discs" if sc.dim == 2 else "spheres")
    return Estimate(b, sec, [f"{sc.n} {kind}, {len(sc.templates)} template(s), about {steps:.3g} DEM steps"])
