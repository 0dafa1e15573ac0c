"""The ``dem`` material-point model: one LS-DEM RVE (:class:`rve.cell.Cell`) per Gauss point.

Each of the region's owned points gets its own periodic cell, started from a consolidated
packing. ``update(de)`` restores the point's committed cell (if a trial is pending), applies the
strain increment through the cell's velocity gradient and returns the homogenized stress
(thesis Eq. 2.1) and the selected tangent; ``commit()`` keeps the trial cells, ``rollback()``
drops them. Every RVE is a deterministic function of its packing seed and the strain path, so
results do not depend on the number of MPI ranks.

Adaptive option (``adaptive_strain`` > 0): a point whose strain since its last DEM run stays
below that bound, and whose mobilized friction angle is below ``adaptive_friction_ratio`` x the
largest it has reached, is advanced with its committed tangent, sigma = sigma_c + D_c de,
without running DEM. The strain is kept as pending and applied to the cell at its next DEM run,
so the RVE never loses strain; the error of the linear prediction is bounded by the change of
the tangent over ``adaptive_strain`` (docs/tradeoffs.md measures it).

The RVE is described by a ``rve`` table (``[materials.X.rve]``) with the keys of an RVE scene:
its ``grains``, ``contact``, ``engine``, ``packing`` and ``cell`` tables (:mod:`rve.scene.spec`,
docs/scenes.md), built by the RVE scenes' own builder (:func:`rve.scene.builder.build_cell`); so
an RVE that runs under ``femdem rve`` can be placed at a Gauss point. The older flat keys
(``n_grains``, ``d_min``, ``kn``, ``grains = "polygon"``, ...: :data:`ALIASES`) still work: they
are translated into such a table (:func:`legacy_rve_table`) and may not be mixed with one.

Packings: ``variation = "none"`` consolidates one packing per rank (seed ``seed``) and copies it
to every point (cheap; every point starts identical); ``"seed"`` gives point ``g`` the seed
``seed + global_id(g)`` (independent packings, consolidated at start-up: expensive). A packing
can also come from a file written by :meth:`rve.cell.Cell.save` (``packing_file``), or from a
clone library (``grains = "library"``, ``library = path``).
"""

from __future__ import annotations

import dataclasses
import time

import numpy as np

from ..voigt import voigt_size
from .base import Param, PointContext

__all__ = ["DEMModel", "ALIASES", "legacy_rve_table"]

#: the flat keys of the older vocabulary -> the key of the ``rve`` table they stand for
ALIASES = {
    "n_grains": "grains.n", "grains": "grains.templates", "aspect_ratio": "grains.templates[0].b",
    "library": "grains.templates[0].file", "cells_across": "grains.templates[0].cells_across",
    "d_min": "grains.sizes.low", "d_max": "grains.sizes.high", "density": "grains.density",
    "kn": "contact.kn", "kt": "contact.kt", "mu": "contact.mu", "restitution": "contact.restitution",
    "pressure": "packing.pressure", "compaction_mu": "packing.compaction_mu",
    "local_damping": "engine.local_damping", "dt_safety": "engine.dt_safety",
    "steps_per_increment": "cell.steps_per_increment", "relax": "cell.relax",
    "unbalanced_tol": "cell.unbalanced_tol", "tangent": "cell.tangent",
}

#: the older vocabulary's grain shapes: a unit-diameter template per dimension
_LEGACY_HEXAGON = {"shape": "polygon", "sides": 6, "circumradius": 0.4, "corner_radius": 0.1}
_LEGACY_TETRAHEDRON = {"shape": "polyhedron", "corner_radius": 0.12,
                       "vertices": [[0.35 * a for a in v]
                                    for v in ([1, 1, 1], [1, -1, -1], [-1, 1, -1], [-1, -1, 1])]}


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
        tpl = ({"shape": "ellipse", "a": 0.5, "b": b} if dim == 2
               else {"shape": "ellipsoid", "a": 0.5, "b": b, "c": b})
        tpl["cells_across"] = ca
    elif g == "polygon":
        tpl = dict(_LEGACY_HEXAGON if dim == 2 else _LEGACY_TETRAHEDRON, cells_across=ca)
    else:
        tpl = {"shape": "library", "file": p["library"], "stored": True}
    return {
        "grains": {"n": p["n_grains"], "density": p["density"], "templates": [tpl],
                   "sizes": {"kind": "uniform", "low": p["d_min"], "high": p["d_max"]}},
        "contact": {"law": "linear" if g == "disc" else "volumetric", "kn": p["kn"], "kt": p["kt"],
                    "mu": p["mu"], "restitution": p["restitution"]},
        "engine": {"dt_safety": p["dt_safety"], "local_damping": p["local_damping"]},
        "packing": {"pressure": p["pressure"], "compaction_mu": p["compaction_mu"], "shear_free": False,
                    "initial_solid_fraction": (0.45 if dim == 2 else 0.3) * (1.0 if g == "disc" else 0.55)},
        "cell": {"steps_per_increment": p["steps_per_increment"], "relax": p["relax"],
                 "unbalanced_tol": p["unbalanced_tol"], "tangent": p["tangent"]},
    }


def rve_spec(p: dict, dim: int):
    """The :class:`rve.scene.spec.RVESpec` of validated parameters ``p`` (their ``rve`` table, or
    the table of their flat keys); messages name the fields under the material's table."""
    from rve.scene.spec import read_rve_spec

    where = p.get("_where", "materials.dem")
    if p.get("rve") is not None:
        return read_rve_spec(p["rve"], dim, seed=p["seed"], where=f"{where}.rve")
    return read_rve_spec(legacy_rve_table(p, dim), dim, seed=p["seed"], where=where)


def _min_op():
    from mpi4py import MPI

    return MPI.MIN


def _pos(v):
    return None if v > 0 else "a value > 0"


def _nonneg(v):
    return None if v >= 0 else "a value >= 0"


def _stiffness(v):
    return None if 0 < v <= 1e20 else "a stiffness > 0 and <= 1e20 (beyond it the time step underflows)"


def _frac(v):
    return None if 0 <= v < 1 else "a value in [0, 1)"


class DEMModel:
    """FE² material-point model backed by DEM RVEs (see module docstring)."""

    PARAMS = (
        Param("rve", "any", default=None,
              doc="the RVE as the tables of an RVE scene (grains, contact, engine, packing, cell; "
                  "keys and defaults as in an RVE scene); replaces the flat keys below it"),
        Param("n_grains", "int", default=64, check=lambda v: None if v >= 4 else "at least 4 grains",
              doc="grains per RVE"),
        Param("grains", "str", default="disc", choices=("disc", "ellipse", "polygon", "library"),
              doc="grain shape: exact discs/spheres (fast path), level-set ellipses/ellipsoids, "
                  "rounded polygons/polyhedra, or clones from a library"),
        Param("aspect_ratio", "float", default=0.7, check=lambda v: None if 0.2 <= v <= 1 else "in [0.2, 1]",
              doc="minor/major axis of ellipse grains"),
        Param("library", "str", default="", doc="clone-library file (grains = 'library')"),
        Param("cells_across", "int", default=24, check=lambda v: None if v >= 4 else ">= 4",
              doc="level-set grid cells across a grain"),
        Param("d_min", "float", default=0.8, check=_pos, doc="smallest grain diameter"),
        Param("d_max", "float", default=1.2, check=_pos, doc="largest grain diameter"),
        Param("density", "float", default=2650.0, check=_pos, doc="grain density"),
        Param("kn", "float", default=1.0e7, check=_stiffness, doc="normal contact stiffness", unit="N/m"),
        Param("kt", "float", default=1.0e7, check=_stiffness, doc="tangential contact stiffness", unit="N/m"),
        Param("mu", "float", default=0.5, check=_nonneg, doc="interparticle friction"),
        Param("restitution", "float", default=0.5, check=lambda v: None if 0 < v <= 1 else "in (0, 1]",
              doc="normal restitution coefficient"),
        Param("pressure", "float", default=1.0e5, check=_pos,
              doc="consolidation pressure (compression positive): the RVEs' initial stress"),
        Param("compaction_mu", "float", default=0.1, check=_nonneg,
              doc="friction while consolidating (low = dense)"),
        Param("local_damping", "float", default=0.3, check=_frac, doc="Cundall local damping"),
        Param("dt_safety", "float", default=0.2, check=lambda v: None if 0 < v <= 1 else "in (0, 1]",
              doc="time step as a fraction of the critical one"),
        Param("steps_per_increment", "int", default=100, check=lambda v: None if v >= 1 else ">= 1",
              doc="DEM steps per strain increment"),
        Param("relax", "bool", default=False, doc="relax each RVE to equilibrium after an increment"),
        Param("unbalanced_tol", "float", default=0.02, check=_pos, doc="relaxation tolerance"),
        Param("tangent", "str", default="contact", choices=("contact", "contact_all", "perturbation"),
              doc="RVE tangent"),
        Param("variation", "str", default="none", choices=("none", "seed"),
              doc="'none': one packing copied to every point; 'seed': a packing per point"),
        Param("seed", "int", default=0, doc="packing seed"),
        Param("packing_file", "str", default="", doc="start every RVE from this saved cell"),
        Param("diagnostics", "any", default=(), doc="extra rve.diagnostics names per point"),
        Param("snapshot_points", "any", default=(),
              doc="points [[x, y(, z)], ...]: the RVE at the Gauss point nearest to each is written "
                  "as VTU grain snapshots (ParaView) after every snapshot_every-th commit"),
        Param("snapshot_every", "int", default=1, check=lambda v: None if v >= 1 else ">= 1",
              doc="commits between RVE snapshots"),
        Param("snapshot_dir", "str", default="results/rve_snapshots", doc="folder of the RVE snapshots"),
        Param("adaptive_strain", "float", default=0.0, check=_nonneg,
              doc="adaptive option: a point whose pending strain (max |component|) stays below this "
                  "and whose mobilized friction is below adaptive_friction_ratio x its peak so far "
                  "is advanced with its committed tangent instead of DEM (0 = off)"),
        Param("adaptive_friction_ratio", "float", default=0.6,
              check=lambda v: None if 0 < v <= 1 else "in (0, 1]",
              doc="how far from failure a point must be to be advanced by its tangent"),
        Param("max_inertial_number", "float", default=1e-3,
              check=lambda v: None if 0 < v < 1 else "in (0, 1)",
              doc="quasi-static bound: an increment is applied over at least as many DEM steps as "
                  "keep the inertial number I = rate d sqrt(rho / p) below this (large Newton "
                  "iterates otherwise hit the packing like an impact)"),
        Param("tangent_update", "str", default="none", choices=("none", "broyden"),
              doc="'broyden': per point, a rank-1 secant (Broyden) correction of the tangent after "
                  "every RVE run, from the change of strain and stress since the previous run, "
                  "kept across steps; it makes the tangent agree with the RVE along the strains "
                  "Newton explores (the contact tangent is an affine bound and stays stiff at the "
                  "peak, where Newton then stalls)"),
        Param("broyden_min_strain", "float", default=1e-7, check=_pos,
              doc="smallest strain change (max |component|) used for a Broyden correction: below "
                  "it the RVE's dynamic noise would dominate the secant"),
    )

    # the flat keys say which rve key they stand for (docs/scenes.md)
    PARAMS = tuple(dataclasses.replace(p, doc=f"{p.doc} (flat key: rve.{ALIASES[p.name]} without an "
                                                 "rve table)") if p.name in ALIASES else p for p in PARAMS)

    @staticmethod
    def check_params(p: dict, where: str, given=()) -> None:
        """Checks across parameters, before any work (``where``: the scene table; ``given``: the
        keys the scene set). An ``rve`` table excludes the flat keys of :data:`ALIASES`."""
        import os

        from ..validate import fail

        p["_where"] = where
        if p["rve"] is not None:
            if not isinstance(p["rve"], dict):
                raise fail(f"{where}.rve", p["rve"],
                           "a table of the RVE tables grains, contact, engine, packing, cell")
            clash = sorted(k for k in given if k in ALIASES)
            if clash:
                k = clash[0]
                raise fail(f"{where}.{k}", p[k],
                           f"nothing when {where}.rve is given (set {where}.rve.{ALIASES[k]})")
        elif p["d_min"] > p["d_max"]:
            raise fail(f"{where}.d_min", p["d_min"], f"a diameter <= {where}.d_max = {p['d_max']:g}")
        if p["rve"] is None and p["grains"] == "library" and not os.path.isfile(p["library"]):
            raise fail(f"{where}.library", p["library"], "an existing clone-library file (femdem clone writes one) "
                       "when grains = 'library'")
        if p["packing_file"] and not os.path.isfile(p["packing_file"]):
            raise fail(f"{where}.packing_file", p["packing_file"], "an existing file written by rve.cell.Cell.save")

    def __init__(self, dim: int, n_points: int, context: PointContext | None = None, **params):
        from rve.cell import Cell

        self.dim = int(dim)
        self.n_points = int(n_points)
        self.nv = voigt_size(self.dim)
        self.params = dict(params)
        self.context = context or PointContext.empty()
        p = self.params
        self.params.setdefault("rve", None)
        self.spec = rve_spec(p, self.dim)
        self.knobs = self.spec.knobs
        t0 = time.perf_counter()
        self.cells: list[Cell] = []
        if self.n_points:
            if p["packing_file"]:
                base = Cell.load(p["packing_file"])
                base.knobs = self.knobs
                self.cells = [base.clone() for _ in range(self.n_points)]
            elif p["variation"] == "none":
                base = self._consolidated(p["seed"])
                self.cells = [base.clone() for _ in range(self.n_points)]
            else:
                gids = np.asarray(self.context.global_ids, dtype=np.int64)
                self.cells = [self._consolidated(p["seed"] + int(g)) for g in gids]
        self.setup_seconds = time.perf_counter() - t0
        for c in self.cells:
            c.commit()
        self._trial = np.zeros(self.n_points, dtype=bool)
        self._committed_resp = [c.response() for c in self.cells]
        self._trial_resp = list(self._committed_resp)
        self.dem_steps = 0
        self.last_error = ""      # the last RVE failure (an OverlapError answered with NaN)
        self.rve_updates = 0
        self.tangent_updates = 0
        # adaptive option: strain applied by the tangent since the cell last ran (not yet seen by it)
        self.pending = np.zeros((self.n_points, self.nv))
        self._trial_pending = self.pending.copy()
        self._trial_predicted = np.zeros(self.n_points, dtype=bool)
        self._peak_phi = np.array([max(r.diagnostics["friction_angle"], 1e-12) for r in self._committed_resp])
        self._commits = 0
        # Broyden secant tangents: committed matrices and the last (strain, stress) pair seen in
        # the current step (strain measured from the committed state)
        self._broyden = p["tangent_update"] == "broyden"
        if self._broyden:
            self._B_c = np.array([r.tangent for r in self._committed_resp], dtype=float).reshape(
                self.n_points, self.nv, self.nv)
            self._B = self._B_c.copy()
            self._restart_secants()
        self._snap = self._snapshot_owners()
        if p["diagnostics"]:
            from rve.diagnostics import DiagnosticsTracker

            self._trackers = [DiagnosticsTracker(list(p["diagnostics"]), self.dim) for _ in self.cells]
        else:
            self._trackers = []

    # -------------------------------------------------------------- snapshots
    def _snapshot_owners(self) -> list:
        """(local point, tag) for every named point whose nearest Gauss point is on this rank.

        The nearest point over all ranks wins; ties go to the smaller global id, so the choice
        does not depend on the partition."""
        pts = self.params["snapshot_points"]
        if not pts:
            return []
        comm = self.context.comm
        out = []
        coords = np.asarray(self.context.coords, dtype=float).reshape(-1, 3)
        gids = np.asarray(self.context.global_ids, dtype=np.int64)
        for t, p in enumerate(pts):
            p3 = np.zeros(3)
            p3[: len(p)] = p
            if coords.shape[0] and coords.shape[0] == self.n_points:
                d = np.linalg.norm(coords - p3, axis=1)
                k = int(np.lexsort((gids, d))[0])
                key = (float(d[k]), int(gids[k]))
            else:
                k, key = -1, (np.inf, -1)
            best = comm.allreduce(key, op=_min_op()) if comm is not None else key
            if k >= 0 and key == best:
                out.append((k, f"p{t}_gp{gids[k]}"))
        return out

    def _write_snapshots(self):
        if not self._snap or self._commits % self.params["snapshot_every"]:
            return
        import os

        from rve.vtk import write_grains_vtu

        os.makedirs(self.params["snapshot_dir"], exist_ok=True)
        for k, tag in self._snap:
            write_grains_vtu(os.path.join(self.params["snapshot_dir"], f"rve_{tag}_{self._commits:05d}.vtu"),
                             self.cells[k].sim)

    # -------------------------------------------------------------- packing
    def _consolidated(self, seed: int):
        from rve.scene.builder import build_cell

        return build_cell(self.spec, seed)[0]

    # -------------------------------------------------------------- contract
    def update(self, strain_increment):
        from rve.engine import OverlapError
        from rve.neighbors import CellTooSmallError

        de = np.asarray(strain_increment, dtype=float)
        if de.shape != (self.n_points, self.nv):
            raise ValueError(f"strain_increment has shape {de.shape}, expected {(self.n_points, self.nv)}")
        stress = np.empty((self.n_points, self.nv))
        tangent = np.empty((self.n_points, self.nv, self.nv))
        adapt = self.params["adaptive_strain"]
        for k, cell in enumerate(self.cells):
            total = self.pending[k] + de[k]
            self._trial_predicted[k] = False
            if not np.any(total):
                if self._trial[k]:
                    cell.rollback()
                    self._trial[k] = False
                r = self._committed_resp[k]
            elif adapt > 0 and np.max(np.abs(total)) < adapt and self._far_from_failure(k):
                # advanced by the committed tangent; the cell sees the strain at its next DEM run
                if self._trial[k]:
                    cell.rollback()
                    self._trial[k] = False
                rc = self._committed_resp[k]
                stress[k] = rc.stress + rc.tangent @ total
                tangent[k] = rc.tangent
                self._trial_pending[k] = total
                self._trial_predicted[k] = True
                self.tangent_updates += 1
                continue
            else:
                try:  # the cell rolls its pending trial back, bounds the rate, probes the tangent
                    r = cell.trial(total, pressure=self._committed_resp[k].diagnostics["p"],
                                   max_inertial_number=self.params["max_inertial_number"])
                except (OverlapError, CellTooSmallError) as err:
                    # an iterate too large for the packing: a non-finite answer makes the solver
                    # cut the step (the cell is restored by rollback)
                    self._trial[k] = True
                    self.last_error = f"point {k}: {err}"
                    stress[k] = np.nan
                    tangent[k] = np.nan
                    continue
                self.dem_steps += r.steps + r.indicators.get("probe_steps", 0)  # probes are DEM work too
                self._trial[k] = True
                self.rve_updates += 1
            self._trial_resp[k] = r
            stress[k] = r.stress
            tangent[k] = r.tangent if r.tangent is not None else self._committed_tangent(k)
            if self._broyden:
                tangent[k] = self._secant(k, total, stress[k])
        return stress, tangent

    def _steps_for(self, k, de) -> int:
        """DEM steps for point k's increment de (:meth:`rve.cell.Cell.steps_for`)."""
        return self.cells[k].steps_for(de, self._committed_resp[k].diagnostics["p"],
                                       self.params["max_inertial_number"])

    def _restart_secants(self):
        """The secant pairs of a new step start at the committed state (zero strain)."""
        self._last_de = np.zeros((self.n_points, self.nv))
        self._last_sig = np.array([r.stress for r in self._committed_resp], dtype=float).reshape(
            self.n_points, self.nv)

    def _secant(self, k, de, sig):
        """Broyden's rank-1 update of point k's tangent with the last strain/stress change."""
        s = de - self._last_de[k]
        if np.max(np.abs(s)) >= self.params["broyden_min_strain"]:
            B = self._B[k]
            B += np.outer(sig - self._last_sig[k] - B @ s, s) / (s @ s)
            self._last_de[k] = de
            self._last_sig[k] = sig
        return self._B[k].copy()

    def _far_from_failure(self, k) -> bool:
        r = self._committed_resp[k]
        return r.diagnostics["friction_angle"] < self.params["adaptive_friction_ratio"] * self._peak_phi[k] \
            or r.diagnostics["friction_angle"] < 1.0

    def _committed_tangent(self, k):
        r = self.cells[k].response(tangent="contact")
        return r.tangent

    def commit(self):
        for k, cell in enumerate(self.cells):
            if self._trial_predicted[k]:
                self.pending[k] = self._trial_pending[k]
                self._trial_predicted[k] = False
            elif self._trial[k]:
                cell.commit()
                self._committed_resp[k] = self._trial_resp[k]
                self._trial[k] = False
                self.pending[k] = 0.0
                self._peak_phi[k] = max(self._peak_phi[k], self._trial_resp[k].diagnostics["friction_angle"])
        if self._broyden:
            self._B_c[:] = self._B
            self._restart_secants()
        for t, cell in zip(self._trackers, self.cells):
            t.evaluate(cell)
        self._commits += 1
        self._write_snapshots()

    def rollback(self):
        self._trial_predicted[:] = False
        if self._broyden:
            self._B[:] = self._B_c
            self._restart_secants()
        for k, cell in enumerate(self.cells):
            if self._trial[k]:
                cell.rollback()
                self._trial[k] = False

    def state_dict(self):
        out = {}
        for k, cell in enumerate(self.cells):
            if self._trial[k]:
                raise RuntimeError("DEMModel.state_dict: a trial is pending; commit or roll back first")
            out[f"p{k}"] = cell.state_arrays()
        out["pending"] = self.pending.copy()
        out["peak_phi"] = self._peak_phi.copy()
        if self._broyden:
            out["broyden"] = self._B_c.copy()
        return out

    def load_state_dict(self, d):
        npts = len([k for k in d if k.startswith("p") and k[1:].isdigit()])
        if npts != self.n_points:
            raise ValueError(f"state has {npts} points, expected {self.n_points}")
        self.pending = np.array(d["pending"]).reshape(self.n_points, self.nv)
        self._peak_phi = np.array(d["peak_phi"]).reshape(self.n_points)
        self._trial_predicted[:] = False
        for k, cell in enumerate(self.cells):
            cell.load_state_arrays(d[f"p{k}"])
            cell.commit()
            self._committed_resp[k] = cell.response()
            self._trial[k] = False
        if self._broyden:
            if "broyden" not in d:
                raise ValueError("state has no 'broyden' tangents but tangent_update = 'broyden'")
            self._B_c = np.array(d["broyden"], dtype=float).reshape(self.n_points, self.nv, self.nv)
            self._B = self._B_c.copy()
            self._restart_secants()

    def diagnostics(self):
        keys = ("void_ratio", "coordination", "friction_angle", "sliding_fraction", "p", "q")
        out = {("rve_" + k): np.array([r.diagnostics[k] for r in self._committed_resp], dtype=float)
               for k in keys}
        out["rve_unbalanced"] = np.array([r.indicators["unbalanced_force"] for r in self._committed_resp])
        for t_idx, t in enumerate(self._trackers):
            for name, v in getattr(t, "last", {}).items():
                out.setdefault("rve_" + name, np.full(self.n_points, np.nan))[t_idx] = v
        return out
