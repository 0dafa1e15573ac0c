"""Physical groups of a gmsh ``.msh`` file, read without gmsh or DOLFINx (scene validation).

A gmsh mesh names parts of its domain with *physical groups*: a dimension (0 points, 1 curves,
2 surfaces, 3 volumes), an integer tag and a name. Scenes select regions (cells, groups of the
mesh's dimension) and boundary conditions (facets, groups of one dimension less; nodes, any lower
dimension) by such a name: ``where = {type = "group", name = "footing"}``. The names are checked
when the scene is read, so this module parses the ``$PhysicalNames`` section of the file itself
(ASCII in both the ASCII and the binary variants of MSH 2.2 and 4.1). The mesh and its tags are
read later by DOLFINx (:func:`femdem.meshing.build_mesh`, through ``dolfinx.io.gmsh``).
"""

from __future__ import annotations

import shlex
from dataclasses import dataclass

__all__ = ["PhysicalGroup", "physical_groups", "describe_groups"]

_DIM_WORD = {0: "points", 1: "curves", 2: "surfaces", 3: "volumes"}


@dataclass(frozen=True)
class PhysicalGroup:
    name: str
    dim: int
    tag: int


def physical_groups(path: str) -> dict[str, PhysicalGroup]:
    """The named physical groups of a gmsh ``.msh`` file (empty when it has none or is no .msh).

    Raises ValueError when the ``$PhysicalNames`` section is malformed or names one group twice.
    """
    if not str(path).lower().endswith(".msh"):
        return {}
    with open(path, "rb") as f:
        data = f.read()
    start = data.find(b"$PhysicalNames")
    if start < 0:
        return {}
    end = data.find(b"$EndPhysicalNames", start)
    if end < 0:
        raise ValueError("$PhysicalNames has no $EndPhysicalNames")
    try:
        lines = data[start:end].decode("utf-8").splitlines()[1:]
        n = int(lines[0].split()[0])
        out: dict[str, PhysicalGroup] = {}
        for line in lines[1 : 1 + n]:
            dim, tag, name = shlex.split(line)[:3]
            if name in out:
                raise ValueError(f"the physical name {name!r} is given to two groups")
            out[name] = PhysicalGroup(name, int(dim), int(tag))
    except (UnicodeDecodeError, IndexError, ValueError) as e:
        if isinstance(e, ValueError) and "two groups" in str(e):
            raise
        raise ValueError(f"$PhysicalNames section is malformed ({e})") from None
    return out


def describe_groups(groups: dict[str, PhysicalGroup]) -> str:
    """``'footing' (1D curves), 'soil' (2D surfaces)``; ``none`` when empty."""
    if not groups:
        return "none"
    return ", ".join(
        f"{g.name!r} ({g.dim}D {_DIM_WORD.get(g.dim, '')})".replace(" )", ")")
        for g in sorted(groups.values(), key=lambda g: (-g.dim, g.name))
    )
