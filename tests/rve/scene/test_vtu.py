"""rve.scene.vtu: the grain snapshots, on hand-made grains whose geometry is known on paper (discs
at given centres, a sphere turned by a known quaternion), and the .pvd collection read back."""

import math
import xml.etree.ElementTree as ET
from types import SimpleNamespace

import numpy as np
import pytest

from rve.scene.vtu import (
    PVDCollection,
    _fibonacci_sphere,
    _rotation_vectors,
    _rotations,
    grain_mesh,
    write_grains_vtu,
    write_pvd,
)


def _disc_sim(dim=2):
    """Two analytic discs (radius 0.5, scales 1 and 2) in a periodic cell 4 x 3 (3D: a sphere)."""
    n = 2 if dim == 2 else 1
    pos = np.array([[1.0, 1.0], [3.0, 2.0]]) if dim == 2 else np.array([[1.0, 1.0, 1.0]])
    if dim == 2:
        orient = np.array([[0.3], [-1.2]])
    else:  # 90 deg about z: q = (cos 45, 0, 0, sin 45)
        orient = np.array([[math.cos(math.pi / 4), 0.0, 0.0, math.sin(math.pi / 4)]])
    state = SimpleNamespace(
        dim=dim,
        n=n,
        pos=pos,
        vel=np.full((n, dim), 0.1),
        omega=np.full((n, 1 if dim == 2 else 3), 2.0),
        orient=orient,
        template=np.zeros(n, dtype=np.int64),
        scale=np.array([1.0, 2.0])[:n],
    )
    bank = SimpleNamespace(
        radius=np.array([0.5]),
        is_disc=np.array([True]),
        disc_radius=np.array([0.5]),
        node_offset=np.array([0]),
        node_count=np.array([0]),
        node_flat=np.zeros((0, dim)),
    )
    h = np.diag([4.0, 3.0] if dim == 2 else [4.0, 3.0, 2.0])
    L = np.zeros((dim, dim))
    L[0, 1] = 0.5  # a shear rate: velocity of a point = v + L x at the grain's centre
    cell = SimpleNamespace(periodic=(True,) * dim, h=h)
    return SimpleNamespace(state=state, bank=bank, cell=cell, walls=(), velocity_gradient=L, time=0.0)


def test_fibonacci_points_are_on_the_unit_sphere_at_even_heights():
    p = _fibonacci_sphere(50)
    assert p.shape == (50, 3)
    assert np.allclose(np.linalg.norm(p, axis=1), 1.0)
    assert np.allclose(np.diff(p[:, 2]), -2.0 / 50)  # z = 1 - (2k + 1) / n


def test_rotations_and_rotation_vectors_of_known_angles():
    R = _rotations(np.array([[math.pi / 2]]), 2)[0]
    assert np.allclose(R @ [1.0, 0.0], [0.0, 1.0])
    assert np.allclose(_rotation_vectors(np.array([[0.7]]), 2), [[0.0, 0.0, 0.7]])
    # 120 deg about (1, 1, 1) / sqrt 3; -q is the same rotation; the identity has rotation vector 0
    axis = np.ones(3) / math.sqrt(3.0)
    a = 2 * math.pi / 3
    q = np.array([[math.cos(a / 2), *(math.sin(a / 2) * axis)]])
    assert np.allclose(_rotation_vectors(q, 3), [a * axis])
    assert np.allclose(_rotation_vectors(-q, 3), [a * axis])
    assert np.allclose(_rotation_vectors(np.array([[1.0, 0, 0, 0]]), 3), 0.0)
    assert np.allclose(_rotations(q, 3)[0] @ [1.0, 0.0, 0.0], [0.0, 1.0, 0.0])  # x -> y about (1,1,1)


def test_discs_are_polygons_on_their_circles_with_the_grains_fields():
    sim = _disc_sim(2)
    m = grain_mesh(sim, disc_segments=12)
    gid = m.point_data["grain_id"]
    for g, (c, r) in enumerate(zip(sim.state.pos, (0.5, 1.0))):
        x = m.points[gid == g]
        assert len(x) == 12 and np.allclose(np.linalg.norm(x[:, :2] - c, axis=1), r)
        assert np.allclose(x[:, 2], 0.0)
        v = m.point_data["velocity"][gid == g]
        assert np.allclose(v, [0.1 + 0.5 * c[1], 0.1, 0.0])  # v + L x_centre
        assert np.allclose(m.point_data["rotation"][gid == g], [0.0, 0.0, sim.state.orient[g, 0]])
        assert np.allclose(m.point_data["omega"][gid == g], [0.0, 0.0, 2.0])
        assert np.allclose(m.point_data["radius"][gid == g], r)
    kinds = {b.type: b.data for b in m.cells}
    assert kinds["polygon"].shape == (2, 12)
    # the cell outline: the 4 corners of the 4 x 3 cell (grain_id -1) and its 4 edges
    corners = m.points[gid == -1][:, :2]
    assert sorted(map(tuple, corners)) == [(0, 0), (0, 3), (4, 0), (4, 3)]
    assert kinds["line"].shape == (4, 2)


def test_a_sphere_is_its_triangulated_hull_and_points_mode_its_vertices():
    sim = _disc_sim(3)
    m = grain_mesh(sim, sphere_points=40, outline=False)
    assert np.allclose(np.linalg.norm(m.points - [1.0, 1.0, 1.0], axis=1), 0.5)
    (tri,) = [b.data for b in m.cells if b.type == "triangle"]
    assert tri.shape == (2 * 40 - 4, 3)  # a convex polyhedron with V vertices, all triangles: 2V - 4
    assert np.allclose(m.point_data["rotation"], [0.0, 0.0, math.pi / 2])
    pts = grain_mesh(sim, surface="points", sphere_points=40, outline=False)
    assert [b.type for b in pts.cells] == ["vertex"] and len(pts.cells[0].data) == 40
    with pytest.raises(ValueError, match="surface: 'mesh'; allowed: 'hull' or 'points'"):
        grain_mesh(sim, surface="mesh")


def test_vtu_and_pvd_files_read_back(tmp_path):
    import meshio

    sim = _disc_sim(2)
    p = write_grains_vtu(tmp_path / "snaps" / "g0.vtu", sim, disc_segments=8)
    back = meshio.read(p)
    assert np.allclose(back.points, grain_mesh(sim, disc_segments=8).points)
    col = PVDCollection(tmp_path / "snaps" / "run.pvd")
    col.add(sim, "a.vtu", time=0.5, disc_segments=8)
    col.add(sim, "b.vtu", disc_segments=8)  # time: sim.time
    ds = ET.parse(tmp_path / "snaps" / "run.pvd").getroot().findall("./Collection/DataSet")
    assert [(d.get("timestep"), d.get("file")) for d in ds] == [("0.5", "a.vtu"), ("0.0", "b.vtu")]
    write_pvd(tmp_path / "q.pvd", [(1, 'we"ird.vtu')])  # quoted attribute
    (d,) = ET.parse(tmp_path / "q.pvd").getroot().findall("./Collection/DataSet")
    assert d.get("file") == 'we"ird.vtu' and d.get("timestep") == "1.0"
