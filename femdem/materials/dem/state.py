"""The checkpoint state of a ``dem`` material (what ``state_dict`` returns; femdem/io stores it).

The layout is the one restart files have always had: ``p<k>`` the cell arrays of local point k
(:meth:`rve.cell.Cell.state_arrays`), ``pending`` (n_points, nv) the strain the adaptive predictor
applied that the cells have not seen, ``peak_phi`` (n_points) the peak mobilized friction angles,
and with ``tangent_update = "broyden"`` ``broyden`` (n_points, nv, nv) the committed secant
tangents. Only a committed state is stored.
"""

from __future__ import annotations

import numpy as np

__all__ = ["point_state", "state_dict", "load_state_dict"]


def point_state(pt, broyden: bool) -> dict:
    """The committed state of one point: its cell arrays, pending strain, peak friction angle and
    (Broyden) committed secant."""
    if pt.cell.in_trial:
        raise RuntimeError("DEMModel.state_dict: a trial is pending; commit or roll back first")
    out = {"cell": pt.cell.state_arrays(), "pending": np.array(pt.pending), "peak_phi": pt.peak_phi}
    if broyden:
        out["broyden"] = pt.secant.B_c.copy()
    return out


def state_dict(points, nv: int, broyden: bool, away: dict | None = None) -> dict:
    """The layout above; ``away``: {k: :func:`point_state`} of the points computed on another rank
    (femdem/materials/dem/balance.py), in place of the local records' stale ones."""
    n = len(points)
    away = away or {}
    states = [away[k] if k in away else point_state(pt, broyden) for k, pt in enumerate(points)]
    out = {f"p{k}": s["cell"] for k, s in enumerate(states)}
    out["pending"] = np.array([s["pending"] for s in states], dtype=float).reshape(n, nv)
    out["peak_phi"] = np.array([s["peak_phi"] for s in states], dtype=float).reshape(n)
    if broyden:
        out["broyden"] = np.array([s["broyden"] for s in states], dtype=float).reshape(n, nv, nv)
    return out


def load_state_dict(points, nv: int, broyden: bool, d: dict) -> None:
    n = len(points)
    npts = len([k for k in d if k.startswith("p") and k[1:].isdigit()])
    if npts != n:
        raise ValueError(f"state has {npts} points, expected {n}")
    pending = np.array(d["pending"]).reshape(n, nv)
    peak_phi = np.array(d["peak_phi"]).reshape(n)
    if broyden and "broyden" not in d:
        raise ValueError("state has no 'broyden' tangents but tangent_update = 'broyden'")
    for k, pt in enumerate(points):
        pt.load(d[f"p{k}"], pending[k], peak_phi[k])
    if broyden:
        B = np.array(d["broyden"], dtype=float).reshape(n, nv, nv)
        for k, pt in enumerate(points):
            pt.secant.load(B[k], pt.committed.stress)
