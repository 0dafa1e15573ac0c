"""The template bank: grain templates packed into flat read-only arrays for the numba kernels.

:func:`rve.geometry.levelset._bank_interp2` / ``_bank_interp3`` interpolate one template of a
bank; the contact kernels of :mod:`rve.engine` call them.
"""

from __future__ import annotations

import numbers
from dataclasses import dataclass

import numpy as np

from .levelset import _bank_eval2, _bank_eval3
from .template import GrainTemplate, _readonly

__all__ = ["TemplateBank", "pack_templates"]


@dataclass(frozen=True, eq=False)
class TemplateBank:
    """Templates packed into flat arrays for the numba kernels (all read-only).

    dim, templates; per template t (n_t of them):
    phi_flat (sum of grid sizes,) float64, or float32 if every template is float32: each phi
    raveled in C order and concatenated; phi_offset (n_t,) int64 start in phi_flat;
    phi_shape (n_t, 3) int64 (2D: third = 1); phi_origin (n_t, 3) float64 body-frame grid
    origin (2D: third = 0); phi_spacing (n_t,); node_flat (total nodes, dim);
    node_weight_flat (total nodes,); node_offset, node_count (n_t,) int64; radius, volume
    (n_t,); inertia, inertia_inv (n_t, 3, 3) (2D: [0, 0] = Izz resp. 1/Izz, rest 0);
    is_disc (n_t,) bool (kind disc / sphere); disc_radius (n_t,) (nan if not a disc).
    """

    dim: int
    templates: tuple
    phi_flat: np.ndarray
    phi_offset: np.ndarray
    phi_shape: np.ndarray
    phi_origin: np.ndarray
    phi_spacing: np.ndarray
    node_flat: np.ndarray
    node_weight_flat: np.ndarray
    node_offset: np.ndarray
    node_count: np.ndarray
    radius: np.ndarray
    volume: np.ndarray
    inertia: np.ndarray
    inertia_inv: np.ndarray
    is_disc: np.ndarray
    disc_radius: np.ndarray

    @property
    def n_templates(self) -> int:
        return len(self.templates)

    def evaluate(self, t, points) -> tuple[np.ndarray, np.ndarray]:
        """phi and grad phi of template t at body-frame points (n, dim) through the bank
        kernels (same values as ``templates[t].levelset.evaluate``)."""
        if isinstance(t, bool) or not isinstance(t, numbers.Integral) or not 0 <= t < self.n_templates:
            raise ValueError(f"t: {t!r}; allowed: an integer in [0, {self.n_templates})")
        pts = np.ascontiguousarray(points, dtype=np.float64).reshape(-1, self.dim)
        val = np.empty(len(pts))
        grad = np.empty((len(pts), self.dim))
        off = int(self.phi_offset[t])
        nx, ny, nz = (int(v) for v in self.phi_shape[t])
        o = self.phi_origin[t]
        g = float(self.phi_spacing[t])
        if self.dim == 2:
            _bank_eval2(self.phi_flat, off, nx, ny, o[0], o[1], g, pts, val, grad)
        else:
            _bank_eval3(self.phi_flat, off, nx, ny, nz, o[0], o[1], o[2], g, pts, val, grad)
        return val, grad


def pack_templates(templates) -> TemplateBank:
    """Pack grain templates (all of one dim) into a :class:`TemplateBank`."""
    temps = tuple(templates)
    if not temps:
        raise ValueError("templates: empty; allowed: at least one GrainTemplate")
    for i, t in enumerate(temps):
        if not isinstance(t, GrainTemplate):
            raise ValueError(f"templates[{i}]: {type(t).__name__}; allowed: GrainTemplate")
    dims = {t.dim for t in temps}
    if len(dims) != 1:
        raise ValueError(f"templates: mixed dims {sorted(dims)}; allowed: all 2D or all 3D")
    dim = dims.pop()
    n = len(temps)
    all32 = all(t.levelset.phi.dtype == np.float32 for t in temps)
    fdt = np.float32 if all32 else np.float64
    sizes = np.array([t.levelset.phi.size for t in temps], dtype=np.int64)
    phi_offset = np.concatenate([[0], np.cumsum(sizes)[:-1]]).astype(np.int64)
    phi_flat = np.concatenate([t.levelset.phi.ravel().astype(fdt) for t in temps])
    phi_shape = np.ones((n, 3), dtype=np.int64)
    phi_origin = np.zeros((n, 3))
    for i, t in enumerate(temps):
        phi_shape[i, :dim] = t.levelset.shape
        phi_origin[i, :dim] = t.levelset.origin
    counts = np.array([t.n_nodes for t in temps], dtype=np.int64)
    node_offset = np.concatenate([[0], np.cumsum(counts)[:-1]]).astype(np.int64)
    inertia = np.zeros((n, 3, 3))
    inertia_inv = np.zeros((n, 3, 3))
    for i, t in enumerate(temps):
        if dim == 2:
            inertia[i, 0, 0] = t.inertia[0, 0]
            inertia_inv[i, 0, 0] = 1.0 / t.inertia[0, 0]
        else:
            inertia[i] = t.inertia
            inertia_inv[i] = np.linalg.inv(t.inertia)
    arrays = dict(
        phi_flat=_readonly(phi_flat, fdt),
        phi_offset=_readonly(phi_offset, np.int64),
        phi_shape=_readonly(phi_shape, np.int64),
        phi_origin=_readonly(phi_origin),
        phi_spacing=_readonly([t.levelset.spacing for t in temps]),
        node_flat=_readonly(np.concatenate([t.nodes for t in temps])),
        node_weight_flat=_readonly(np.concatenate([t.node_weights for t in temps])),
        node_offset=_readonly(node_offset, np.int64),
        node_count=_readonly(counts, np.int64),
        radius=_readonly([t.radius for t in temps]),
        volume=_readonly([t.volume for t in temps]),
        inertia=_readonly(inertia),
        inertia_inv=_readonly(inertia_inv),
        is_disc=_readonly([t.kind in ("disc", "sphere") for t in temps], np.bool_),
        disc_radius=_readonly([t.disc_radius for t in temps]),
    )
    return TemplateBank(dim=dim, templates=temps, **arrays)
