"""The lean disc/sphere path (rve.engine.lean) and the compiled servo (rve.engine.servo).

References: the general pair kernel (rve.engine.pairs) with its CSR gather, the naive two-disc
contact of tests/naive.py, and the Python servo of rve.cell.Cell (the same law, step by step).
"""

import numpy as np
import pytest

from rve.cell import CellKnobs
from rve.engine import ContactLaw, PeriodicCell, Simulation, State, disc_bank, lean
from rve.packing import PackingSpec, SizeDistribution, generate

import naive


def random_packing(rng, dim, law_name, const=False):
    """Discs/spheres on a jittered periodic lattice of spacing 1 with radii 0.45-0.55 (neighbours
    overlap or not), random materials (or one shared material), velocities, spins and a random
    last velocity gradient."""
    k = 6 if dim == 2 else 4
    pos = np.indices((k,) * dim).reshape(dim, -1).T + 0.5 + rng.normal(scale=0.02, size=(k**dim, dim))
    n = pos.shape[0]
    side = float(k)
    r = rng.uniform(0.45, 0.55, n)
    law = ContactLaw(law_name, kn=1e5, kt=7e4, mu=0.4, restitution=0.6)
    st = State.create(pos, template=np.arange(n), law=law, density=rng.uniform(1, 3, n))
    if not const:
        st.kn[:] = rng.uniform(0.5e5, 2e5, n)
        st.kt[:] = rng.uniform(0.5e5, 2e5, n)
        st.mu[:] = rng.uniform(0.1, 0.6, n)
    st.vel[:] = rng.normal(scale=0.5, size=(n, dim))
    st.omega[:] = rng.normal(scale=2.0, size=st.omega.shape)
    L = rng.normal(scale=0.3, size=(dim, dim))
    cell = PeriodicCell(np.eye(dim) * side, L=L)
    sim = Simulation(disc_bank(r, dim), st, law, cell=cell, dt=1e-5, max_overlap=1.0)
    sim._L_last[:] = L
    # a history: one general evaluation, its new buffer made current, then a second state
    sim.compute_forces()
    sim._swap_histories()
    st.vel[:] += rng.normal(scale=0.1, size=st.vel.shape)
    return sim


def lean_eval(sim, mode=lean.OUT_ALL):
    """The lean kernel on copies of the history and outputs: (force, torque, out, history)."""
    g, b, pr, cell, kb, out, w, wout, csr, (old, new), _ = sim._records()
    hist = type(old)(old.n.copy(), old.key.copy(), old.ft.copy())
    out2 = type(out)(*[np.full_like(a, 7) for a in out])
    g2 = g._replace(force=np.full_like(g.force, 3.0), torque=np.full_like(g.torque, 3.0))
    over = lean.forces_lean(g2, pr, cell, kb, sim._rdisc, 0.25, hist, out2, mode)
    return g2.force, g2.torque, out2, hist, over


@pytest.mark.parametrize("dim", [2, 3])
@pytest.mark.parametrize("law", ["linear", "hertz", "volumetric"])
@pytest.mark.parametrize("const", [False, True])
def test_lean_kernel_matches_the_general_kernel(dim, law, const):
    rng = np.random.default_rng([dim, len(law), int(const)])
    sim = random_packing(rng, dim, law, const=const)
    f, t, out, hist, over = lean_eval(sim)
    sim.compute_forces()  # general kernel: reads _hist[0], writes _hist[1], gathers by CSR
    nc = int((sim._pout["nc"] > 0).sum())
    assert nc > 20  # many contacts, some pairs of the Verlet list not in contact
    assert nc < sim._pairs[0].shape[0]
    scale = np.abs(sim.force).max()
    assert np.allclose(f, sim.force, rtol=0, atol=1e-12 * scale)
    assert np.allclose(t, sim.torque, rtol=0, atol=1e-12 * scale)
    for name in ("f", "ti", "tj", "cp", "nrm", "kn", "kt", "nc", "nsl", "en", "dmax", "nchk"):
        ref = sim._pout[name]
        assert np.allclose(
            getattr(out, name), ref, rtol=1e-12, atol=1e-12 * max(np.abs(ref).max(), 1e-300)
        ), name
    new = sim._hist[1]
    assert np.array_equal(hist.n, new["n"])
    m = new["n"] > 0
    assert np.allclose(hist.ft[m, 0], new["ft"][m, 0], rtol=0, atol=1e-12 * scale)
    # the overlap flag is the general path's criterion
    rmin = np.minimum(sim.radius[sim._pairs[0]], sim.radius[sim._pairs[1]])
    assert over == bool(np.any(sim._pout["dmax"] > 0.25 * rmin))


@pytest.mark.parametrize("law", ["linear", "hertz"])
@pytest.mark.parametrize("const", [False, True])
def test_materials_dashpot_per_pair(law, const):
    """lean.materials' per-pair dashpot of the linear law is 2 zeta sqrt(m_eff k_n) of the pair
    (k_n the harmonic mean of the grains'), computed here in numpy from the grains; the other
    laws' stiffness changes with the overlap: no cache."""
    rng = np.random.default_rng([7, len(law), int(const)])
    sim = random_packing(rng, 3, law, const=const)
    g, b, pr, cell, kb, out, w, wout, csr, hists, _ = sim._records()
    is_const, kn_c, kt_c, mu_c, cdamp = lean.materials(g, pr, kb)
    assert is_const == const
    if law != "linear":
        assert cdamp.shape == (0,)
        return
    i, j = pr.i, pr.j
    m = sim.mass
    kn = 2.0 * g.kn[i] * g.kn[j] / (g.kn[i] + g.kn[j])
    ref = 2.0 * kb.zeta * np.sqrt(m[i] * m[j] / (m[i] + m[j]) * kn)
    assert cdamp.shape == (i.shape[0],)
    assert np.allclose(cdamp, ref, rtol=1e-14, atol=0)


@pytest.mark.parametrize("dim", [2, 3])
def test_lean_outputs_only_when_asked(dim):
    rng = np.random.default_rng(dim)
    sim = random_packing(rng, dim, "linear")
    f_all, t_all, out_all, _, _ = lean_eval(sim, lean.OUT_ALL)
    f, t, out, _, _ = lean_eval(sim, lean.OUT_NONE)
    assert np.array_equal(f, f_all) and np.array_equal(t, t_all)
    assert np.all(out.en == 7) and np.all(out.f == 7)  # nothing written
    f, t, out, _, _ = lean_eval(sim, lean.OUT_FORCE)
    assert np.array_equal(out.f, out_all.f) and np.array_equal(out.nc, out_all.nc)
    assert np.all(out.en == 7)


@pytest.mark.parametrize("dim", [2, 3])
def test_lean_pair_matches_the_naive_contact(dim):
    """One pair through the lean kernel against tests/naive.py's two-disc contact."""
    rng = np.random.default_rng(10 + dim)
    for _ in range(5):
        r = rng.uniform(0.3, 0.6, 2)
        n = rng.normal(size=dim)
        n /= np.linalg.norm(n)
        xi = rng.uniform(1.5, 2.5, dim)
        xj = xi + r.sum() * rng.uniform(0.93, 0.995) * n
        law = ContactLaw("linear", kn=1e5, kt=7e4, mu=0.4, restitution=0.6)
        st = State.create(np.array([xi, xj]), template=[0, 1], law=law, density=rng.uniform(1, 3, 2))
        st.kn[:] = rng.uniform(0.5e5, 2e5, 2)
        st.mu[:] = rng.uniform(0.1, 0.6, 2)
        st.vel[:] = rng.normal(scale=0.5, size=(2, dim))
        st.omega[:] = rng.normal(scale=2.0, size=st.omega.shape)
        L = rng.normal(scale=0.3, size=(dim, dim))
        sim = Simulation(disc_bank(r, dim), st, law, cell=PeriodicCell(np.eye(dim) * 4.0, L=L), dt=1e-4)
        sim._L_last[:] = L
        f, t, out, hist, _ = lean_eval(sim)
        ref = naive.two_disc_contact(
            dim,
            law.code,
            xi,
            xj,
            st.vel[0],
            st.vel[1],
            st.omega[0],
            st.omega[1],
            r[0],
            r[1],
            sim.mass[0],
            sim.mass[1],
            st.kn[0],
            st.kn[1],
            st.kt[0],
            st.kt[1],
            st.mu[0],
            st.mu[1],
            sim.damping_ratio,
            sim.dt,
            L,
            None,
        )
        scale = np.linalg.norm(ref["force"])
        rdim = 1 if dim == 2 else 3
        assert np.allclose(f[1], ref["force"][:dim], rtol=0, atol=1e-10 * scale)
        assert np.allclose(f[0], -ref["force"][:dim], rtol=0, atol=1e-10 * scale)
        assert np.allclose(t[0], ref["torque_i"][3 - rdim :], rtol=0, atol=1e-10 * scale)
        assert np.allclose(t[1], ref["torque_j"][3 - rdim :], rtol=0, atol=1e-10 * scale)
        assert np.allclose(hist.ft[0, 0], ref["ft"][:dim], rtol=0, atol=1e-10 * scale)
        assert out.en[0] == pytest.approx(ref["energy"], rel=1e-10)


def _servo_cell(dim, seed):
    law = ContactLaw("linear", kn=1e5, kt=8e4, mu=0.4, restitution=0.6)
    spec = PackingSpec(
        n=40 if dim == 2 else 30,
        sizes=SizeDistribution("uniform", low=0.8, high=1.2),
        seed=seed,
        initial_solid_fraction=0.5 if dim == 2 else 0.35,
    )
    cell = generate(disc_bank([0.5], dim), spec, law, local_damping=0.2)
    cell.knobs = CellKnobs(steps_per_increment=60)
    nv = cell.nv
    de = np.zeros(nv)
    de[:dim] = -(1.0 - (0.5 / 0.86) ** 0.5) / 3 if dim == 2 else -(1.0 - (0.35 / 0.66) ** (1 / 3)) / 3
    for _ in range(3):
        cell.deform(de, steps=150)
    return cell


@pytest.mark.parametrize("dim", [2, 3])
def test_compiled_servo_is_the_python_servo_step_by_step(dim, monkeypatch):
    cell = _servo_cell(dim, seed=3)
    nv = cell.nv
    p = -float(np.mean(cell.response().stress[:dim]))
    assert p > 0
    target = np.full(nv, np.nan)
    target[: dim - 1] = -1.3 * p  # lateral targets away from the current stress: the servo works
    de = np.zeros(nv)
    de[dim - 1] = -2e-3
    snap = cell.snapshot()
    twin = cell.clone()
    twin.restore(snap)
    monkeypatch.setattr(twin.sim, "can_servo_compiled", lambda: False)
    calls = []
    step_servo = cell.sim.step_servo

    def counted(n, sv):
        done, status = step_servo(n, sv)
        calls.append((n, done, status))
        return done, status

    monkeypatch.setattr(cell.sim, "step_servo", counted)
    r0 = cell.sim.n_rebuilds
    # one step per deform: every step compared
    for s in range(25):
        a = cell.deform(de / 25, stress_target=target, steps=1)
        b = twin.deform(de / 25, stress_target=target, steps=1)
        assert np.array_equal(cell.sim.state.pos, twin.sim.state.pos), s
        assert np.array_equal(a.stress, b.stress), s
        assert np.array_equal(cell.strain, twin.strain), s
    # long increments: compiled chunks between model refreshes, rebuilds taken in Python
    for s in range(6):
        a = cell.deform(de, stress_target=target, steps=70)
        b = twin.deform(de, stress_target=target, steps=70)
        for name in ("pos", "vel", "omega", "orient"):
            assert np.array_equal(getattr(cell.sim.state, name), getattr(twin.sim.state, name)), (s, name)
        assert np.array_equal(cell.sim.cell.h, twin.sim.cell.h)
        assert np.array_equal(cell.strain, twin.strain)
        assert np.array_equal(a.stress, b.stress)
        assert cell.sim.time == twin.sim.time and cell.sim.step_count == twin.sim.step_count
    assert any(done == n for n, done, _ in calls if n > 1)  # whole compiled chunks ran
    assert cell.sim.n_rebuilds > r0  # ... and rebuilds interrupted some
    # the servo moved the lateral stress toward its target
    assert abs(a.stress[0] - target[0]) < 0.5 * abs(-p - target[0])


@pytest.mark.parametrize("dim", [2, 3])
def test_compiled_servo_checks_a_large_gradient_as_python_does(dim, monkeypatch):
    """A strain per step above 1 / dim: Cell._check_one_step's exact test. One that keeps the
    cell's sense is stepped (the compiled chunk and the Python servo alike); one that turns
    it inside out is refused by both with the same message."""
    cell = _servo_cell(dim, seed=5)
    nv = cell.nv
    p = -float(np.mean(cell.response().stress[:dim]))
    target = np.full(nv, np.nan)
    target[0] = -p
    twin = cell.clone()
    twin.restore(cell.snapshot())
    monkeypatch.setattr(twin.sim, "can_servo_compiled", lambda: False)
    de = np.zeros(nv)
    de[dim - 1] = 0.6  # |L| dt = 0.6 >= 1 / dim; I + L dt stretches that axis by 1.6 > 0
    h0 = float(cell.sim.cell.h[dim - 1, dim - 1])
    a = cell.deform(de, stress_target=target, steps=1)
    b = twin.deform(de, stress_target=target, steps=1)
    assert np.array_equal(cell.sim.state.pos, twin.sim.state.pos)
    assert np.array_equal(a.stress, b.stress) and np.array_equal(cell.strain, twin.strain)
    assert np.array_equal(cell.sim.cell.h, twin.sim.cell.h)
    assert cell.sim.cell.h[dim - 1, dim - 1] > 1.5 * h0  # the step was taken
    de[dim - 1] = -1.5  # one step would turn the cell inside out
    for c in (cell, twin):
        with pytest.raises(ValueError, match="inside out"):
            c.deform(de, stress_target=target, steps=1)
