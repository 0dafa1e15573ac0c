"""The tracker: the requested diagnostics of one cell across its increments, and their checkpoints.

::

    tracker = DiagnosticsTracker(["friction_angle", "peak_sums", "dilation_angle"], dim=2)
    for k in range(n):
        cell.deform(de, stress_target=target)
        values = tracker.evaluate(cell)          # dict of floats

Only what the requested names need is computed: no contact list for ``void_ratio`` alone, no
closed-connected boundary unless a CCB-based name is requested, no grain displacement tracking
unless a kinematic name is requested. Rates use the tracker's previous evaluation; the first
evaluation is the reference and returns NaN for rates and kinematics. ``state_dict`` /
``load_state_dict`` carry everything the next evaluation needs (checkpoints). The names, their
outputs and conventions: docs/diagnostics.md.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import asdict

import numpy as np

from . import ccb as _ccb
from . import measures  # noqa: F401 - registers the built-in diagnostics
from .evaluation import Evaluation
from .knobs import DiagnosticKnobs
from .registry import REGISTRY, outputs_of
from .registry import names as registered_names

__all__ = ["STATE_VERSION", "DiagnosticsTracker"]

STATE_VERSION = 1


class DiagnosticsTracker:
    """Requested diagnostics of one cell across its increments (see the module text).

    names: iterable of registered names (``rve.diagnostics.NAMES`` and any registered since);
    dim: 2 or 3; knobs: :class:`DiagnosticKnobs`.
    """

    def __init__(self, names: Iterable[str], dim: int, knobs: DiagnosticKnobs | None = None):
        if isinstance(names, str):
            names = [names]
        names = list(dict.fromkeys(names))
        if dim not in (2, 3):
            raise ValueError(f"diagnostics.dim: {dim!r}; allowed: 2 or 3")
        for n in names:
            if n not in REGISTRY:
                raise ValueError(f"diagnostics: unknown name {n!r}; allowed: {', '.join(registered_names())}")
            if dim not in REGISTRY[n].dims:
                where = " and ".join(f"{d}D" for d in REGISTRY[n].dims)
                raise ValueError(
                    f"diagnostics: {n!r} is defined in {where} only; allowed in {dim}D: "
                    f"{', '.join(registered_names(dim))}"
                )
        self.names = tuple(names)
        self.dim = int(dim)
        self.knobs = knobs or DiagnosticKnobs()
        self.needs = (
            frozenset().union(*[REGISTRY[n].needs for n in self.names]) if self.names else frozenset()
        )
        self.outputs = outputs_of(self.names, self.dim)
        self.reset()

    def reset(self):
        """Forget the previous evaluations: the next one is a new reference."""
        self.n_evaluations = 0
        self._t_prev = None
        self._strain_prev = None
        self._eps_s = 0.0
        self._eps_v = 0.0
        self._prev = {}
        self._hist = {"eps_s": [], "eps_v": [], "phi": [], "e": []}
        self._cs_onset = -1
        self._xu = None
        self._xu_ref = None
        self._pos_prev = None
        self._h_prev = None
        self._th_prev = None
        self._loop = None

    # ------------------------------------------------------------------ kinematics
    def _kinematics_step_of(self, sim):
        def make():
            st = sim.state
            if self._pos_prev is None or self._pos_prev.shape != st.pos.shape:
                return None
            pos, h = st.pos, sim.cell.h
            if any(sim.cell.periodic):
                s1 = pos @ np.linalg.inv(h).T
                s0 = self._pos_prev @ np.linalg.inv(self._h_prev).T
                ds = s1 - s0
                for a, per in enumerate(sim.cell.periodic):
                    if per:
                        ds[:, a] -= np.round(ds[:, a])
                dx = (s0 + ds) @ h.T - self._pos_prev
            else:
                dx = pos - self._pos_prev
            dth = (st.orient[:, 0] - self._th_prev) if st.dim == 2 else np.zeros(st.n)
            return {"dx": dx, "dth": dth}

        return make

    def _commit_kinematics(self, ev):
        st = ev.sim.state
        k = ev.kin
        if k is None:
            self._xu = st.pos.copy()
            self._xu_ref = st.pos.copy()
        else:
            self._xu = self._xu + k["dx"]
        self._pos_prev = st.pos.copy()
        self._h_prev = ev.sim.cell.h.copy()
        self._th_prev = st.orient[:, 0].copy() if st.dim == 2 else np.zeros(st.n)

    # ------------------------------------------------------------------ evaluate
    def evaluate(self, cell, strain_increment=None, dt_macro=None) -> dict[str, float]:
        """Values of the requested diagnostics for the cell's current state.

        strain_increment (Voigt, engineering shear): the applied increment since the previous
        evaluation; None = the change of ``cell.strain``. dt_macro: the time the rates refer to;
        None = the DEM time elapsed since the previous evaluation. Call it once per converged
        increment (after ``commit`` in FE²), not for trial states.
        """
        if cell.sim.state.dim != self.dim:
            raise ValueError(
                f"diagnostics.evaluate: cell dimension {cell.sim.state.dim}, tracker's {self.dim}"
            )
        ev = Evaluation(self, cell, strain_increment, dt_macro)
        if "history" in self.needs:
            self._hist["eps_s"].append(ev.eps_s)
            self._hist["eps_v"].append(ev.eps_v)
            self._hist["phi"].append(ev.inv["friction_angle"])
            self._hist["e"].append(float(cell.void_ratio()))
        out = {}
        for n in self.names:
            vals = REGISTRY[n].fn(ev)
            for k in REGISTRY[n].outputs(self.dim):
                out[k] = float(vals[k])
        # ------------------------------------------------ commit the state for the next call
        eps_s, eps_v = ev.eps_s, ev.eps_v
        self._eps_s, self._eps_v = eps_s, eps_v
        self._t_prev = float(cell.sim.time)
        strain = getattr(cell, "strain", None)
        self._strain_prev = None if strain is None else np.asarray(strain, float).copy()
        if "kinematics" in self.needs:
            self._commit_kinematics(ev)
        if "ccb" in self.needs:
            loop = _ccb.from_cell(cell, window=self.knobs.ccb_window)
            self._loop = (
                None if loop is None else {"grains": loop.grains.copy(), "points": loop.points.copy()}
            )
        for k, v in out.items():
            if k.startswith("sum_"):
                self._prev[k] = v
        self.n_evaluations += 1
        return out

    # ------------------------------------------------------------------ checkpoints
    def state_dict(self) -> dict:
        """Plain data (numbers, lists, numpy arrays) for a checkpoint."""
        arr = {}
        for k in ("_xu", "_xu_ref", "_pos_prev", "_h_prev", "_th_prev", "_strain_prev"):
            v = getattr(self, k)
            if v is not None:
                arr[k[1:]] = np.asarray(v).copy()
        if self._loop is not None:
            arr["loop_grains"] = self._loop["grains"].copy()
            arr["loop_points"] = self._loop["points"].copy()
        return {
            "version": STATE_VERSION,
            "names": list(self.names),
            "dim": self.dim,
            "knobs": asdict(self.knobs),
            "n_evaluations": self.n_evaluations,
            "t_prev": self._t_prev,
            "eps_s": self._eps_s,
            "eps_v": self._eps_v,
            "prev": dict(self._prev),
            "history": {k: np.asarray(v, float) for k, v in self._hist.items()},
            "cs_onset": self._cs_onset,
            "arrays": arr,
        }

    def load_state_dict(self, d: dict):
        if d.get("version") != STATE_VERSION:
            raise ValueError(f"diagnostics state: version {d.get('version')!r}; allowed: {STATE_VERSION}")
        if tuple(d["names"]) != self.names or int(d["dim"]) != self.dim:
            raise ValueError(
                f"diagnostics state: names {tuple(d['names'])} / dim {d['dim']} differ from the "
                f"tracker's {self.names} / {self.dim}"
            )
        self.reset()
        self.knobs = DiagnosticKnobs(**d["knobs"])
        self.n_evaluations = int(d["n_evaluations"])
        self._t_prev = None if d["t_prev"] is None else float(d["t_prev"])
        self._eps_s, self._eps_v = float(d["eps_s"]), float(d["eps_v"])
        self._prev = {k: float(v) for k, v in d["prev"].items()}
        self._hist = {k: [float(x) for x in np.asarray(v)] for k, v in d["history"].items()}
        self._cs_onset = int(d["cs_onset"])
        a = d["arrays"]
        for k in ("xu", "xu_ref", "pos_prev", "h_prev", "th_prev", "strain_prev"):
            if k in a:
                setattr(self, "_" + k, np.array(a[k], float))
        if "loop_grains" in a:
            self._loop = {
                "grains": np.array(a["loop_grains"], np.int64),
                "points": np.array(a["loop_points"], float),
            }
