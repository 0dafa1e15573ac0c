"""Boundary conditions of the macroscale problem and reaction probes.

- Dirichlet: prescribed displacement components on facets (named side or predicate) or on nodes
  (``nodes = true``); smooth platens prescribe the normal component only, rough platens every
  component; affine ``u = s (H x + c)`` (patch tests, homogeneous strain).
- Neumann: traction vectors ``t`` or normal pressure ``p`` (``t = -p n``, n the outward unit normal)
  on facets. The external virtual work is ``sum_k int_{Gamma_k} t_k . v ds``.
- Every value is scaled by its schedule ``s(lambda)`` of the global load factor.

Reactions: the force that the supports of a side exert on the body, ``F_i = sum_{a in side}
R_{a,i}(u)``, the unconstrained residual ``R = f_int - f_ext`` summed over the side's dofs of
component i (discrete virtual work with the test field that is e_i on the side, 0 elsewhere).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ._fenics import PETSc, fem, mesh, ufl
from .meshing import group_entities, locate_boundary_facets
from .predicates import SIDES, Geometry, Predicate, side_predicate
from .scene import COMPONENTS, BCSpec
from .validate import SceneError

__all__ = ["Boundary", "ReactionProbe", "check_bc_sizes", "MAX_BOUNDARY_STRAIN"]

#: largest prescribed displacement, as a fraction of the specimen's extent along it (or largest
#: affine gradient entry): beyond it small-strain elements invert, so it is an input error
MAX_BOUNDARY_STRAIN = 0.5


def check_bc_sizes(specs, geo: Geometry) -> None:
    """Refuse a prescribed displacement of half the specimen or more, at any load factor the
    schedule reaches (a -10 m platen on a 0.1 m specimen is a unit slip, not a test)."""
    ext = np.asarray(geo.hi) - np.asarray(geo.lo)
    for k, s in enumerate(specs):
        pts = s.schedule.points if s.schedule.kind == "table" else ((1.0, 1.0),)
        m = max(abs(p[1]) for p in pts)
        if s.kind in ("displacement", "platen"):
            for comp, val in s.values:
                size = float(ext[comp]) if comp < len(ext) else 0.0
                if size > 0 and abs(m * val) >= MAX_BOUNDARY_STRAIN * size:
                    key = "displacement" if s.kind == "platen" and comp == s.values[0][0] else "value"
                    raise SceneError(
                        f"bcs[{k}].{key} = {val!r}: {abs(m * val):.3g} at the schedule's largest "
                        "multiplier is "
                        f"{abs(m * val) / size:.3g} of the specimen's {size:.3g} along {'xyz'[comp]}; "
                        "allowed: "
                        f"|displacement| < {MAX_BOUNDARY_STRAIN:g} x the specimen size (small strain; "
                        "check the "
                        "sign and the units)"
                    )
        elif s.kind == "affine":
            big = max(abs(x) for row in s.gradient for x in row) * m
            if big >= MAX_BOUNDARY_STRAIN:
                raise SceneError(
                    f"bcs[{k}].gradient: largest entry {big:.3g} at the schedule's largest multiplier; "
                    f"allowed: entries < {MAX_BOUNDARY_STRAIN:g} (small strain)"
                )


@dataclass
class _Dirichlet:
    spec: BCSpec
    bcs: list
    constants: list = field(default_factory=list)  # (Constant, value) per component
    g: object = None  # affine: Function to scale
    g0: np.ndarray | None = None


@dataclass
class _Neumann:
    spec: BCSpec
    value: object  # fem.Constant (vector or scalar)
    form: object = None


class Boundary:
    """DOLFINx objects for the scene's BCs; ``set_load(lam)`` updates every prescribed value."""

    def __init__(self, V, specs: tuple[BCSpec, ...], geo: Geometry):
        self.V = V
        msh = V.mesh
        self.msh = msh
        dim = msh.geometry.dim
        fdim = msh.topology.dim - 1
        self.dirichlet: list[_Dirichlet] = []
        self.neumann: list[_Neumann] = []
        v = ufl.TestFunction(V)
        n = ufl.FacetNormal(msh)
        for k, s in enumerate(specs):
            where = f"bcs[{k}] ({s.kind} on {s.side if s.side else s.where.describe()})"
            if s.is_dirichlet and s.nodes:
                d = _Dirichlet(s, [])
                for comp, val in s.values:
                    if s.where.kind == "group":  # the nodes of a physical group's entities
                        edim, ents = group_entities(msh, s.where)
                        msh.topology.create_connectivity(edim, msh.topology.dim)
                        dofs = fem.locate_dofs_topological(V.sub(comp), edim, ents)
                    else:
                        Vc, _ = V.sub(comp).collapse()
                        dofs = fem.locate_dofs_geometrical((V.sub(comp), Vc), lambda x, s=s: s.where(x, geo))[
                            0
                        ]
                    self._check_nonempty(dofs, where, "nodes")
                    c = fem.Constant(msh, 0.0)
                    d.bcs.append(fem.dirichletbc(c, dofs, V.sub(comp)))
                    d.constants.append((c, val))
                self.dirichlet.append(d)
                continue
            facets = locate_boundary_facets(msh, s.facet_predicate, geo)
            self._check_nonempty(facets, where, "boundary facets")
            if s.kind in ("displacement", "platen"):
                d = _Dirichlet(s, [])
                for comp, val in s.values:
                    dofs = fem.locate_dofs_topological(V.sub(comp), fdim, facets)
                    c = fem.Constant(msh, 0.0)
                    d.bcs.append(fem.dirichletbc(c, dofs, V.sub(comp)))
                    d.constants.append((c, val))
                self.dirichlet.append(d)
            elif s.kind == "affine":
                H = np.array(s.gradient)
                c0 = np.array(s.offset)
                g = fem.Function(V)
                g.interpolate(lambda x, H=H, c0=c0: H @ x[:dim] + c0[:, None])
                dofs = fem.locate_dofs_topological(V, fdim, facets)
                self.dirichlet.append(_Dirichlet(s, [fem.dirichletbc(g, dofs)], g=g, g0=g.x.array.copy()))
            else:
                tags = mesh.meshtags(msh, fdim, np.sort(facets), 1)
                ds = ufl.Measure("ds", domain=msh, subdomain_data=tags, subdomain_id=1)
                if s.kind == "pressure":
                    p = fem.Constant(msh, PETSc.ScalarType(0.0))
                    form = fem.form(ufl.inner(-p * n, v) * ds)
                else:
                    p = fem.Constant(msh, np.zeros(dim, dtype=PETSc.ScalarType))
                    form = fem.form(ufl.inner(p, v) * ds)
                self.neumann.append(_Neumann(s, p, form))
        self.bcs = [bc for d in self.dirichlet for bc in d.bcs]

    def _check_nonempty(self, local, where, what):
        total = self.msh.comm.allreduce(int(len(local)))
        if total == 0:
            raise SceneError(f"{where} selects no {what}; check the side name / predicate and mesh.tolerance")

    def set_load(self, lam: float) -> None:
        for d in self.dirichlet:
            m = d.spec.schedule(lam)
            for c, val in d.constants:
                c.value = m * val
            if d.g is not None:
                d.g.x.array[:] = m * d.g0
        for nb in self.neumann:
            m = nb.spec.schedule(lam)
            if nb.spec.kind == "pressure":
                nb.value.value = m * nb.spec.pressure
            else:
                nb.value.value = m * np.asarray(nb.spec.traction)

    @property
    def has_neumann(self) -> bool:
        return bool(self.neumann)

    def assemble_external(self, b) -> None:
        """b <- f_ext (owned entries complete after the reverse scatter)."""
        with b.localForm() as lf:
            lf.set(0.0)
        for nb in self.neumann:
            fem.petsc.assemble_vector(b, nb.form)
        b.ghostUpdate(addv=PETSc.InsertMode.ADD, mode=PETSc.ScatterMode.REVERSE)

    def free_mask(self) -> np.ndarray:
        """Boolean mask over the owned (unrolled) dofs: True where no Dirichlet BC acts."""
        n = self.V.dofmap.index_map.size_local * self.V.dofmap.index_map_bs
        mask = np.ones(n, dtype=bool)
        for bc in self.bcs:
            dofs, _ = bc.dof_indices()
            dofs = dofs[dofs < n]
            mask[dofs] = False
        return mask


class ReactionProbe:
    """Force and mean displacement of one named side (or physical group of facets), per component."""

    def __init__(self, V, side: str, geo: Geometry):
        msh = V.mesh
        self.side = side
        fdim = msh.topology.dim - 1
        pred = (
            side_predicate(side)
            if side in SIDES or side == "boundary"
            else Predicate("group", {"name": side})
        )
        facets = locate_boundary_facets(msh, pred, geo)
        dim = msh.geometry.dim
        self.components = COMPONENTS[:dim]
        self.weights = []
        self.counts = []
        self._functions = []  # keep the Functions alive: their petsc_vec views their memory
        for c in range(dim):
            dofs = fem.locate_dofs_topological(V.sub(c), fdim, facets)
            w = fem.Function(V)
            w.x.array[dofs] = 1.0
            wv = w.x.petsc_vec
            self._functions.append(w)
            self.weights.append(wv)
            self.counts.append(wv.sum())
        if self.counts[0] == 0:
            raise SceneError(f"output.reactions: side {side!r} has no dofs")

    def measure(self, residual, u) -> tuple[list[float], list[float]]:
        """(forces F_i = w_i . R, mean displacements w_i . u / w_i . 1)."""
        uv = u.x.petsc_vec
        forces = [float(w.dot(residual)) for w in self.weights]
        disps = [float(w.dot(uv)) / cnt for w, cnt in zip(self.weights, self.counts)]
        return forces, disps
