"""Per-grain state, the periodic cell, the contact list and the disc/sphere template bank.

``State`` holds the per-grain arrays a simulation advances; ``PeriodicCell`` the cell matrix and
its velocity gradient; ``ContactSet`` the pairs in contact after a force evaluation;
``disc_bank`` a template bank of exact discs/spheres (no level sets).
"""

from __future__ import annotations

from dataclasses import dataclass, field, fields

import numpy as np

from ..template import TemplateBank
from .laws import ContactLaw


class OverlapError(RuntimeError):
    """Raised when an overlap exceeds the allowed bound (time step too large, loads too high)."""


@dataclass(frozen=True, eq=False)
class State:
    """Per-grain state arrays (n grains; dim 2 or 3).

    pos (n, dim) centroids; vel (n, dim) velocities (fluctuations about the cell's affine field);
    orient (n, 1) angle in 2D or (n, 4) unit quaternion (scalar first) in 3D, body -> world;
    omega (n, 1|3) angular velocity (world; relative to the spin of the cell's affine field, 0
    outside spinning cells); angmom (n, 3) the angular momentum of omega (world; 3D only, (n, 0)
    in 2D); template (n,) index into the bank; scale (n,) size factor of the template;
    density (n,); kn, kt, mu (n,) per-grain contact parameters (pairs combine them: harmonic
    mean of stiffnesses, min of frictions); dof_free (n, 3|6) bool, False = velocity prescribed.
    """

    pos: np.ndarray
    vel: np.ndarray
    orient: np.ndarray
    omega: np.ndarray
    angmom: np.ndarray
    template: np.ndarray
    scale: np.ndarray
    density: np.ndarray
    kn: np.ndarray
    kt: np.ndarray
    mu: np.ndarray
    dof_free: np.ndarray

    @property
    def n(self) -> int:
        return self.pos.shape[0]

    @property
    def dim(self) -> int:
        return self.pos.shape[1]

    @classmethod
    def create(
        cls,
        pos,
        template=None,
        scale=None,
        density=1.0,
        law: ContactLaw | None = None,
        orient=None,
        vel=None,
        omega=None,
    ):
        """A state at rest with every degree of freedom free; arrays copied."""
        pos = np.array(pos, dtype=np.float64)
        if pos.ndim != 2 or pos.shape[1] not in (2, 3):
            raise ValueError(f"state.pos: shape {pos.shape}; allowed: (n, 2) or (n, 3)")
        n, dim = pos.shape
        law = law or ContactLaw()
        rdim = 1 if dim == 2 else 3

        def arr(v, shape, dtype=np.float64, name=""):
            a = np.array(np.broadcast_to(np.asarray(v, dtype=dtype), shape), dtype=dtype)
            return a

        if orient is None:
            orient = np.zeros((n, 1)) if dim == 2 else np.tile([1.0, 0.0, 0.0, 0.0], (n, 1))
        orient = np.array(orient, dtype=np.float64).reshape(n, 1 if dim == 2 else 4)
        if dim == 3:
            nq = np.linalg.norm(orient, axis=1)
            if not np.all(nq > 0):
                raise ValueError("state.orient: zero quaternion; allowed: non-zero quaternions")
            orient /= nq[:, None]
        st = cls(
            pos=pos,
            vel=arr(0.0 if vel is None else vel, (n, dim)),
            orient=orient,
            omega=arr(0.0 if omega is None else omega, (n, rdim)),
            angmom=np.zeros((n, 3 if dim == 3 else 0)),
            template=arr(0 if template is None else template, (n,), np.int64),
            scale=arr(1.0 if scale is None else scale, (n,)),
            density=arr(density, (n,)),
            kn=arr(law.kn, (n,)),
            kt=arr(law.kt, (n,)),
            mu=arr(law.mu, (n,)),
            dof_free=np.ones((n, 3 if dim == 2 else 6), dtype=np.bool_),
        )
        for name in ("scale", "density", "kn", "kt"):
            v = getattr(st, name)
            if not np.all(np.isfinite(v) & (v > 0)):
                raise ValueError(
                    f"state.{name}: values {v[~(np.isfinite(v) & (v > 0))][:3]}; allowed: finite > 0"
                )
        if not np.all(np.isfinite(st.mu) & (st.mu >= 0)):
            raise ValueError("state.mu: negative or non-finite values; allowed: finite >= 0")
        return st

    def copy(self) -> State:
        return State(**{f.name: getattr(self, f.name).copy() for f in fields(self)})


@dataclass
class ContactSet:
    """Active grain-pair contacts after a force evaluation (one row per pair in contact).

    i, j: grains; branch (m, dim) = x_j + h S - x_i; force (m, dim) on j (on i: -force);
    normal (m, dim) from i to j; point (m, dim) force-weighted contact point; kn, kt (m,) normal
    and non-sliding tangential stiffness sums; n_nodes, n_sliding (m,) node contacts.
    """

    i: np.ndarray
    j: np.ndarray
    shift: np.ndarray
    branch: np.ndarray
    force: np.ndarray
    normal: np.ndarray
    point: np.ndarray
    kn: np.ndarray
    kt: np.ndarray
    n_nodes: np.ndarray
    n_sliding: np.ndarray

    @property
    def n(self) -> int:
        return self.i.shape[0]


@dataclass
class PeriodicCell:
    """Parallelepiped cell ``h`` (columns = cell vectors) with a velocity gradient ``L``.

    ``periodic`` per axis: False along an axis bounded by walls (then ``h`` there only serves the
    neighbour search and its column should span the walls).
    """

    h: np.ndarray
    L: np.ndarray | None = None
    periodic: tuple = field(default=None)

    def __post_init__(self):
        self.h = np.array(self.h, dtype=np.float64)
        dim = self.h.shape[0]
        if self.h.shape not in ((2, 2), (3, 3)):
            raise ValueError(f"cell.h: shape {self.h.shape}; allowed: (2, 2) or (3, 3)")
        if not np.linalg.det(self.h) > 0:
            raise ValueError("cell.h: determinant <= 0; allowed: a right-handed, non-degenerate cell")
        self.L = np.zeros((dim, dim)) if self.L is None else np.array(self.L, dtype=np.float64)
        if self.periodic is None:
            self.periodic = (True,) * dim
        self.periodic = tuple(bool(p) for p in self.periodic)
        if len(self.periodic) != dim:
            raise ValueError(f"cell.periodic: {self.periodic}; allowed: {dim} booleans")

    @property
    def dim(self) -> int:
        return self.h.shape[0]

    @property
    def volume(self) -> float:
        return float(np.linalg.det(self.h))


def disc_bank(radii, dim=2) -> TemplateBank:
    """A bank of exact discs (dim 2) or spheres (dim 3) of the given radii, with no level sets.

    Grains of such a bank always take the analytic fast path; use :mod:`rve.template` for
    level-set grains (including level-set discs).
    """
    r = np.atleast_1d(np.asarray(radii, dtype=np.float64))
    if not np.all(r > 0):
        raise ValueError(f"disc_bank.radii: {r}; allowed: > 0")
    nt = r.shape[0]
    if dim == 2:
        vol = np.pi * r**2
        inertia = np.zeros((nt, 3, 3))
        inertia[:, 0, 0] = 0.5 * vol * r**2
        inv = np.zeros((nt, 3, 3))
        inv[:, 0, 0] = 1.0 / inertia[:, 0, 0]
    else:
        vol = 4.0 / 3.0 * np.pi * r**3
        inertia = np.einsum("t,ij->tij", 0.4 * vol * r**2, np.eye(3))
        inv = np.einsum("t,ij->tij", 1.0 / (0.4 * vol * r**2), np.eye(3))
    return TemplateBank(
        dim=dim,
        templates=(),
        phi_flat=np.zeros(1),
        phi_offset=np.zeros(nt, np.int64),
        phi_shape=np.ones((nt, 3), np.int64) * 2,
        phi_origin=np.zeros((nt, 3)),
        phi_spacing=np.ones(nt),
        node_flat=np.zeros((1, dim)),
        node_weight_flat=np.zeros(1),
        node_offset=np.zeros(nt, np.int64),
        node_count=np.zeros(nt, np.int64),
        radius=r.copy(),
        volume=vol,
        inertia=inertia,
        inertia_inv=inv,
        is_disc=np.ones(nt, np.bool_),
        disc_radius=r.copy(),
    )
