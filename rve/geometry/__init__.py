"""Grain geometry: level sets, their construction, grain templates and the template bank.

levelset.py   LevelSet (phi < 0 inside) and the interpolation kernels (Eq. B.1-B.2)
grid.py       argument checks and the uniform grid of a constructor
analytic.py   discs, spheres, ellipses, ellipsoids, rounded polygons / polyhedra, superquadrics
reinit.py     re-initialization of an implicit function to a signed distance
images.py     binary images and voxel volumes -> level sets
convex.py     exact signed distance to a convex hull and its Minkowski rounding
mass.py       smoothed-Heaviside mass properties (Eq. B.3-B.5)
nodes.py      surface nodes (App. B.4)
template.py   GrainTemplate (body frame, unit density), disc / sphere templates
bank.py       TemplateBank: templates as flat arrays for the contact kernels
"""

from .analytic import (
    disc,
    ellipse,
    ellipsoid,
    rounded_polygon,
    rounded_polyhedron,
    sphere,
    superellipse,
    superquadric,
)
from .bank import TemplateBank, pack_templates
from .convex import convex_levelset, convex_sdf
from .images import from_image, from_voxels
from .levelset import OUTSIDE, LevelSet
from .mass import HEAVISIDE_EPS_CELLS, heaviside, heaviside_weights
from .reinit import reinitialize
from .template import DEFAULT_NODE_SPACING_FRACTION, GrainTemplate, disc_template, sphere_template

__all__ = [
    "DEFAULT_NODE_SPACING_FRACTION",
    "HEAVISIDE_EPS_CELLS",
    "OUTSIDE",
    "GrainTemplate",
    "LevelSet",
    "TemplateBank",
    "convex_levelset",
    "convex_sdf",
    "disc",
    "disc_template",
    "ellipse",
    "ellipsoid",
    "from_image",
    "from_voxels",
    "heaviside",
    "heaviside_weights",
    "pack_templates",
    "reinitialize",
    "rounded_polygon",
    "rounded_polyhedron",
    "sphere",
    "sphere_template",
    "superellipse",
    "superquadric",
]
