"""The RVE cell: homogenized stress, tangents, control, snapshots (disc fast path, small sizes)."""

import itertools

import numpy as np
import pytest
from cell_samples import hex_cell

from rve.boundaries import PeriodicCell
from rve.cell import Cell, CellKnobs
from rve.contact import ContactLaw
from rve.engine import Simulation, State, disc_bank
from rve.homogenize import contact_stress, invariants
from rve.packing import PackingSpec, SizeDistribution, consolidate, generate


def test_hexagonal_packing_moduli_and_tangents():
    """lambda = sqrt(3)/4 (kn - kt), mu = sqrt(3)/4 (kn + kt) for a hexagonal lattice of springs."""
    kn, kt = 1e5, 5e4
    cell = hex_cell(kn=kn, kt=kt)
    lam = np.sqrt(3) / 4 * (kn - kt)
    mu = np.sqrt(3) / 4 * (kn + kt)
    C = np.array([[lam + 2 * mu, lam, 0], [lam, lam + 2 * mu, 0], [0, 0, mu]])
    D_contact = cell.response(tangent="contact").tangent
    D_pert = cell.perturbation_tangent(steps=50)
    scale = np.abs(C).max()
    assert np.allclose(D_contact, C, atol=0.01 * scale)
    assert np.allclose(D_pert, C, atol=0.01 * scale)
    assert np.allclose(D_pert, D_contact, atol=0.01 * scale)


def lattice_cell(kind, kn, kt, restitution, squeeze=1e-4, r=0.5):
    """A periodic lattice of equal discs/spheres in contact, squeezed by ``squeeze``: hexagonal
    (2D, 6 x 4), simple cubic (3D, 3^3) or face-centred cubic (3D, 2^3 conventional cells).
    Every grain is a centre of symmetry, so a uniform strain moves it affinely (no net force or
    torque): the moduli are the lattice's contact sums. Returns (cell, nearest-neighbour spacing)."""
    d = 2 * r * (1 - squeeze)
    if kind == "hex":
        nx, ny = 6, 4
        pos = np.array(
            [[d * (i + 0.5 * (j % 2)), d * np.sqrt(3) / 2 * j] for j in range(ny) for i in range(nx)]
        )
        h, dim = np.diag([nx * d, ny * d * np.sqrt(3) / 2]), 2
    elif kind == "sc":
        pos, h, dim = np.indices((3, 3, 3)).reshape(3, -1).T * d, np.eye(3) * 3 * d, 3
    else:
        A = d * np.sqrt(2)
        basis = np.array([[0, 0, 0], [0, 0.5, 0.5], [0.5, 0, 0.5], [0.5, 0.5, 0]])
        pos = np.array([(np.array(c) + b) * A for c in itertools.product(range(2), repeat=3) for b in basis])
        h, dim = np.eye(3) * 2 * A, 3
    law = ContactLaw("linear", kn=kn, kt=kt, mu=10.0, restitution=restitution)
    st = State.create(pos + 0.1 * d, law=law)
    return Cell(Simulation(disc_bank([r], dim), st, law, cell=PeriodicCell(h)), CellKnobs(relax=False)), d


def lattice_moduli(kind, kn, kt, d):
    """Voigt moduli of the lattices of springs k_n, k_t at spacing d, derived on paper from
    C_ijkl = (1/V) sum_c d^2 n_i K_jk n_l (K = k_n n n + k_t (I - n n)), symmetrized: hexagonal
    lambda = sqrt(3)/4 (k_n - k_t), mu = sqrt(3)/4 (k_n + k_t); simple cubic C11 = k_n / d,
    C12 = 0, C44 = k_t / (2 d); fcc C11 = sqrt(2) (k_n + k_t) / d, C12 = (k_n - k_t) / (sqrt(2) d),
    C44 = (k_n + k_t) / (sqrt(2) d)."""
    if kind == "hex":
        lam, mu = np.sqrt(3) / 4 * (kn - kt), np.sqrt(3) / 4 * (kn + kt)
        return np.array([[lam + 2 * mu, lam, 0], [lam, lam + 2 * mu, 0], [0, 0, mu]])
    if kind == "sc":
        c11, c12, c44 = kn / d, 0.0, kt / (2 * d)
    else:
        c11, c12, c44 = np.sqrt(2) * (kn + kt) / d, (kn - kt) / (np.sqrt(2) * d), (kn + kt) / (np.sqrt(2) * d)
    C = np.full((6, 6), 0.0)
    C[:3, :3] = c12
    C[range(3), range(3)] = c11
    C[range(3, 6), range(3, 6)] = c44
    return C


@pytest.mark.parametrize("kind", ["hex", "sc", "fcc"])
@pytest.mark.parametrize("restitution", [1.0, 0.5])
def test_lattice_moduli_from_the_response_at_every_loading_rate(kind, restitution):
    """Response.stress is the quasi-static stress of the state reached: the moduli measured from
    it after an increment of n = 25 ... 400 steps are the lattice's within 1e-3 at every n, with
    and without a dashpot. (The stress used to be evaluated with the increment's velocity
    gradient still applied: one affine tangential increment too many and the dashpot of the
    imposed rate, errors of 1/n and up to 7 % at 25 steps with restitution 0.5.)"""
    kn, kt = 1e5, 6e4
    cell, d = lattice_cell(kind, kn, kt, restitution)
    C = lattice_moduli(kind, kn, kt, d)
    snap = cell.snapshot()
    s0 = cell.response().stress
    step = 1e-6
    for n in (25, 50, 100, 400):
        D = np.zeros((cell.nv, cell.nv))
        for b in range(cell.nv):
            cell.restore(snap)
            e = np.zeros(cell.nv)
            e[b] = step
            D[:, b] = (cell.deform(e, steps=n).stress - s0) / step
        assert np.abs(D - C).max() < 1e-3 * np.abs(C).max(), n
    cell.restore(snap)


def test_isotropic_compression_reaches_target(packed):
    cell, summary = packed
    r = cell.response()
    assert r.diagnostics["p"] == pytest.approx(100.0, rel=0.01)
    assert np.all(np.abs(r.stress[:2] + 100.0) < 1.0)
    assert r.asymmetry < 0.05
    assert r.diagnostics["coordination"] > 3.0


def _power_integral(cell, de, n=400):
    """Drive the cell by the constant velocity gradient that reaches the Voigt strain de in n
    steps; returns (int V sigma : L dt by the trapezoid rule over every step, the change of
    elastic + kinetic energy, V sigma at the start, V sigma at the end)."""
    from rve.homogenize import strain_to_tensor

    sim = cell.sim
    dim = sim.state.dim
    sim.compute_forces()
    e0 = sim.elastic_energy() + sim.kinetic_energy()
    vs0 = cell.volume() * cell.stress_tensor()
    L = strain_to_tensor(de, dim) / (n * sim.dt)
    work = 0.0
    for _ in range(n):
        sim.step(0, L=L)
        sim.compute_forces()
        p0 = cell.volume() * np.sum(cell.stress_tensor() * L)
        sim.step()
        work += 0.5 * (p0 + cell.volume() * np.sum(cell.stress_tensor() * L)) * sim.dt
    sim.step(0, L=np.zeros_like(L))
    e1 = sim.elastic_energy() + sim.kinetic_energy()
    return work, e1 - e0, vs0, cell.volume() * cell.stress_tensor()


def test_hill_mandel_work_equals_energy_change():
    """Frictionless, undamped: sum of V sigma : D dt over the loading = change of E_el + E_kin
    (Hill-Mandel: the macroscopic power is the microscopic one). Exact in continuous time; what
    remains is the leapfrog's O(dt^2) energy error: measured 2e-6 ... 1.3e-4 relative over packing
    seeds 0-4 at this size, so 1e-3. (The end-point estimate V sigma_end : de is no Hill-Mandel
    statement here: the undamped packing's stress oscillates during the increment and the
    end points alone miss the work by 0.5-13 % over those seeds; the trapezoid of the end points
    is checked on a lattice, where it is exact to the geometric nonlinearity, below.)"""
    law = ContactLaw("linear", kn=1e5, kt=1e5, mu=0.0)
    spec = PackingSpec(
        n=50, sizes=SizeDistribution("uniform", low=0.8, high=1.2), seed=2, initial_solid_fraction=0.5
    )
    cell = generate(disc_bank([0.5]), spec, law, local_damping=0.3)
    consolidate(cell, 50.0, compaction_mu=None)
    cell.sim.local_damping = 0.0
    work, de_energy, _, _ = _power_integral(cell, np.array([-2e-3, 1e-3, 1e-3]))
    assert work > 1.0  # the loading did work (about 4.5 here)
    assert work == pytest.approx(de_energy, rel=1e-3)


@pytest.mark.parametrize("kind", ["hex", "fcc"])
@pytest.mark.parametrize("size", [2e-3, 2e-4])
def test_clapeyron_on_a_lattice_end_point_work(kind, size):
    """A lattice of elastic springs (no slip, no dashpot) deforms affinely and stays at rest:
    the stress is linear in the strain up to the geometric nonlinearity (the branches turn and
    stretch, the volume changes: terms of relative size |de|), so the macroscopic work of the
    increment is the trapezoid of its end points, 1/2 (V0 sigma0 + V1 sigma1) : de (Clapeyron),
    to within |de| of the work; and the work is the elastic energy stored, as above. (Measured:
    trapezoid 5e-4 / 1e-5 ... 6e-5 relative at |de| = 2e-3 / 2e-4; energy 4e-7.)"""
    from rve.homogenize import strain_to_tensor

    cell, _ = lattice_cell(kind, 1e5, 6e4, 1.0, squeeze=1e-3)
    dim = cell.sim.state.dim
    de = size * np.array([-1.0, 0.5, 0.5] if dim == 2 else [-1.0, 0.5, 0.5, 0.0, 0.0, 0.0])
    work, de_energy, vs0, vs1 = _power_integral(cell, de)
    trap = 0.5 * np.sum((vs0 + vs1) * strain_to_tensor(de, dim))
    assert work == pytest.approx(de_energy, rel=1e-5)
    assert abs(trap - work) <= size * abs(work)
    assert cell.sim.kinetic_energy() < 1e-12 * work  # it stayed at rest: the response is quasi-static


def test_box_mode_contact_stress_equals_wall_reactions():
    law = ContactLaw("linear", kn=1e5, kt=1e5, mu=0.3, restitution=0.5)
    spec = PackingSpec(
        n=60, sizes=SizeDistribution("uniform", low=0.8, high=1.2), seed=5, initial_solid_fraction=0.5
    )
    cell = generate(disc_bank([0.5]), spec, law, mode="box", local_damping=0.3)
    consolidate(cell, 100.0, compaction_mu=0.1)
    cell.sim.step(200)
    sig = cell.stress_tensor()
    walls = cell.wall_stress()
    assert np.allclose(np.diag(sig), walls, rtol=0.02)
    assert walls == pytest.approx([-100.0, -100.0], rel=0.05)


def test_rigid_rotation_rotates_the_stress(packed):
    cell, _ = packed
    sim = cell.sim
    sim.compute_forces()
    sig = cell.stress_tensor()
    t = 0.7
    Q = np.array([[np.cos(t), -np.sin(t)], [np.sin(t), np.cos(t)]])
    st = sim.state.copy()
    st.pos[:] = st.pos @ Q.T
    st.vel[:] = 0.0
    st.omega[:] = 0.0
    st.orient[:] += t
    rot = Simulation(sim.bank, st, sim.law, cell=PeriodicCell(Q @ sim.cell.h), dt=sim.dt)
    base = Simulation(sim.bank, sim.state.copy(), sim.law, cell=PeriodicCell(sim.cell.h.copy()), dt=sim.dt)
    base.state.vel[:] = 0.0
    base.state.omega[:] = 0.0
    c0, c1 = base.contacts(), rot.contacts()
    s0 = contact_stress(c0.branch, c0.force, base.cell.volume)
    s1 = contact_stress(c1.branch, c1.force, rot.cell.volume)
    assert np.allclose(s1, Q @ s0 @ Q.T, atol=1e-9 * np.abs(s0).max())
    assert invariants(s1)["p"] == pytest.approx(invariants(sig)["p"], rel=0.05)


def test_fast_stress_equals_the_contact_list_stress(packed):
    """Cell.stress_tensor sums branch (x) force in one compiled loop (Simulation.branch_force_sum)
    instead of building the contact list: the same numbers as Eq. 2.1 over contacts(), across
    periodic images of a sheared cell."""
    cell, _ = packed
    snap = cell.snapshot()
    try:
        cell.deform(np.array([0.0, -1e-3, 4e-3]), steps=60)  # images shifted by a sheared h
        c = cell.sim.contacts(fresh=False)
        assert c.n > 10 and np.any(c.shift != 0)
        ref = contact_stress(c.branch, c.force, cell.volume())
        assert abs(ref[0, 1]) > 1e-3 * abs(ref[0, 0])  # a shear stress to get right as well
        for fast in (
            -cell.sim.branch_force_sum(fresh=False) / cell.volume(),
            cell.stress_tensor(fresh=False),
        ):
            assert np.allclose(fast, ref, rtol=1e-13, atol=1e-12 * np.abs(ref).max())
    finally:
        cell.restore(snap)


@pytest.fixture(scope="module", params=[2, 3])
def packed_any(request):
    """A consolidated periodic packing (60 discs / spheres, restitution 0.5, p = 100)."""
    dim = request.param
    law = ContactLaw("linear", kn=1e5, kt=1e5, mu=0.5, restitution=0.5)
    spec = PackingSpec(
        n=60,
        sizes=SizeDistribution("uniform", low=0.8, high=1.2),
        seed=4,
        initial_solid_fraction=0.5 if dim == 2 else 0.35,
    )
    cell = generate(disc_bank([0.5], dim), spec, law, local_damping=0.3)
    consolidate(cell, 100.0, compaction_mu=0.1)
    return cell


def test_a_rigid_rotation_rotates_the_stress_and_every_contact_force(packed_any):
    """A pure spin increment of 0.2 rad in 2000 steps (3D: about a skew axis) against the same
    2000 steps without it, from one consolidated state: the cell turns by exactly Q = exp(W)
    (det h unchanged), the stress is Q sigma Q^T within 1e-4 p and every contact force Q f within
    0.5 % (median). (The cell used to turn by (I + W/n)^n, losing w^2/n of its volume, and the
    grains kept zero absolute spin, so every contact slipped: the stress was off by 1.2 % of p,
    contact forces by a median 1.5 %, worst 190 %; 3D also needs the contact's twist, the turn of
    its shear force about the normal.)"""
    from scipy.linalg import expm

    cell = packed_any
    snap = cell.snapshot()
    try:
        cell.response()
        spin = 0.2 if cell.dim == 2 else np.array([0.05, -0.1, 0.2])
        Q = expm(cell._spin_tensor(spin))
        h0, e0 = cell.sim.cell.h.copy(), cell.strain.copy()
        turned = cell.deform(spin=spin, steps=2000)
        h1, f1 = cell.sim.cell.h.copy(), cell.sim.contacts()
        assert np.allclose(cell.strain, e0, atol=1e-15)
        cell.restore(snap)
        still = cell.deform(np.zeros(cell.nv), steps=2000)
        f0 = cell.sim.contacts()
        assert np.allclose(h1, Q @ h0, rtol=0, atol=1e-12 * np.abs(h0).max())
        assert np.linalg.det(h1) == pytest.approx(np.linalg.det(h0), rel=1e-12)
        p = still.diagnostics["p"]
        assert np.abs(turned.stress_tensor - Q @ still.stress_tensor @ Q.T).max() < 1e-4 * p
        rotated = {(i, j): f for i, j, f in zip(f1.i, f1.j, f1.force)}
        assert f0.n > 50 and sorted(rotated) == sorted(zip(f0.i, f0.j))
        err = [
            np.linalg.norm(rotated[i, j] - Q @ f) / np.linalg.norm(f) for i, j, f in zip(f0.i, f0.j, f0.force)
        ]
        assert np.median(err) < 5e-3
        with pytest.raises(ValueError, match="spin: shape"):
            cell.deform(spin=[0.1, 0.2] if cell.dim == 2 else 0.1, steps=1)
    finally:
        cell.restore(snap)


def test_simple_shear_moves_the_top_edge_only(packed):
    """u_x = gamma y as strain gamma (engineering xy) plus spin gamma / 2, with sigma_yy servoed:
    h_xy grows by gamma h_yy while h_yx / h_yy stays as it was (the symmetric rate alone would give
    each gamma / 2 of it)."""
    cell, _ = packed
    snap = cell.snapshot()
    try:
        h0, e0 = cell.sim.cell.h.copy(), cell.strain.copy()
        g = 0.01
        target = np.array([np.nan, -100.0, np.nan])
        for _ in range(4):
            cell.deform(np.array([0.0, 0.0, g / 4]), stress_target=target, steps=200, spin=g / 8)
        h = cell.sim.cell.h
        assert h[0, 1] - h0[0, 1] == pytest.approx(g * h[1, 1], rel=0.02)
        # L_yx = 0: the second row of h only scales with the servoed L_yy, so h_yx / h_yy stays put
        assert h[1, 0] / h[1, 1] == pytest.approx(h0[1, 0] / h0[1, 1], rel=1e-9)
        assert cell.strain[2] - e0[2] == pytest.approx(g, rel=1e-9)  # the recorded strain: the symmetric part
    finally:
        cell.restore(snap)


def test_simple_shear_scene_spins():
    """The scene's simple shear stage passes its spin: after it the cell's h_xy - h_yx is gamma x
    h_yy (zero change for the spin-free pure-shear rate the stage used to apply)."""
    from rve.runner import run_rve_scene

    g = 0.02
    res = run_rve_scene(
        {
            "rve": {"dim": 2, "seed": 1},
            "grains": {"n": 30},
            "cell": {"steps_per_increment": 100},
            "path": [{"kind": "simple_shear", "strain": g, "increments": 4}],
            "output": {"vtu_every": 0},
        },
        out_dir=None,
        progress=False,
    )
    h = res.cell.sim.cell.h
    assert (h[0, 1] - h[1, 0]) / h[1, 1] == pytest.approx(g, rel=0.05)


def test_relaxation_waits_for_the_moment_balance():
    """A periodic chain of discs spun alike: every contact's shear springs load, each grain's two
    contact forces cancel (unbalanced-force ratio ~ 0 all along) while its torques add up. relax()
    used to stop at its first check; it now waits until the unbalanced-torque ratio (net torques
    over the radius) is below unbalanced_tol as well."""
    law = ContactLaw("linear", kn=1e5, kt=1e5, mu=10.0, restitution=0.5)
    st = State.create([[0.5 + 0.999 * k, 1.0] for k in range(4)], law=law)
    sim = Simulation(
        disc_bank([0.5]), st, law, cell=PeriodicCell(np.diag([4 * 0.999, 2.0])), local_damping=0.3
    )
    cell = Cell(sim, CellKnobs(unbalanced_tol=1e-3, relax_check_every=10, max_relax_steps=20000))
    st.omega[:] = 2.0
    sim.step(3)  # the shear springs load
    assert sim.unbalanced_force_ratio() < 1e-9
    assert sim.unbalanced_torque_ratio() > 0.1
    taken = cell.relax()
    assert 10 < taken < 20000
    assert sim.unbalanced_torque_ratio() < 1e-3 and sim.unbalanced_force_ratio() < 1e-3
    r = cell.response()
    assert r.indicators["unbalanced_torque"] < 1e-3
