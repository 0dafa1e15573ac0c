"""Grain templates shared by the geometry tests (immutable, built once per package)."""

import pytest

from rve import geometry
from rve.geometry import (
    GrainTemplate,
    sphere_template,
)


@pytest.fixture(scope="package")
def ellipse_t():
    return GrainTemplate.from_levelset(geometry.ellipse(2.0, 1.0, cells_across=40), name="ell")


@pytest.fixture(scope="package")
def ellipsoid_ls():
    return geometry.ellipsoid(2.0, 1.5, 1.0, cells_across=40)


@pytest.fixture(scope="package")
def ellipsoid_t(ellipsoid_ls):
    return GrainTemplate.from_levelset(ellipsoid_ls)


@pytest.fixture(scope="package")
def sphere_t():
    return sphere_template(1.0, cells_across=24)
