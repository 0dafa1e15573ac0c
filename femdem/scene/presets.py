"""Named presets (fast, balanced, accurate) filled into a scene before it is read."""

from __future__ import annotations

from ..validate import fail

__all__ = ["DEM_PRESET_KNOBS", "expand_presets"]


#: the flat keys of the ``dem`` material a preset fills (those of level-set grains; discs and
#: library grains have no cells_across to fill): the keys of
#: ``femdem.materials.dem.rve_table.flat_preset_keys`` for level-set grains (a test holds them
#: equal; tools/scene_reference.py marks these keys' rows of docs/scenes.md with the preset values)
DEM_PRESET_KNOBS = (
    "n_grains",
    "cells_across",
    "dt_safety",
    "steps_per_increment",
    "relax",
    "unbalanced_tol",
    "tangent",
)


def expand_presets(data: dict, preset: str | None = None) -> dict:
    """Fill knobs from a named preset (rve.presets: fast, balanced, accurate); a new dict.

    The preset comes from ``preset`` (the CLI's ``--preset``, which wins), else from
    ``scene.preset``; a ``dem`` material may name its own with ``preset = "..."``. A preset only
    fills what the scene leaves unset: every knob can still be set by hand. The RVE knobs are
    filled by the one preset expander, :func:`rve.presets.expand_rve_table`: a material's ``rve``
    table directly, its flat keys through the table of the flat vocabulary
    (:func:`femdem.materials.dem.rve_table.flat_preset_keys`: DEM_PRESET_KNOBS; the level-set
    node spacing, which has no flat key, stays at its flat value). ``solver.rtol`` gets the
    preset's newton_rtol (:mod:`femdem.presets`).
    """
    import copy

    from rve.presets import expand_rve_table

    from ..presets import PRESETS, apply_preset

    out = copy.deepcopy(data)
    meta = out.get("scene") if isinstance(out.get("scene"), dict) else None
    scene_preset = meta.pop("preset", None) if meta is not None else None
    if preset is not None:
        scene_preset = preset
    where = "--preset" if preset is not None else "scene.preset"
    if scene_preset is not None and scene_preset not in PRESETS:
        raise fail(where, scene_preset, f"one of {sorted(PRESETS)}")
    mats = out.get("materials")
    if isinstance(mats, dict):
        for mname, m in mats.items():
            if not isinstance(m, dict):
                continue
            own = m.pop("preset", None)
            if own is not None and own not in PRESETS:
                raise fail(f"materials.{mname}.preset", own, f"one of {sorted(PRESETS)}")
            name = own if own is not None else scene_preset
            if name is None or m.get("model") != "dem":
                if own is not None and m.get("model") != "dem":
                    raise fail(f"materials.{mname}.preset", own, "a preset on a 'dem' material only")
                continue
            if isinstance(m.get("rve"), dict):  # an RVE table: the RVE scenes' keys
                m["rve"] = expand_rve_table(m["rve"], name)
                continue
            from ..materials.dem.rve_table import flat_preset_keys

            for k, v in flat_preset_keys(name, m.get("grains", "disc")).items():
                m.setdefault(k, v)
    if scene_preset is not None:
        solver = out.setdefault("solver", {})
        if isinstance(solver, dict):
            solver.setdefault("rtol", apply_preset(scene_preset)["newton_rtol"])
    return out
