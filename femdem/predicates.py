"""Geometric predicates that select cells (regions) and boundary facets (BCs, reactions).

A predicate is evaluated on points ``x`` shaped (3, n) (DOLFINx convention; z = 0 in 2D) and
returns a boolean mask (n,). Named sides refer to the global bounding box of the mesh:

=========  ==========  ==========
 side       plane       axis
=========  ==========  ==========
 left       x = x_min   0
 right      x = x_max   0
 bottom     y = y_min   1
 top        y = y_max   1
 back       z = z_min   2   (3D)
 front      z = z_max   2   (3D)
 boundary   every exterior facet
=========  ==========  ==========

Tolerances are ``tol`` x (bounding-box diagonal); cells are tested at their midpoint, facets at
all their vertices. Scene form (``where = {...}``):

- ``{type = "all"}``
- ``{type = "box", min = [...], max = [...]}``                 min <= x <= max (per component)
- ``{type = "band", point = [...], normal = [...], width = w}``  |n.(x - p)| <= w / 2
- ``{type = "ball", center = [...], radius = r}``               |x - c| <= r
- ``{type = "halfspace", point = [...], normal = [...]}``       n.(x - p) >= 0
- ``{type = "plane", point = [...], normal = [...]}``           |n.(x - p)| <= tol (facets)
- ``{type = "side", name = "top"}``
- ``{type = "group", name = "footing"}``  a physical group of a gmsh ``.msh`` mesh (see
  :mod:`femdem.groups`): for regions a group of cells (the mesh's dimension), for boundary
  conditions and reactions a group of facets (one dimension less), for ``nodes = true`` any lower
  dimension. Selected by the mesh's tags, not by coordinates (no tolerance).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .validate import Table, fail

__all__ = ["SIDES", "side_axis", "Geometry", "Predicate", "parse_predicate", "side_predicate"]

#: name -> (axis, 0 for the min plane / 1 for the max plane)
SIDES = {"left": (0, 0), "right": (0, 1), "bottom": (1, 0), "top": (1, 1), "back": (2, 0), "front": (2, 1)}


def sides_for(dim: int) -> list[str]:
    return [s for s, (ax, _) in SIDES.items() if ax < dim]


def side_axis(name: str) -> int:
    return SIDES[name][0]


@dataclass(frozen=True)
class Geometry:
    """Global bounding box and absolute geometric tolerance."""

    lo: np.ndarray
    hi: np.ndarray
    tol: float

    @staticmethod
    def from_bbox(lo, hi, rel_tol: float = 1e-8) -> Geometry:
        lo = np.zeros(3) + np.pad(np.asarray(lo, float), (0, 3 - len(lo)))
        hi = np.zeros(3) + np.pad(np.asarray(hi, float), (0, 3 - len(hi)))
        diag = float(np.linalg.norm(hi - lo)) or 1.0
        return Geometry(lo, hi, rel_tol * diag)


def _pad3(v) -> np.ndarray:
    v = np.asarray(v, dtype=float)
    return np.pad(v, (0, 3 - v.size))


@dataclass(frozen=True)
class Predicate:
    kind: str
    params: dict = field(default_factory=dict)

    def __call__(self, x: np.ndarray, geo: Geometry) -> np.ndarray:
        x = np.asarray(x, dtype=float)
        n = x.shape[1]
        t = geo.tol
        p = self.params
        if self.kind == "all":
            return np.ones(n, dtype=bool)
        if self.kind == "boundary":  # meaningful for facets only (the caller restricts)
            return np.ones(n, dtype=bool)
        if self.kind == "side":
            ax, which = SIDES[p["name"]]
            plane = geo.hi[ax] if which else geo.lo[ax]
            return np.abs(x[ax] - plane) <= t
        if self.kind == "box":
            lo, hi = _pad3(p["min"]), _pad3(p["max"])
            d = len(p["min"])
            return np.all((x[:d] >= lo[:d, None] - t) & (x[:d] <= hi[:d, None] + t), axis=0)
        if self.kind in ("band", "halfspace", "plane"):
            pt, nrm = _pad3(p["point"]), _pad3(p["normal"])
            nrm = nrm / np.linalg.norm(nrm)
            s = nrm @ (x - pt[:, None])
            if self.kind == "band":
                return np.abs(s) <= 0.5 * p["width"] + t
            if self.kind == "halfspace":
                return s >= -t
            return np.abs(s) <= t
        if self.kind == "ball":
            c = _pad3(p["center"])
            return np.linalg.norm(x - c[:, None], axis=0) <= p["radius"] + t
        if self.kind == "group":
            raise ValueError(
                f"the group predicate {p['name']!r} selects mesh entities by their tags "
                "(femdem.meshing.cell_mask / locate_boundary_facets), not points"
            )
        raise ValueError(f"unknown predicate kind {self.kind!r}")  # pragma: no cover

    def describe(self) -> str:
        return self.kind if not self.params else f"{self.kind} {self.params}"


PREDICATE_KINDS = ("all", "box", "band", "ball", "halfspace", "plane", "side", "group")

#: what a selection is for -> the allowed dimensions of a group (dim: the mesh's dimension)
_GROUP_USES = {"cells": lambda d: (d,), "facets": lambda d: (d - 1,), "nodes": lambda d: tuple(range(d))}
_USE_WORDS = {"cells": "cells", "facets": "boundary facets", "nodes": "nodes"}


def side_predicate(name: str) -> Predicate:
    return Predicate("boundary") if name == "boundary" else Predicate("side", {"name": name})


def parse_group(
    field_name: str, name, dim: int, groups: dict | None, use: str, mesh_path: str | None = None
) -> dict:
    """Check a physical-group name for ``use`` ("cells", "facets" or "nodes"); returns the
    predicate's parameters. ``groups``: :func:`femdem.groups.physical_groups` of the mesh file."""
    from .groups import describe_groups

    dims = _GROUP_USES[use](dim)
    fit = sorted(g.name for g in (groups or {}).values() if g.dim in dims)
    where = f"mesh.path = {mesh_path!r}" if mesh_path else "the mesh"
    if not groups:
        raise fail(
            field_name,
            name,
            f"a physical group of the mesh, but {where} has no named physical groups "
            "(a group selection needs mesh.kind = 'file' with a gmsh .msh that names its groups)",
        )
    if not isinstance(name, str) or name not in groups or groups[name].dim not in dims:
        what = f"{'/'.join(f'{d}D' for d in dims)} {_USE_WORDS[use]}"
        got = f"; {name!r} is a {groups[name].dim}D group" if isinstance(name, str) and name in groups else ""
        raise fail(
            field_name,
            name,
            f"one of the physical groups of {what} in {where}: "
            f"{', '.join(map(repr, fit)) if fit else 'none'}{got} (the file's groups: "
            f"{describe_groups(groups)})",
        )
    g = groups[name]
    return {"name": g.name, "dim": g.dim, "tag": g.tag}


def parse_predicate(
    data,
    field_name: str,
    dim: int,
    groups: dict | None = None,
    use: str = "cells",
    mesh_path: str | None = None,
) -> Predicate:
    """Validate a ``where = {...}`` table (see module docstring) for a mesh of dimension ``dim``.

    ``groups`` (the mesh file's physical groups) and ``use`` ("cells", "facets", "nodes") check a
    ``group`` selection; ``mesh_path`` names the file in its messages."""
    t = Table(data, field_name)
    kind = t.string("type", choices=PREDICATE_KINDS)
    if kind == "group":
        name = t.raw("name", kind="string", allowed="the name of a physical group of the mesh file")
        prm = parse_group(t.field("name"), name, dim, groups, use, mesh_path)
        t.done()
        return Predicate("group", prm)
    if kind == "all":
        t.done()
        return Predicate("all")
    if kind == "side":
        name = t.string("name", choices=sides_for(dim) + ["boundary"])
        t.done()
        return side_predicate(name)
    if kind == "box":
        lo = t.vector("min", length=dim)
        hi = t.vector("max", length=dim)
        if any(a > b for a, b in zip(lo, hi)):
            raise fail(t.field("max"), hi, f"componentwise >= {t.field('min')} = {lo}")
        t.done()
        return Predicate("box", {"min": lo, "max": hi})
    if kind == "ball":
        c = t.vector("center", length=dim)
        r = t.number("radius", minimum=0.0, exclusive_min=True)
        t.done()
        return Predicate("ball", {"center": c, "radius": r})
    pt = t.vector("point", length=dim)
    nrm = t.vector("normal", length=dim)
    if float(np.linalg.norm(nrm)) == 0.0:
        raise fail(t.field("normal"), nrm, "a non-zero vector")
    prm = {"point": pt, "normal": nrm}
    if kind == "band":
        prm["width"] = t.number("width", minimum=0.0, exclusive_min=True)
    t.done()
    return Predicate(kind, prm)


def parse_side(field_name: str, value, dim: int, allow_boundary: bool = True) -> str:
    names = sides_for(dim) + (["boundary"] if allow_boundary else [])
    if not isinstance(value, str) or value not in names:
        raise fail(
            field_name,
            value,
            f"one of {', '.join(map(repr, names))} (named sides of the {dim}D bounding box)",
        )
    return value


__all__ += ["sides_for", "parse_side", "parse_group", "PREDICATE_KINDS"]
