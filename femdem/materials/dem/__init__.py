"""The FE² ``dem`` material: one LS-DEM RVE (:class:`rve.cell.Cell`) per Gauss point.

- :mod:`.model`: :class:`DEMModel`, the registry entry (``model = "dem"``); it builds the
  region's cells and runs ``update`` / ``commit`` / ``rollback`` over its points;
- :mod:`.params`: its Param schema (``DEMModel.PARAMS``) and ``check_params``;
- :mod:`.point`: :class:`PointRecord`, one Gauss point's cell and its committed / trial record
  (responses, the strain the adaptive predictor applied, the peak friction angle);
- :mod:`.secant`: :class:`BroydenSecant`, a point's rank-1 secant tangent (``tangent_update``);
- :mod:`.adaptive`: :class:`AdaptivePredictor`, which points the committed tangent advances
  instead of DEM (``adaptive_strain``);
- :mod:`.snapshots`: VTU grain snapshots of the RVEs nearest to named points;
- :mod:`.state`: the checkpoint layout (``state_dict`` / ``load_state_dict``);
- :mod:`.rve_table`: the RVE as an :class:`rve.scene.spec.RVESpec`, from a ``[materials.X.rve]``
  table with the keys of an RVE scene or from the older flat keys (:data:`ALIASES`).

The RVEs are built by the RVE scenes' own builder (:func:`rve.scene.builder.build_cell`), so an
RVE that runs under ``femdem rve`` can be placed at a Gauss point.
"""

from .adaptive import AdaptivePredictor
from .model import DEMModel
from .point import PointRecord
from .rve_table import ALIASES, legacy_rve_table, rve_spec
from .secant import BroydenSecant

__all__ = [
    "DEMModel",
    "ALIASES",
    "legacy_rve_table",
    "rve_spec",
    "PointRecord",
    "BroydenSecant",
    "AdaptivePredictor",
]
