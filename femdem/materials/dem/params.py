"""The Param schema of the ``dem`` material (``DEMModel.PARAMS``) and its checks across parameters
(``DEMModel.check_params``); docs/scenes.md is generated from it."""

from __future__ import annotations

import dataclasses

from ..base import Param
from .rve_table import ALIASES

__all__ = ["PARAMS", "check_params"]


def _pos(v):
    return None if v > 0 else "a value > 0"


def _nonneg(v):
    return None if v >= 0 else "a value >= 0"


def _stiffness(v):
    return None if 0 < v <= 1e20 else "a stiffness > 0 and <= 1e20 (beyond it the time step underflows)"


def _frac(v):
    return None if 0 <= v < 1 else "a value in [0, 1)"


PARAMS = (
    Param(
        "rve",
        "any",
        default=None,
        doc="the RVE as the tables of an RVE scene (grains, contact, engine, packing, cell; "
        "keys and defaults as in an RVE scene); replaces the flat keys below it",
    ),
    Param(
        "n_grains",
        "int",
        default=64,
        check=lambda v: None if v >= 4 else "at least 4 grains",
        doc="grains per RVE",
    ),
    Param(
        "grains",
        "str",
        default="disc",
        choices=("disc", "ellipse", "polygon", "library"),
        doc="grain shape: exact discs/spheres (fast path), level-set ellipses/ellipsoids, "
        "rounded polygons/polyhedra, or clones from a library",
    ),
    Param(
        "aspect_ratio",
        "float",
        default=0.7,
        check=lambda v: None if 0.2 <= v <= 1 else "in [0.2, 1]",
        doc="minor/major axis of ellipse grains",
    ),
    Param("library", "str", default="", doc="clone-library file (grains = 'library')"),
    Param(
        "cells_across",
        "int",
        default=24,
        check=lambda v: None if v >= 4 else ">= 4",
        doc="level-set grid cells across a grain",
    ),
    Param("d_min", "float", default=0.8, check=_pos, doc="smallest grain diameter"),
    Param("d_max", "float", default=1.2, check=_pos, doc="largest grain diameter"),
    Param("density", "float", default=2650.0, check=_pos, doc="grain density"),
    Param("kn", "float", default=1.0e7, check=_stiffness, doc="normal contact stiffness", unit="N/m"),
    Param("kt", "float", default=1.0e7, check=_stiffness, doc="tangential contact stiffness", unit="N/m"),
    Param("mu", "float", default=0.5, check=_nonneg, doc="interparticle friction"),
    Param(
        "restitution",
        "float",
        default=0.5,
        check=lambda v: None if 0 < v <= 1 else "in (0, 1]",
        doc="normal restitution coefficient",
    ),
    Param(
        "pressure",
        "float",
        default=1.0e5,
        check=_pos,
        doc="consolidation pressure (compression positive): the RVEs' initial stress",
    ),
    Param(
        "compaction_mu",
        "float",
        default=0.1,
        check=_nonneg,
        doc="friction while consolidating (low = dense)",
    ),
    Param("local_damping", "float", default=0.3, check=_frac, doc="Cundall local damping"),
    Param(
        "dt_safety",
        "float",
        default=0.2,
        check=lambda v: None if 0 < v <= 1 else "in (0, 1]",
        doc="time step as a fraction of the critical one",
    ),
    Param(
        "steps_per_increment",
        "int",
        default=100,
        check=lambda v: None if v >= 1 else ">= 1",
        doc="DEM steps per strain increment",
    ),
    Param("relax", "bool", default=False, doc="relax each RVE to equilibrium after an increment"),
    Param("unbalanced_tol", "float", default=0.02, check=_pos, doc="relaxation tolerance"),
    Param(
        "tangent",
        "str",
        default="contact",
        choices=("contact", "contact_all", "perturbation"),
        doc="RVE tangent",
    ),
    Param(
        "variation",
        "str",
        default="none",
        choices=("none", "seed"),
        doc="'none': one packing copied to every point; 'seed': a packing per point",
    ),
    Param("seed", "int", default=0, doc="packing seed"),
    Param("packing_file", "str", default="", doc="start every RVE from this saved cell"),
    Param("diagnostics", "any", default=(), doc="extra rve.diagnostics names per point"),
    Param(
        "snapshot_points",
        "any",
        default=(),
        doc="points [[x, y(, z)], ...]: the RVE at the Gauss point nearest to each is written "
        "as VTU grain snapshots (ParaView) after every snapshot_every-th commit",
    ),
    Param(
        "snapshot_every",
        "int",
        default=1,
        check=lambda v: None if v >= 1 else ">= 1",
        doc="commits between RVE snapshots",
    ),
    Param("snapshot_dir", "str", default="results/rve_snapshots", doc="folder of the RVE snapshots"),
    Param(
        "adaptive_strain",
        "float",
        default=0.0,
        check=_nonneg,
        doc="adaptive option: a point whose pending strain (max |component|) stays below this "
        "and whose mobilized friction is below adaptive_friction_ratio x its peak so far "
        "is advanced with its committed tangent instead of DEM (0 = off)",
    ),
    Param(
        "adaptive_friction_ratio",
        "float",
        default=0.6,
        check=lambda v: None if 0 < v <= 1 else "in (0, 1]",
        doc="how far from failure a point must be to be advanced by its tangent",
    ),
    Param(
        "max_inertial_number",
        "float",
        default=1e-3,
        check=lambda v: None if 0 < v < 1 else "in (0, 1)",
        doc="quasi-static bound: an increment is applied over at least as many DEM steps as "
        "keep the inertial number I = rate d sqrt(rho / p) below this (large Newton "
        "iterates otherwise hit the packing like an impact)",
    ),
    Param(
        "threads",
        "int",
        default=1,
        check=lambda v: None if v >= 1 else "an integer >= 1",
        doc="threads over this rank's RVEs: the DEM runs of one update go to a pool of this "
        "many threads (femdem.materials.dem.batch), whose compiled steps run at once; the "
        "answers are the serial ones bit for bit whatever the count. With MPI, ranks x "
        "threads should not exceed the cores",
    ),
    Param(
        "tangent_update",
        "str",
        default="none",
        choices=("none", "broyden"),
        doc="'broyden': per point, a rank-1 secant (Broyden) correction of the tangent after "
        "every RVE run, from the change of strain and stress since the previous run, "
        "kept across steps; it makes the tangent agree with the RVE along the strains "
        "Newton explores (the contact tangent is an affine bound and stays stiff at the "
        "peak, where Newton then stalls)",
    ),
    Param(
        "rebalance_threshold",
        "float",
        default=0.2,
        check=_nonneg,
        doc="move RVEs between MPI ranks by their cost (DEM steps of the last load step) when the "
        "largest rank's exceeds (1 + this) x the mean; results do not change (0 = off)",
    ),
    Param(
        "broyden_min_strain",
        "float",
        default=1e-7,
        check=_pos,
        doc="smallest strain change (max |component|) used for a Broyden correction: below "
        "it the RVE's dynamic noise would dominate the secant",
    ),
)

# the flat keys say which rve key they stand for (docs/scenes.md)
PARAMS = tuple(
    dataclasses.replace(p, doc=f"{p.doc} (flat key: rve.{ALIASES[p.name]} without an rve table)")
    if p.name in ALIASES
    else p
    for p in PARAMS
)


def check_params(p: dict, where: str, given=()) -> None:
    """Checks across parameters, before any work (``where``: the scene table; ``given``: the
    keys the scene set). An ``rve`` table excludes the flat keys of :data:`ALIASES`."""
    import os

    from ...validate import fail

    p["_where"] = where
    if p["rve"] is not None:
        if not isinstance(p["rve"], dict):
            raise fail(
                f"{where}.rve",
                p["rve"],
                "a table of the RVE tables grains, contact, engine, packing, cell",
            )
        clash = sorted(k for k in given if k in ALIASES)
        if clash:
            k = clash[0]
            raise fail(
                f"{where}.{k}", p[k], f"nothing when {where}.rve is given (set {where}.rve.{ALIASES[k]})"
            )
    elif p["d_min"] > p["d_max"]:
        raise fail(f"{where}.d_min", p["d_min"], f"a diameter <= {where}.d_max = {p['d_max']:g}")
    if p["rve"] is None and p["grains"] == "library" and not os.path.isfile(p["library"]):
        raise fail(
            f"{where}.library",
            p["library"],
            "an existing clone-library file (femdem clone writes one) when grains = 'library'",
        )
    from rve.cell import CellKnobs

    cell = {} if p["rve"] is None else p["rve"].get("cell", {})
    cell = cell if isinstance(cell, dict) else {}  # a malformed cell table: the RVE reader says so
    tangent = p["tangent"] if p["rve"] is None else cell.get("tangent", CellKnobs.tangent)
    if tangent == "perturbation" and p["adaptive_strain"] > 0:
        # the predictor advances a point by its committed tangent, which the perturbation tangent
        # only has after a DEM trial (not at the start, not after a restart)
        raise fail(
            f"{where}.adaptive_strain",
            p["adaptive_strain"],
            "0 when the RVE tangent is 'perturbation' (the adaptive predictor needs the contact "
            "tangent: tangent = 'contact' or 'contact_all')",
        )
    if p["packing_file"] and not os.path.isfile(p["packing_file"]):
        raise fail(
            f"{where}.packing_file", p["packing_file"], "an existing file written by rve.cell.Cell.save"
        )
