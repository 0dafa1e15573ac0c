"""femdem.predicates: the geometric selections of regions and boundaries, against a point-by-point
evaluation of the formulas of the module docstring (written here with plain floats), and the
scene-form checks, each naming its field."""

import math

import numpy as np
import pytest

from femdem.predicates import Geometry, Predicate, parse_predicate, parse_side, side_predicate, sides_for
from rve.util.validation import SceneError

GEO = Geometry.from_bbox([0.0, 0.0], [2.0, 1.0], rel_tol=1e-8)
TOL = 1e-8 * math.sqrt(5.0)  # rel_tol x the bounding-box diagonal


def _naive(kind, p, x):
    """One point (x, y, z) at a time, from the docstring's inequalities."""
    if kind == "box":
        d = len(p["min"])
        return all(p["min"][i] - TOL <= x[i] <= p["max"][i] + TOL for i in range(d))
    if kind == "ball":
        c = list(p["center"]) + [0.0] * (3 - len(p["center"]))
        return math.dist(x, c) <= p["radius"] + TOL
    pt = list(p["point"]) + [0.0] * (3 - len(p["point"]))
    n = list(p["normal"]) + [0.0] * (3 - len(p["normal"]))
    norm = math.sqrt(sum(v * v for v in n))
    s = sum(n[i] / norm * (x[i] - pt[i]) for i in range(3))
    if kind == "band":
        return abs(s) <= p["width"] / 2 + TOL
    if kind == "halfspace":
        return s >= -TOL
    return abs(s) <= TOL  # plane


def _points(n=400, seed=0):
    rng = np.random.default_rng(seed)
    x = np.zeros((3, n))
    x[0] = rng.uniform(-0.2, 2.2, n)
    x[1] = rng.uniform(-0.2, 1.2, n)
    # points exactly on the planes x = 1 and y = 0.25 (the boundaries of the selections below)
    x[0, :20] = 1.0
    x[1, 20:40] = 0.25
    return x


@pytest.mark.parametrize(
    "table",
    [
        {"type": "box", "min": [0.5, 0.25], "max": [1.0, 0.75]},
        {"type": "ball", "center": [1.0, 0.5], "radius": 0.3},
        {"type": "band", "point": [1.0, 0.5], "normal": [1.0, 1.0], "width": 0.2},
        {"type": "halfspace", "point": [1.0, 0.25], "normal": [3.0, -1.0]},
        {"type": "plane", "point": [1.0, 0.0], "normal": [2.0, 0.0]},
    ],
)
def test_each_kind_selects_what_its_inequality_says(table):
    pred = parse_predicate(table, "regions[0].where", 2)
    x = _points()
    got = pred(x, GEO)
    want = np.array([_naive(pred.kind, pred.params, tuple(x[:, j])) for j in range(x.shape[1])])
    assert got.dtype == bool and np.array_equal(got, want)
    assert 0 < got.sum() < x.shape[1]  # the sample sees both sides


def test_named_sides_are_the_bounding_box_planes_within_the_tolerance():
    x = np.array(
        [[0.0, 2.0, 1.0, 1.0, 2.0 + 0.5 * TOL, 2.0 + 2 * TOL], [0.5, 0.5, 0.0, 1.0, 0.3, 0.3], [0] * 6]
    )
    assert side_predicate("left")(x, GEO).tolist() == [True, False, False, False, False, False]
    assert side_predicate("right")(x, GEO).tolist() == [False, True, False, False, True, False]
    assert side_predicate("bottom")(x, GEO).tolist() == [False, False, True, False, False, False]
    assert side_predicate("top")(x, GEO).tolist() == [False, False, False, True, False, False]
    assert side_predicate("boundary").kind == "boundary"
    assert sides_for(2) == ["left", "right", "bottom", "top"] and len(sides_for(3)) == 6


def test_geometry_pads_2d_boxes_and_scales_the_tolerance_by_the_diagonal():
    assert GEO.lo.tolist() == [0, 0, 0] and GEO.hi.tolist() == [2, 1, 0]
    assert GEO.tol == pytest.approx(TOL, rel=1e-15)
    assert Geometry.from_bbox([1.0, 1.0], [1.0, 1.0]).tol == 1e-8  # a degenerate box: diagonal 1


def test_all_selects_every_point_and_group_refuses_points():
    x = _points(10)
    assert parse_predicate({"type": "all"}, "w", 2)(x, GEO).all()
    with pytest.raises(ValueError, match="selects mesh entities by their tags"):
        Predicate("group", {"name": "footing"})(x, GEO)


@pytest.mark.parametrize(
    "table, message",
    [
        ({"type": "cube"}, r"where\.type"),
        (
            {"type": "box", "min": [1.0, 0.0], "max": [0.5, 1.0]},
            r"where\.max = .*componentwise >= where\.min",
        ),
        ({"type": "box", "min": [0.0], "max": [1.0]}, r"where\.min"),
        ({"type": "ball", "center": [0.0, 0.0], "radius": 0.0}, r"where\.radius"),
        (
            {"type": "band", "point": [0, 0], "normal": [0.0, 0.0], "width": 1.0},
            r"where\.normal = .*non-zero",
        ),
        ({"type": "side", "name": "front"}, r"where\.name"),  # no front side in 2D
        ({"type": "all", "extra": 1}, r"where\.extra"),
        ({"type": "group", "name": "footing"}, r"where\.name = 'footing'.*no named physical groups"),
    ],
)
def test_a_bad_selection_names_its_field(table, message):
    with pytest.raises(SceneError, match=message):
        parse_predicate(table, "where", 2)


def test_parse_side():
    assert parse_side("bcs[0].side", "top", 2) == "top"
    with pytest.raises(SceneError, match=r"bcs\[0\]\.side = 'boundary'; allowed: one of 'left'"):
        parse_side("bcs[0].side", "boundary", 2, allow_boundary=False)
