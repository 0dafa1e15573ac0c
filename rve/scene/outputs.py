"""What a scene run writes: the CSV time series and its columns, the plots, the JSON records.

``rve.csv``: one row after packing, then every ``output.every`` increments and at each stage end
(columns: :data:`BASE_COLUMNS`, the strain ``e_*`` and stress ``s_*`` Voigt components, then the
outputs of the requested diagnostics). ``axial_strain`` (compression positive) is along the axis
of the first stage whose loading path compresses an axis (else the last axis);
``volumetric_strain`` is ``-trace(e)`` (compression positive). Stresses are tension positive, p
and q from :func:`rve.homogenize.invariants` (p compression positive). The plots show q/p, the
volumetric strain and the mobilized friction angle against the axial strain.
"""

from __future__ import annotations

import csv as _csv
import dataclasses
import json
import math
import os
import warnings

import numpy as np

from ..loading import PATHS, VOIGT_NAMES
from ..util.files import StagedFile, atomic_write
from .schema import RVEScene

__all__ = [
    "BASE_COLUMNS",
    "TimeSeries",
    "columns_of",
    "row_of",
    "plot_axis",
    "write_plots",
    "scene_echo",
    "write_json",
]

BASE_COLUMNS = (
    "stage",
    "increment",
    "stage_increment",
    "steps",
    "time",
    "axial_strain",
    "volumetric_strain",
    "p",
    "q",
    "q_over_p",
    "friction_angle",
    "void_ratio",
    "coordination",
    "sliding_fraction",
    "n_contacts",
    "unbalanced_force",
    "kinetic_energy",
    "kinetic_to_elastic",
    "inertial_number",
)


def write_json(path, obj):
    """``obj`` as indented JSON at ``path``, atomically (numpy values and dataclasses as plain data)."""
    atomic_write(path, json.dumps(obj, indent=1, default=_json_default), what="a run record")


def _json_default(o):
    if isinstance(o, np.ndarray):
        return o.tolist()
    if isinstance(o, (np.floating, np.integer)):
        return o.item()
    if dataclasses.is_dataclass(o):
        return dataclasses.asdict(o)
    return str(o)


def scene_echo(scene: RVEScene) -> dict:
    """The validated scene as plain data, every default filled in (``scene.json``)."""
    d = {f.name: getattr(scene, f.name) for f in dataclasses.fields(scene) if f.name != "raw"}
    return json.loads(json.dumps(d, default=_json_default))


def plot_axis(scene: RVEScene) -> int:
    """The axis of the axial strain: that of the first stage whose path compresses an axis."""
    for st in scene.path:
        if PATHS[st.kind].axial:
            return st.axis
    return scene.dim - 1


def columns_of(scene: RVEScene, diag_outputs) -> list:
    """The CSV columns: base, strain and stress components, then the diagnostics' outputs."""
    names = VOIGT_NAMES[scene.dim]
    cols = list(BASE_COLUMNS) + [f"e_{c}" for c in names] + [f"s_{c}" for c in names]
    base = set(cols)
    for d in diag_outputs:
        cols.append(d if d not in base else f"diag_{d}")
    return cols


def _fmt(v) -> str:
    if isinstance(v, (int, np.integer)):
        return str(int(v))
    v = float(v)
    return repr(v) if math.isfinite(v) else ("nan" if math.isnan(v) else ("inf" if v > 0 else "-inf"))


class TimeSeries:
    """The CSV time series, written row by row (flushed, so it is whole up to the last row after a
    kill), mirrored in memory. A new series is written to a hidden file beside ``path`` that
    replaces ``path`` (the previous run's CSV) with its first row, and ``on_first`` runs then."""

    def __init__(self, path, columns, keep_rows=None, on_first=None):
        self.path, self.columns = path, columns
        self.on_first = on_first
        self.rows: list = []
        if keep_rows and path:
            try:
                with open(path, newline="") as fh:
                    r = list(_csv.reader(fh))
                if r and r[0] == columns and len(r) > keep_rows:
                    self.rows = [[float(x) for x in row] for row in r[1 : 1 + keep_rows]]
            except (OSError, ValueError):
                self.rows = []
            if not self.rows:
                warnings.warn(
                    f"restart: {path} does not hold the {keep_rows} rows recorded at the checkpoint; "
                    "the time series starts again at the checkpoint",
                    RuntimeWarning,
                    stacklevel=4,
                )
        self.file = None
        if path:
            self.file = StagedFile(path)
            self.writer = _csv.writer(self.file.fh)
            self.writer.writerow(columns)
            for row in self.rows:
                self.writer.writerow([_fmt(x) for x in row])
            self.file.fh.flush()
            if self.rows:
                self._publish()

    def _publish(self):
        if self.file is not None:
            self.file.publish()  # the open file keeps its rows coming
        if self.on_first is not None:
            self.on_first()
            self.on_first = None

    def add(self, values: dict):
        row = [values.get(c, math.nan) for c in self.columns]
        self.rows.append([float(x) for x in row])
        if self.file is not None:
            self.writer.writerow([_fmt(x) for x in row])
            self.file.fh.flush()
            self._publish()
        elif self.on_first is not None:
            self.on_first()
            self.on_first = None

    def close(self):
        if self.file is not None:  # without a row, the previous run's CSV stays
            self.file.close()

    def arrays(self) -> dict:
        a = np.array(self.rows, dtype=float).reshape(-1, len(self.columns))
        out = {c: a[:, k] for k, c in enumerate(self.columns)}
        for c in ("stage", "increment", "stage_increment", "steps", "n_contacts"):
            out[c] = out[c].astype(np.int64)
        return out


def row_of(cell, r, stage, inc, sinc, axis, names, diag) -> dict:
    """One CSV row (by column) of a cell's response ``r`` and the diagnostics' values ``diag``."""
    dim = cell.dim
    e = cell.strain
    d = r.diagnostics
    ind = r.indicators
    v = {
        "stage": stage,
        "increment": inc,
        "stage_increment": sinc,
        "steps": cell.sim.step_count,
        "time": cell.sim.time,
        "axial_strain": -e[axis],
        "volumetric_strain": -float(np.sum(e[:dim])),
        "p": d["p"],
        "q": d["q"],
        "q_over_p": d["q"] / d["p"] if d["p"] > 0 else math.nan,
        "friction_angle": d["friction_angle"],
        "void_ratio": d["void_ratio"],
        "coordination": d["coordination"],
        "sliding_fraction": d["sliding_fraction"],
        "n_contacts": d["n_contacts"],
        "unbalanced_force": ind["unbalanced_force"],
        "kinetic_energy": ind["kinetic_energy"],
        "kinetic_to_elastic": ind["kinetic_to_elastic"],
        "inertial_number": ind["inertial_number"],
    }
    for k, c in enumerate(names):
        v[f"e_{c}"] = e[k]
        v[f"s_{c}"] = r.stress[k]
    base = set(v)
    for k, val in (diag or {}).items():
        key = k if k not in base else f"diag_{k}"
        v[key] = float(val) if np.ndim(val) == 0 else math.nan
    return v


def write_plots(scene: RVEScene, cols: dict, out_dir: str) -> list:
    """The three PNG plots of a run's columns; their paths."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    if len(cols["stage"]) < 2:
        return []
    ea = 100.0 * cols["axial_strain"]
    stages = cols["stage"]
    bounds = [ea[k] for k in range(1, len(stages)) if stages[k] != stages[k - 1] and stages[k - 1] >= 0]
    axis_name = "xyz"[plot_axis(scene)]
    xlabel = f"axial strain $-\\varepsilon_{{{axis_name}{axis_name}}}$ (%)"
    out = []

    def fig(fname, series, ylabel, title):
        f = Figure(figsize=(6.0, 4.2), dpi=110)
        FigureCanvasAgg(f)
        ax = f.add_subplot(111)
        for y, lab in series:
            ax.plot(ea, y, marker=".", ms=3, lw=1.2, label=lab)
        for b in bounds:
            ax.axvline(b, color="0.7", lw=0.8, ls="--")
        ax.set_xlabel(xlabel)
        ax.set_ylabel(ylabel)
        ax.set_title(f"{scene.name}: {title}", fontsize=10)
        ax.grid(alpha=0.3)
        if len(series) > 1:
            ax.legend(fontsize=8)
        f.tight_layout()
        p = os.path.join(out_dir, fname)
        f.savefig(p)
        out.append(p)

    fig("stress_strain.png", [(cols["q_over_p"], "q/p")], "q / p", "stress ratio")
    fig(
        "volumetric_strain.png",
        [(100.0 * cols["volumetric_strain"], "volumetric")],
        "volumetric strain $-\\mathrm{tr}\\,\\varepsilon$ (%) (compression +)",
        "volumetric strain",
    )
    fig(
        "friction_angle.png",
        [(cols["friction_angle"], "mobilized")],
        "mobilized friction angle (deg)",
        "mobilized friction angle",
    )
    return out
