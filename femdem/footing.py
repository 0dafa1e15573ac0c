"""The strip footing: its gmsh mesh, the classical bearing capacity and the lower bound.

Plane strain, the symmetric half of a strip footing of width B = 2 b on a weightless frictional
soil under a surcharge q (scenes/fe2_footing.toml, examples/fe2_footing.py). The soil is the
rectangle 0 <= x <= W, -D <= y <= 0; the footing is the segment 0 <= x <= b of the surface.

Mesh (:func:`footing_mesh`, gmsh, no DOLFINx): triangles, size ``h_fine`` at the footing's edge
(x = b, y = 0), growing linearly with the distance to ``h_coarse``, and physical groups

    soil (2D cells), footing (y = 0, x <= b), surface (y = 0, x >= b), symmetry (x = 0),
    far_side (x = W), bottom (y = -D)

Bearing capacity (c, q, gamma: cohesion, surcharge, unit weight; B the full width)::

    q_u = c N_c + q N_q + 1/2 gamma B N_gamma
    N_q = exp(pi tan phi) tan^2(pi/4 + phi/2)      Prandtl (1921), Reissner (1924)
    N_c = (N_q - 1) cot phi  (2 + pi at phi = 0)   Prandtl (1921)
    N_gamma = 2 (N_q + 1) tan phi                  Vesic (1973)
            = (N_q - 1) tan(1.4 phi)               Meyerhof (1963)
            = 1.5 (N_q - 1) tan phi                Hansen (1970)

Lower bound (docs/localization.md, "Strip footing", derives it): a statically admissible stress
field of two zones, separated by the vertical stress discontinuity x = b, that nowhere exceeds
the Mohr-Coulomb criterion with friction angle phi (c = 0, weightless):

    q_LB = K_p^2 q,        K_p = (1 + sin phi) / (1 - sin phi)

For a non-associated soil (dilation angle psi < phi, as a DEM packing) the bound theorems hold
with the reduced friction angle of Davis (1968): tan phi* = sin phi cos psi / (1 - sin phi sin psi)
(:func:`davis_friction_angle`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

__all__ = [
    "FootingGeometry",
    "footing_mesh",
    "N_q",
    "N_c",
    "N_gamma",
    "bearing_capacity",
    "passive_coefficient",
    "lower_bound_pressure",
    "davis_friction_angle",
    "GROUPS",
]

#: the physical groups of :func:`footing_mesh`
GROUPS = ("soil", "footing", "surface", "symmetry", "far_side", "bottom")


# ------------------------------------------------------------------------------------------------
# classical bearing capacity (angles in degrees)
def N_q(phi_deg: float) -> float:
    """Prandtl (1921) / Reissner (1924): exp(pi tan phi) tan^2(45 deg + phi / 2)."""
    t = math.radians(phi_deg)
    return math.exp(math.pi * math.tan(t)) * math.tan(math.pi / 4 + t / 2) ** 2


def N_c(phi_deg: float) -> float:
    """Prandtl (1921): (N_q - 1) cot phi; 2 + pi for phi = 0 (its limit)."""
    if abs(phi_deg) < 1e-9:
        return 2.0 + math.pi
    return (N_q(phi_deg) - 1.0) / math.tan(math.radians(phi_deg))


def N_gamma(phi_deg: float, method: str = "vesic") -> float:
    """Vesic (1973) 2 (N_q + 1) tan phi; Meyerhof (1963) (N_q - 1) tan 1.4 phi; Hansen (1970)
    1.5 (N_q - 1) tan phi."""
    t = math.radians(phi_deg)
    nq = N_q(phi_deg)
    if method == "vesic":
        return 2.0 * (nq + 1.0) * math.tan(t)
    if method == "meyerhof":
        return (nq - 1.0) * math.tan(1.4 * t)
    if method == "hansen":
        return 1.5 * (nq - 1.0) * math.tan(t)
    raise ValueError(f"method = {method!r}: expected 'vesic', 'meyerhof' or 'hansen'")


def bearing_capacity(
    phi_deg: float, q: float = 0.0, c: float = 0.0, gamma: float = 0.0, B: float = 0.0, n_gamma: str = "vesic"
) -> float:
    """q_u = c N_c + q N_q + 1/2 gamma B N_gamma (Terzaghi's superposition; strip, central load)."""
    return c * N_c(phi_deg) + q * N_q(phi_deg) + 0.5 * gamma * B * N_gamma(phi_deg, n_gamma)


def passive_coefficient(phi_deg: float) -> float:
    """Rankine K_p = (1 + sin phi) / (1 - sin phi) = tan^2(45 deg + phi / 2)."""
    s = math.sin(math.radians(phi_deg))
    return (1.0 + s) / (1.0 - s)


def lower_bound_pressure(phi_deg: float, q: float) -> float:
    """The two-zone stress-field lower bound of the collapse pressure, K_p^2 q (c = 0, weightless;
    docs/localization.md derives it)."""
    return passive_coefficient(phi_deg) ** 2 * q


def davis_friction_angle(phi_deg: float, psi_deg: float = 0.0) -> float:
    """Davis (1968): the friction angle phi* of the associated soil whose bounds hold for a
    non-associated one, tan phi* = sin phi cos psi / (1 - sin phi sin psi) (phi* = phi at psi = phi)."""
    s, p = math.sin(math.radians(phi_deg)), math.radians(psi_deg)
    return math.degrees(math.atan(s * math.cos(p) / (1.0 - s * math.sin(p))))


# ------------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class FootingGeometry:
    """Half-width b of the footing, extent W (x) and depth D of the soil, mesh sizes (m)."""

    half_width: float = 0.5
    width: float = 3.0
    depth: float = 2.0
    h_fine: float = 0.0625
    h_coarse: float = 0.25

    def check(self) -> None:
        for k in ("half_width", "width", "depth", "h_fine", "h_coarse"):
            v = getattr(self, k)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
                raise ValueError(f"{k} = {v!r}: expected a positive number")
        if self.width <= self.half_width:
            raise ValueError(f"width = {self.width!r}: expected > half_width = {self.half_width!r}")
        if self.h_fine > self.h_coarse:
            raise ValueError(f"h_fine = {self.h_fine!r}: expected <= h_coarse = {self.h_coarse!r}")


def footing_mesh(path: str, geo: FootingGeometry = FootingGeometry()) -> dict:
    """Write the half-footing mesh (triangles, MSH 4.1 ASCII) with the physical groups of
    :data:`GROUPS` to ``path``; returns {"cells": n, "nodes": n}. Serial (gmsh on this process)."""
    import gmsh

    geo.check()
    b, W, D = geo.half_width, geo.width, geo.depth
    was = gmsh.isInitialized()
    if not was:
        gmsh.initialize(interruptible=False)
    try:
        gmsh.option.setNumber("General.Terminal", 0)
        gmsh.model.add("footing")
        occ = gmsh.model.geo
        p = [
            occ.addPoint(0, 0, 0),
            occ.addPoint(b, 0, 0),
            occ.addPoint(W, 0, 0),
            occ.addPoint(W, -D, 0),
            occ.addPoint(0, -D, 0),
        ]
        footing = occ.addLine(p[0], p[1])
        surface = occ.addLine(p[1], p[2])
        far = occ.addLine(p[2], p[3])
        bottom = occ.addLine(p[3], p[4])
        symmetry = occ.addLine(p[4], p[0])
        loop = occ.addCurveLoop([footing, surface, far, bottom, symmetry])
        soil = occ.addPlaneSurface([loop])
        occ.synchronize()
        m = gmsh.model
        for dim, tags, name in (
            (2, [soil], "soil"),
            (1, [footing], "footing"),
            (1, [surface], "surface"),
            (1, [symmetry], "symmetry"),
            (1, [far], "far_side"),
            (1, [bottom], "bottom"),
        ):
            m.setPhysicalName(dim, m.addPhysicalGroup(dim, tags), name)
        # size: h_fine at the footing's edge, growing with the distance to h_coarse
        dist = m.mesh.field.add("Distance")
        m.mesh.field.setNumbers(dist, "PointsList", [p[1]])
        thr = m.mesh.field.add("Threshold")
        m.mesh.field.setNumber(thr, "InField", dist)
        m.mesh.field.setNumber(thr, "SizeMin", geo.h_fine)
        m.mesh.field.setNumber(thr, "SizeMax", geo.h_coarse)
        m.mesh.field.setNumber(thr, "DistMin", 0.0)
        m.mesh.field.setNumber(thr, "DistMax", max(b, 4 * (geo.h_coarse - geo.h_fine)))
        m.mesh.field.setAsBackgroundMesh(thr)
        for k in ("Mesh.MeshSizeExtendFromBoundary", "Mesh.MeshSizeFromPoints", "Mesh.MeshSizeFromCurvature"):
            gmsh.option.setNumber(k, 0)
        gmsh.option.setNumber("Mesh.Algorithm", 6)  # Frontal-Delaunay
        gmsh.option.setNumber("Mesh.RandomSeed", 1)
        m.mesh.generate(2)
        gmsh.option.setNumber("Mesh.MshFileVersion", 4.1)
        gmsh.option.setNumber("Mesh.Binary", 0)
        gmsh.write(str(path))
        _, elem_tags, _ = m.mesh.getElements(2)
        nodes, _, _ = m.mesh.getNodes()
        out = {"cells": int(sum(len(t) for t in elem_tags)), "nodes": int(len(nodes))}
        gmsh.model.remove()
    finally:
        if not was:
            gmsh.finalize()
    return out
