"""The one RVE builder: an :class:`~rve.scene.spec.RVESpec` -> its template bank -> a consolidated cell.

:func:`build_bank` makes one template per ``[[grains.templates]]`` entry (a library entry is one
template per grain of the library); :func:`build_cell` generates the packing
(:func:`rve.packing.generate`), consolidates it isotropically to ``packing.pressure``
(:func:`rve.packing.consolidate`), releases its shear stresses (``packing.shear_free``) and
returns the cell with the spec's cell knobs and zero strain; its two halves, :func:`generate_cell`
(bank and random packing) and :func:`consolidate_cell` (the rest), are public for callers that
measure them apart (``benchmarks/bench_tradeoffs.py``). The RVE scenes
(:mod:`rve.scene.runner`), the FE² ``dem`` material (:mod:`femdem.materials.dem`) and the
trade-off benchmark build their cells with it. :func:`estimate_rve_scene` bounds the memory and
time of a run before any work.
"""

from __future__ import annotations

import dataclasses
import time

import numpy as np

from ..util.validation import SceneError
from .grain_specs import read_library, read_mask
from .spec import RVESpec

__all__ = [
    "build_bank",
    "build_cell",
    "generate_cell",
    "consolidate_cell",
    "release_shear",
    "estimate_rve_scene",
]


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


def build_bank(scene: RVESpec, levelset_dtype=None):
    """The template bank of a scene: :func:`rve.engine.disc_bank` when every grain is an analytic
    disc / sphere, else a :class:`rve.geometry.TemplateBank` of level-set templates (analytic
    ones as exact disc / sphere templates). ``levelset_dtype`` (None: as built, float64; or
    numpy.float32, half the grid memory): the storage of the level sets built here from a shape
    (``GrainTemplate.with_dtype``; the preset knob levelset_dtype, which is no scene key)."""
    from ..engine import disc_bank

    dim = scene.dim
    if scene.all_analytic:
        return disc_bank([0.5] * len(scene.templates), dim=dim)
    from ..geometry import GrainTemplate, disc_template, pack_templates, sphere_template

    temps, cache = [], {}
    for spec in scene.templates:
        try:
            if spec.shape == "template":  # built elsewhere (read_rve_spec's templates)
                t = spec.params["template"]
            elif spec.params.get("stored"):  # a library's own templates (nodes and mass as written)
                t = _stored_template(spec, cache)
            elif not spec.levelset:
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
                if levelset_dtype is not None:
                    t = t.with_dtype(levelset_dtype)
        except ValueError as exc:
            raise SceneError(f"{spec.where} (shape {spec.shape!r}): {exc}") from None
        temps.append(t)
    return pack_templates(temps)


def _stored_template(spec, cache):
    key = ("stored", spec.file)
    if key not in cache:
        from ..grains.library import load_library

        cache[key] = load_library(spec.file).templates
    return cache[key][spec.params["index"]]


def release_shear(cell, pk) -> int:
    """Periodic cell: servo every component (normal -pressure, shear 0) until within tolerance."""
    nv, dim, p = cell.nv, cell.dim, pk["pressure"]
    tgt = np.zeros(nv)
    tgt[:dim] = -p
    steps = 0
    while steps < pk["max_steps"]:
        r = cell.deform(np.zeros(nv), stress_target=tgt, steps=pk["check_every"])
        steps += pk["check_every"]
        if (
            np.max(np.abs(r.stress - tgt)) / p < pk["tol"]
            and r.indicators["unbalanced_force"] < pk["unbalanced_tol"]
        ):
            cell.sim.step(0, L=np.zeros((dim, dim)))
            return steps
    cell.sim.step(0, L=np.zeros((dim, dim)))
    raise RuntimeError(
        f"packing.shear_free: the shear stresses did not relax to zero in {pk['max_steps']} steps "
        f"(stress {np.round(r.stress, 6).tolist()}); raise packing.max_steps or set shear_free = false"
    )


def build_cell(spec: RVESpec, seed: int | None = None, *, bank=None, progress=None, timings=None):
    """The consolidated cell of ``spec`` (packing seed ``seed``, default ``spec.seed``) and the
    consolidation summary (steps, p, void ratio, ...): bank (:func:`build_bank`, or ``bank``
    when given), random packing, isotropic consolidation to ``packing.pressure``, shear release
    when ``packing.shear_free``; the cell has the spec's knobs and zero strain. ``progress(steps,
    response)`` is called while consolidating; ``timings`` (a dict) receives the seconds of the
    templates and of the packing."""
    t0 = time.perf_counter()
    if bank is None:
        bank = build_bank(spec)
    t1 = time.perf_counter()
    cell = generate_cell(spec, seed, bank)
    summary = consolidate_cell(cell, spec, progress=progress)
    if timings is not None:
        timings["templates"] = t1 - t0
        timings["packing"] = time.perf_counter() - t1
    return cell, summary


def generate_cell(spec: RVESpec, seed: int | None = None, bank=None):
    """The first half of :func:`build_cell`: the random packing of ``spec`` (seed ``seed``,
    default ``spec.seed``) in the bank ``bank`` (default :func:`build_bank`), not consolidated."""
    from ..packing import generate

    if bank is None:
        bank = build_bank(spec)
    sim_kw = {k: v for k, v in spec.engine.items() if v is not None}
    return generate(bank, spec.packing_spec(seed), spec.law, density=spec.density, mode=spec.mode, **sim_kw)


def consolidate_cell(cell, spec: RVESpec, progress=None) -> dict:
    """The second half of :func:`build_cell`: isotropic consolidation of ``cell`` (from
    :func:`generate_cell`) to ``packing.pressure``, shear release when ``packing.shear_free``,
    the spec's cell knobs and zero strain; returns the consolidation summary."""
    from ..packing import consolidate

    pk = spec.packing
    cell.knobs = dataclasses.replace(cell.knobs, servo_gain=pk["servo_gain"])
    summary = consolidate(
        cell,
        pk["pressure"],
        compaction_mu=pk["compaction_mu"],
        tol=pk["tol"],
        max_steps=pk["max_steps"],
        check_every=pk["check_every"],
        unbalanced_tol=pk["unbalanced_tol"],
        progress=progress,
        servo_gain=pk["servo_gain"],
        stall_checks=pk["stall_checks"],
    )
    if pk["shear_free"]:
        summary["steps"] += release_shear(cell, pk)
    cell.knobs = spec.knobs
    cell.strain[:] = 0.0
    return summary


def estimate_rve_scene(sc):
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
