"""Standalone RVE scenes (TOML): the schema, the run and what it writes.

    spec.py         RVESpec, read_rve_spec: the one RVE description (grains, contact, engine,
                    packing, cell), also read by the FE² dem material's [materials.X.rve] table
    schema.py       RVEScene (an RVESpec + name, path, outputs), load_rve_scene: every section
                    validated before any work
    grain_specs.py  the [grains] section: sizes, templates, image and clone-library files
    builder.py      the one builder: build_bank, build_cell (pack, consolidate), the cost estimate
    runner.py       run_rve_scene: pack, consolidate, follow the [[path]] stages, checkpoints
    outputs.py      the CSV time series, its columns and plots, JSON records
    restart.py      progress records and the checks of a restart
    vtu.py          VTU / PVD grain snapshots for ParaView

The ``[[path]]`` stages are the loading paths of :mod:`rve.loading`; keys and defaults:
docs/scenes.md; conventions and meanings: docs/rve_scenes.md.
"""

from ..loading import AXES, VOIGT_NAMES, StageSpec, stage_controls, stage_spin
from ..util.validation import MISSING as _MISSING  # noqa: F401 - the old private names
from ..util.validation import SceneError
from ..util.validation import TableReader as _Table  # noqa: F401
from ..util.validation import fail as _fail  # noqa: F401
from ..util.validation import is_number as _is_num  # noqa: F401
from ..util.validation import show as _show  # noqa: F401
from .builder import build_bank, build_cell
from .grain_specs import ALL_SHAPES, SHAPES, TemplateSpec, library_info, read_library, read_mask
from .runner import RunResult, run_rve_scene
from .schema import (
    KINDS,
    LAWS,
    SECTIONS,
    OutputSpec,
    RVEScene,
    expand_rve_preset,
    load_rve_scene,
    max_dt_safety,
)
from .spec import SPEC_SECTIONS, RVESpec, read_rve_spec

__all__ = [
    "ALL_SHAPES",
    "AXES",
    "KINDS",
    "LAWS",
    "SECTIONS",
    "SHAPES",
    "VOIGT_NAMES",
    "OutputSpec",
    "RVEScene",
    "RVESpec",
    "SPEC_SECTIONS",
    "RunResult",
    "SceneError",
    "StageSpec",
    "TemplateSpec",
    "build_bank",
    "build_cell",
    "expand_rve_preset",
    "library_info",
    "load_rve_scene",
    "max_dt_safety",
    "read_library",
    "read_mask",
    "read_rve_spec",
    "run_rve_scene",
    "stage_controls",
    "stage_spin",
]
