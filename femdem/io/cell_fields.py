"""The cell fields of an FE² state: the Voigt cell averages of the Gauss-point stress and strain
and of every diagnostic of the material models, on the rank's owned cells.

They are what the XDMF fields write (:mod:`femdem.io.fields`) and what the localization measures
read (:mod:`femdem.io.localization`). A cell average is sum_q w_q f_q / sum_q w_q over the cell's
Gauss points (w_q the point's weight times |det J|); a diagnostic a region's model does not give
is NaN on its cells. The diagnostic names are the union over all ranks (collective), so every
rank writes the same fields.
"""

from __future__ import annotations

import numpy as np

__all__ = ["cell_fields"]


def cell_fields(pb):
    """(stress, strain, diagnostics) of ``pb`` (an :class:`femdem.fe.problem.FE2Problem`):
    (cells, nv), (cells, nv) and {name: (cells,)} on the owned cells (collective)."""
    nv, nc, nqp = pb.nv, pb.n_cells, pb.nqp
    w = pb.qp_weights
    vol = np.where(pb.cell_volume > 0, pb.cell_volume, 1.0)
    sq = pb.sig.x.array.reshape(-1, nv)[pb.q_blocks]  # (cells, nqp, nv)
    stress = np.einsum("cq,cqv->cv", w, sq) / vol[:, None]
    eq = pb._eps_expr.eval(pb.msh, pb.owned_cells).reshape(nc, nqp, nv)
    strain = np.einsum("cq,cqv->cv", w, eq) / vol[:, None]
    local: dict[str, np.ndarray] = {}
    for r in pb.regions:
        d = r.model.diagnostics() or {}
        for key, val in d.items():
            val = np.asarray(val, dtype=float).reshape(-1)
            if val.size != r.n_points:
                raise ValueError(
                    f"region {r.name!r}: diagnostics()[{key!r}] has {val.size} values, expected {r.n_points}"
                )
            arr = local.setdefault(key, np.full(nc * nqp, np.nan))
            arr[r.local_points] = val
    names = sorted(set().union(*pb.comm.allgather(sorted(local))))
    diags = {}
    for key in names:
        arr = local.get(key, np.full(nc * nqp, np.nan)).reshape(nc, nqp)
        diags[key] = np.einsum("cq,cq->c", w, arr) / vol
    return stress, strain, diags
