"""Named presets (fast, balanced, accurate) filled into a scene before it is read."""

from __future__ import annotations

from ..validate import fail

__all__ = ["DEM_PRESET_KNOBS", "expand_presets"]


#: preset knobs (rve.presets) that are parameters of the ``dem`` material-point model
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
    fills what the scene leaves unset: every knob can still be set by hand. It sets the ``dem``
    knobs of DEM_PRESET_KNOBS (a material with an ``rve`` table: that table, by the RVE scenes'
    expander ``rve.scene.schema.expand_rve_preset``) and ``solver.rtol`` (the preset's
    newton_rtol, :mod:`femdem.presets`).
    """
    import copy

    from rve.scene.schema import expand_rve_preset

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
            if isinstance(m.get("rve"), dict):  # an RVE table: the RVE scenes' expander
                m["rve"] = expand_rve_preset(m["rve"], name)
                continue
            knobs = apply_preset(name)
            for k in DEM_PRESET_KNOBS:
                m.setdefault(k, knobs[k])
    if scene_preset is not None:
        solver = out.setdefault("solver", {})
        if isinstance(solver, dict):
            solver.setdefault("rtol", apply_preset(scene_preset)["newton_rtol"])
    return out
