"""Numerical stability at the extremes of every knob a user can turn (small sizes, < 2 min).

Each case of the matrix either stays *physical* or stops with a *clear error*:

physical   no NaN/inf in positions, velocities or stress; the energy stays bounded by the work
           put in (E_kin + E_el <= E_0 + W_ext, W_ext = sum V sigma : L dt integrated step by
           step: friction, dashpots and damping only dissipate); the stress is finite;
clear      ValueError (bad knob) or rve.engine.OverlapError (an overlap beyond ``max_overlap``),
error      whose message names the parameter (``dt``, ``dt_safety``, ``max_overlap``, ``cells_across``, ...).

The measured safe envelope is summarized in docs/tradeoffs.md ("Safe envelope").
"""

from __future__ import annotations

import numpy as np
import pytest

from rve import shapes
from rve.boundaries import PeriodicCell
from rve.cell import Cell, CellKnobs
from rve.contact import ContactLaw
from rve.engine import OverlapError, Simulation, State, disc_bank
from rve.homogenize import strain_to_tensor
from rve.packing import PackingSpec, SizeDistribution, consolidate, generate
from rve.template import GrainTemplate, pack_templates

P0 = 100.0  # reference confinement (consistent units; kn = 1e5 -> overlaps ~ 0.1 % of d)
KN = 1.0e5


# --------------------------------------------------------------------------------------------
# helpers
# --------------------------------------------------------------------------------------------


def packed_discs(n=16, mu=0.5, kn=KN, kt=None, pressure=P0, seed=1, **sim_kw):
    """A consolidated periodic packing of polydisperse discs (linear law)."""
    law = ContactLaw("linear", kn=kn, kt=kn if kt is None else kt, mu=mu, restitution=0.5)
    spec = PackingSpec(
        n=n, sizes=SizeDistribution("uniform", low=0.8, high=1.2), seed=seed, initial_solid_fraction=0.5
    )
    sim_kw.setdefault("local_damping", 0.3)
    cell = generate(disc_bank([0.5]), spec, law, **sim_kw)
    summary = consolidate(cell, pressure, compaction_mu=0.1)
    return cell, summary


def rebuild(cell, mu=None, kn=None, kt=None, **sim_kw):
    """The same grains in a new Simulation (new knobs, critical step recomputed, no history)."""
    sim = cell.sim
    st = sim.state.copy()
    for name, v in (("mu", mu), ("kn", kn), ("kt", kt)):
        if v is not None:
            getattr(st, name)[:] = v
    sim_kw.setdefault("local_damping", sim.local_damping)
    new = Simulation(sim.bank, st, sim.law, cell=PeriodicCell(sim.cell.h.copy()), **sim_kw)
    return Cell(new, cell.knobs)


def energy(sim):
    return sim.kinetic_energy() + sim.elastic_energy()


def drive(cell, de, n_steps, check_every=10):
    """Impose the strain increment ``de`` (Voigt) over ``n_steps`` steps through the cell's
    velocity gradient, integrating the external work V sigma : L dt step by step (trapezoid).

    Returns a dict: E0, E (final), W (work in), worst (max over checks of E - E0 - W, as a
    fraction of max(W, E0)), stress (final Voigt), finite (bool)."""
    sim = cell.sim
    L = strain_to_tensor(np.asarray(de, float), sim.state.dim) / (n_steps * sim.dt)
    sim.step(0, L=np.zeros_like(L))
    e0 = energy(sim)
    w = 0.0
    worst = -np.inf
    sig0 = cell.stress_tensor()
    v0 = cell.volume()
    for k in range(n_steps):
        sim.step(L=L)
        sim.compute_forces()
        sig1, v1 = cell.stress_tensor(), cell.volume()
        w += 0.5 * (v0 * np.sum(sig0 * L) + v1 * np.sum(sig1 * L)) * sim.dt
        sig0, v0 = sig1, v1
        if (k + 1) % check_every == 0 or k + 1 == n_steps:
            worst = max(worst, energy(sim) - e0 - w)
    sim.step(0, L=np.zeros_like(L))
    st = sim.state
    finite = bool(
        np.all(np.isfinite(st.pos))
        and np.all(np.isfinite(st.vel))
        and np.all(np.isfinite(st.omega))
        and np.all(np.isfinite(sig0))
    )
    return {
        "E0": e0,
        "E": energy(sim),
        "W": w,
        "worst": worst / max(abs(w), e0, 1e-300),
        "stress": sig0,
        "finite": finite,
    }


def assert_physical(out, tol=0.02):
    assert out["finite"], "NaN or inf in the state or the stress"
    assert out["worst"] <= tol, (
        f"energy exceeds the work put in by {out['worst']:.3g} of the work "
        f"(E0 {out['E0']:.4g}, E {out['E']:.4g}, W {out['W']:.4g})"
    )
    assert np.all(np.abs(out["stress"]) < 1e6 * P0)


def physical_or_clear_error(fn, names=("max_overlap",)):
    """Run fn(); it must return a physical result or raise OverlapError/ValueError naming one
    of ``names``. Returns ("ok", out) or ("error", message)."""
    try:
        out = fn()
    except (OverlapError, ValueError) as e:
        msg = str(e)
        assert any(n in msg for n in names), f"error does not name {names}: {msg}"
        return "error", msg
    assert_physical(out)
    return "ok", out


BIAXIAL = np.array([0.006, -0.02, 0.004])  # compress y by 2 %, x expands 0.6 %, some shear (strain control)


@pytest.fixture(scope="module")
def discs():
    cell, summary = packed_discs()
    return cell, summary


# --------------------------------------------------------------------------------------------
# friction, stiffness ratio, stiffness contrast
# --------------------------------------------------------------------------------------------


def limit_of(cell, **kw):
    """The largest dt_safety the engine accepts for these grains and knobs (its packing
    stability limit dt_stable / dt_critical, rve.integrate.stable_timestep)."""
    return rebuild(cell, dt_safety=0.01, **kw).sim.max_dt_safety


def refused_or_physical(cell, dt_safety, mu, n_at_02=200):
    """Above the limit: refused at construction (ValueError naming dt_safety); at or below it:
    physical under BIAXIAL at the same strain rate in time. Returns the limit."""
    limit = limit_of(cell, mu=mu)
    f = limit if dt_safety == "limit" else dt_safety
    if f > limit:
        with pytest.raises(ValueError, match=r"^dt_safety: .*allowed: 0 < value <= .*stability limit"):
            rebuild(cell, mu=mu, dt_safety=f)
    else:
        c = rebuild(cell, mu=mu, dt_safety=f)
        assert_physical(drive(c, BIAXIAL, int(round(n_at_02 * 0.2 / f))))
    return limit


@pytest.mark.parametrize("mu", [0.0, 0.5, 100.0])
@pytest.mark.parametrize("dt_safety", [0.01, 0.2, 0.3, "limit", 0.4, 0.6, 1.0])
def test_friction_and_time_step_matrix(discs, mu, dt_safety):
    """Friction 0 .. 100 x time step 0.01 .. 1 x critical, at the same strain rate: physical up
    to the packing stability limit (0.31 x dt_critical with local damping 0.3, restitution 0.5);
    refused above it. Before the limit existed, 0.5-0.6 x gained energy without any error
    (random discs: from 0.42 x at mu = 100, 0.5 x at mu = 0.5, 0.55 x at mu = 0)."""
    limit = refused_or_physical(discs[0], dt_safety, mu)
    assert 0.3 <= limit < 0.4  # the defaults (0.2) and the fast preset (0.3) are inside


@pytest.fixture(scope="module")
def hex_lattice():
    """36 equal discs in a hexagonal lattice (6 contacts each, the densest packing), squeezed by
    1e-3 and relaxed with sticking contacts."""
    from cell_samples import hex_cell

    c = hex_cell(nx=6, ny=6, squeeze=1e-3, kn=KN, kt=KN, mu=100.0)
    c.relax()
    return c


def lattice_growth(base, ratio, mu, damping, restitution, fcc=False, steps=3000):
    """Kinetic energy after ``steps`` steps at ratio x dt_stable over its start (a perturbation of
    1e-6 in every velocity component, 2e-6 in every angular one); inf for an OverlapError."""
    law = ContactLaw("linear", kn=KN, kt=KN, mu=mu, restitution=restitution)
    if fcc:
        st = State.create(base["pos"], law=law)
        sim = Simulation(
            disc_bank([0.5], dim=3),
            st,
            law,
            cell=PeriodicCell(base["h"]),
            dt_safety=0.01,
            local_damping=damping,
        )
    else:
        st = base.sim.state.copy()
        st.mu[:] = mu
        sim = Simulation(
            base.sim.bank,
            st,
            law,
            cell=PeriodicCell(base.sim.cell.h.copy()),
            dt_safety=0.01,
            local_damping=damping,
        )
    sim.dt = ratio * sim.dt_stable  # past the constructor's check
    rng = np.random.default_rng(0)
    st.vel[:] += 1e-6 * rng.normal(size=st.vel.shape)
    sim.set_angular_velocity(st.omega + 2e-6 * rng.normal(size=st.omega.shape))
    k0 = sim.kinetic_energy(synchronized=False)
    try:
        sim.step(steps)
    except OverlapError:
        return np.inf
    return sim.kinetic_energy(synchronized=False) / k0


# (mu, local damping, restitution, the ratio to dt_stable at which it is surely unstable)
ONSETS = [(0.5, 0.3, 0.5, 1.02), (0.0, 0.0, 0.1, 1.02), (0.0, 0.7, 0.1, 1.05), (100.0, 0.3, 0.5, 1.3)]


@pytest.mark.parametrize("mu,damping,restitution,above", ONSETS)
def test_stability_limit_is_the_densest_packing_onset(hex_lattice, mu, damping, restitution, above):
    """dt_stable is not a safety factor but the onset of instability of the densest packing:
    the hexagonal lattice is stable at 0.98 x dt_stable (its perturbation decays or stays) and
    blows up by 1.05 x (x 1e10 in 3000 steps), for the rotational (gear) modes of contacts that
    stick until they slide (mu = 0.5) as for the normal modes with a strong dashpot (restitution
    0.1), undamped or with local damping 0.7. Contacts that never slide (mu = 100) go unstable
    a little later (measured: 1.05-1.2 x), through overlaps (OverlapError)."""
    assert lattice_growth(hex_lattice, 0.98, mu, damping, restitution) < 1.0
    assert lattice_growth(hex_lattice, above, mu, damping, restitution) > 1e6


@pytest.mark.parametrize("mu,damping,restitution,above", [ONSETS[0], ONSETS[1], ONSETS[3]])
def test_stability_limit_is_the_densest_packing_onset_3d(mu, damping, restitution, above):
    """The same for 32 spheres in a face-centred cubic lattice (12 contacts each)."""
    a = 1.0 - 1e-3
    basis = np.array([[0, 0, 0], [0.5, 0.5, 0], [0.5, 0, 0.5], [0, 0.5, 0.5]]) * np.sqrt(2) * a
    pos = (
        np.array(
            [
                np.array([i, j, k]) * np.sqrt(2) * a + b
                for i in range(2)
                for j in range(2)
                for k in range(2)
                for b in basis
            ]
        )
        + 0.1
    )
    base = {"pos": pos, "h": np.eye(3) * 2 * np.sqrt(2) * a}
    assert lattice_growth(base, 0.98, mu, damping, restitution, fcc=True) < 1.0
    assert lattice_growth(base, above, mu, damping, restitution, fcc=True) > 1e6


@pytest.fixture(scope="module")
def ellipses():
    return packed_ellipses(0.5)


@pytest.mark.parametrize("mu", [0.0, 100.0])
@pytest.mark.parametrize("dt_safety", [0.2, "limit", 0.4, 0.7, 1.0])
def test_levelset_friction_and_time_step_matrix(ellipses, mu, dt_safety):
    """The same matrix for level-set ellipses (aspect 0.5, volumetric law; 0.7 x used to gain
    energy at mu = 0)."""
    refused_or_physical(ellipses[0], dt_safety, mu)


@pytest.mark.parametrize("mu", [0.5, 100.0])
@pytest.mark.parametrize("ratio", [0.1, 1.0, 10.0])
def test_normal_to_tangential_stiffness_ratio(discs, ratio, mu):
    """kn/kt from 0.1 to 10, sliding and sticking, at the edge of the envelope (the stability
    limit): the critical step accounts for the stiffer of the two."""
    cell, _ = discs
    c = rebuild(cell, mu=mu, kt=KN / ratio, dt_safety=limit_of(cell, mu=mu, kt=KN / ratio))
    assert_physical(drive(c, BIAXIAL, 130))


def isotropic_servo(cell, pressure, steps=2000, tol=0.02):
    """Servo the normal stresses to -pressure (shear to 0); returns the last response."""
    target = np.array([-pressure, -pressure, 0.0])
    for _ in range(steps // 200):
        r = cell.deform(None, stress_target=target, steps=200)
        if abs(r.diagnostics["p"] / pressure - 1) < tol and r.indicators["unbalanced_force"] < 0.05:
            break
    return r


CONTRAST = np.where(np.arange(16) % 2 == 0, KN, KN / 1000.0)  # every other grain 1000x softer


def test_stiffness_contrast_between_grains(discs):
    """Per-grain kn differing by 1000x (pairs take the harmonic mean): servo to a pressure the
    soft grains carry (overlaps ~ 1 % of d), then shearing, stays physical."""
    cell, _ = discs
    c = rebuild(cell, kn=CONTRAST, kt=CONTRAST, dt_safety=0.2)
    r = isotropic_servo(c, P0 / 100)
    assert r.diagnostics["p"] == pytest.approx(P0 / 100, rel=0.05)
    assert_physical(drive(c, BIAXIAL, 200))


def test_stiffness_contrast_overloaded_soft_grains_stop_clearly(discs):
    """The same contrast at 10x the pressure the soft grains can carry: overlaps pass
    max_overlap and the run stops with OverlapError."""
    cell, _ = discs
    c = rebuild(cell, kn=CONTRAST, kt=CONTRAST, dt_safety=0.2)
    with pytest.raises(OverlapError, match="max_overlap"):
        isotropic_servo(c, P0 * 10, steps=4000, tol=1e-9)


# --------------------------------------------------------------------------------------------
# time step limits
# --------------------------------------------------------------------------------------------


def test_time_step_above_the_stability_limit_is_refused(discs):
    cell, _ = discs
    sim = cell.sim
    assert sim.dt_stable < 0.4 * sim.dt_critical
    for dt in (1.01 * sim.dt_stable, sim.dt_critical):
        with pytest.raises(ValueError, match=r"^dt: .*stability limit.*critical time step.*allowed"):
            rebuild(cell, dt=dt)
    assert rebuild(cell, dt=sim.dt_stable).sim.dt == sim.dt_stable  # exactly at the limit: accepted


def small_dt_consolidation(shape, dt_safety, servo_gain=0.1, max_steps=None):
    """Consolidation at a small time step; max_steps None = ~2 x what it needs (measured:
    ellipses at 0.05: 9000 steps, discs at 0.01: 29600)."""
    if shape == "ellipse":
        bank = pack_templates([GrainTemplate.from_levelset(shapes.ellipse(0.5, 0.35, cells_across=24))])
        law = ContactLaw("volumetric", kn=1e6, kt=1e6, mu=0.5, restitution=0.5)
        n, phi0 = 10, 0.35
    else:
        bank, law, n, phi0 = (
            disc_bank([0.5]),
            ContactLaw("linear", kn=KN, kt=KN, mu=0.5, restitution=0.5),
            16,
            0.5,
        )
    spec = PackingSpec(
        n=n, sizes=SizeDistribution("uniform", low=0.8, high=1.2), seed=0, initial_solid_fraction=phi0
    )
    cell = generate(bank, spec, law, dt_safety=dt_safety, local_damping=0.3)
    if max_steps is None:
        max_steps = 20000 if shape == "ellipse" else 60000
    return consolidate(cell, P0, compaction_mu=0.05, max_steps=max_steps, servo_gain=servo_gain)


SMALL_DT = [("ellipse", 0.05), ("disc", 0.01)]


@pytest.mark.parametrize("shape,dt_safety", SMALL_DT)
def test_consolidation_at_a_small_time_step(shape, dt_safety):
    """The servo's gain is per servo time max(dt, 0.2 dt_critical), not per DEM step. Per step it
    grew as 1 / dt in time: at 0.05 x 10 ellipses stalled at p ~ 2 (target 100) for 20000 steps,
    at 0.01 x 16 discs never settled (p jumping between 0 and 600 with 1-2 contacts)."""
    assert small_dt_consolidation(shape, dt_safety)["p"] == pytest.approx(P0, rel=0.02)


def test_servo_strain_rate_does_not_depend_on_the_time_step(discs):
    """The same packing and stress error: the servo's velocity gradient (strain rate in time) is
    the same at every dt_safety up to 0.2; above, the gain stays per step (the strain per step
    is that of 0.2)."""
    cell, _ = discs
    target = np.array([-1.01 * P0, -1.01 * P0, 0.0])  # a small error: below the servo's cap
    rates = {}
    for f in (0.01, 0.05, 0.2, 0.3):
        c = rebuild(cell, dt_safety=f)
        c.sim.compute_forces()
        c.deform(None, stress_target=target, steps=1)
        rates[f] = c.sim.velocity_gradient
    assert np.abs(rates[0.2]).max() * c.sim.dt < c.knobs.max_servo_strain  # not capped
    tol = 1e-3 * np.abs(rates[0.2]).max()  # the first step's new tangential forces differ by k_t v dt
    for f in (0.01, 0.05):  # per DEM step this was 20 x and 4 x the rate at 0.2
        assert np.allclose(rates[f], rates[0.2], rtol=0, atol=tol)
    assert np.allclose(rates[0.3] * 0.3, rates[0.2] * 0.2, rtol=0, atol=0.3 * tol)


def test_disc_consolidation_at_the_stability_limit():
    """dt at the stability limit while consolidating: reaches the target; dt_critical (which
    used to overshoot to an OverlapError) is refused naming dt_safety."""
    law = ContactLaw("linear", kn=KN, kt=KN, mu=0.5, restitution=0.5)
    spec = PackingSpec(
        n=16, sizes=SizeDistribution("uniform", low=0.8, high=1.2), seed=0, initial_solid_fraction=0.5
    )
    limit = generate(disc_bank([0.5]), spec, law, local_damping=0.3).sim.max_dt_safety
    assert small_dt_consolidation("disc", limit)["p"] == pytest.approx(P0, rel=0.02)
    with pytest.raises(ValueError, match="dt_safety"):
        small_dt_consolidation("disc", 1.0)


@pytest.mark.parametrize(
    "kw,name",
    [
        ({"dt": float("nan")}, "dt"),
        ({"dt": -1e-4}, "dt"),
        ({"dt_safety": 0.0}, "dt_safety"),
        ({"dt_safety": 1.5}, "dt_safety"),
        ({"dt_safety": 0.5}, "dt_safety"),
        ({"dt_safety": float("nan")}, "dt_safety"),
        ({"max_overlap": 0.0}, "max_overlap"),
        ({"max_overlap": 2.0}, "max_overlap"),
        ({"local_damping": 1.0}, "local_damping"),
    ],
)
def test_bad_engine_knobs_are_refused(discs, kw, name):
    cell, _ = discs
    with pytest.raises(ValueError, match=name):
        rebuild(cell, **kw)


# --------------------------------------------------------------------------------------------
# confinement
# --------------------------------------------------------------------------------------------


def capped(cell, per_step=1e-3):
    """The cell with its servo's strain per step capped (CellKnobs.max_servo_strain_rate)."""
    cell.knobs = CellKnobs(max_servo_strain_rate=per_step / cell.sim.dt)
    return cell


@pytest.mark.parametrize("pressure", [P0 * 1e-3, P0 * 1e-2, P0, P0 * 10])
def test_confinement_from_nearly_zero_to_high(discs, pressure):
    """Servo the consolidated packing to p from 1e-3 x to 10 x the reference (overlaps from
    1e-6 d to 1 % of d) with the default knobs, then shear it: physical."""
    cell, _ = discs
    c = rebuild(cell, dt_safety=0.2)
    r = isotropic_servo(c, pressure)
    assert r.diagnostics["p"] == pytest.approx(pressure, rel=0.05)
    assert_physical(drive(c, BIAXIAL, 200))


@pytest.mark.parametrize("pressure", [P0 * 20, P0 * 50])
def test_high_confinement_with_capped_servo(discs, pressure):
    """20 x and 50 x (overlaps up to ~0.2 r): reached once the servo's strain per step is capped
    at 1e-3, then sheared physically (or stopped by max_overlap while shearing)."""
    cell, _ = discs
    c = capped(rebuild(cell, dt_safety=0.2))
    r = isotropic_servo(c, pressure)
    assert r.diagnostics["p"] == pytest.approx(pressure, rel=0.05)
    physical_or_clear_error(lambda: drive(c, BIAXIAL, 200))


def test_zero_confinement_granular_gas_stays_physical(discs):
    """Expanded until no contact is left (p = 0), then sheared: a granular gas, stress 0."""
    cell, _ = discs
    c = rebuild(cell, dt_safety=0.2)
    c.deform(np.array([0.05, 0.05, 0.0]), steps=200)
    assert c.response().diagnostics["n_contacts"] == 0
    out = drive(c, BIAXIAL, 200)
    assert_physical(out)
    assert np.abs(out["stress"]).max() < 1e-3 * P0


def loose_discs():
    law = ContactLaw("linear", kn=KN, kt=KN, mu=0.5, restitution=0.5)
    spec = PackingSpec(
        n=16, sizes=SizeDistribution("uniform", low=0.8, high=1.2), seed=1, initial_solid_fraction=0.5
    )
    return generate(disc_bank([0.5]), spec, law, local_damping=0.3)


@pytest.mark.parametrize("pressure", [P0 * 100, P0 * 1000])
@pytest.mark.parametrize("start", ["consolidated", "loose"])
def test_confinement_beyond_the_overlap_bound_stops_clearly(discs, pressure, start):
    """p d / kn ~ 0.1 .. 1: the contact forces need overlaps beyond max_overlap = 0.25 r; with
    the servo capped the cell compresses until OverlapError naming max_overlap."""
    if start == "loose":
        c = capped(loose_discs())
        with pytest.raises(OverlapError, match="max_overlap"):
            consolidate(c, pressure, compaction_mu=0.1, max_steps=20000)
    else:
        c = capped(rebuild(discs[0], dt_safety=0.2))
        with pytest.raises(OverlapError, match="max_overlap"):
            isotropic_servo(c, pressure, steps=20000, tol=1e-9)


def test_default_servo_reaches_20x_pressure(discs):
    """The default servo caps its strain per servo time (CellKnobs.max_servo_strain, 3e-2).
    Unbounded, (target - sig) / M gave |L| dt ~ 1 in one step when the target was far from the
    stress: 20 x P0 from a consolidated packing overshot to an OverlapError at the first step."""
    c = rebuild(discs[0], dt_safety=0.2)
    assert c.knobs.max_servo_strain_rate is None
    r = isotropic_servo(c, P0 * 20)
    assert r.diagnostics["p"] == pytest.approx(P0 * 20, rel=0.05)


@pytest.mark.parametrize("pressure", [P0 * 500, P0 * 1000])
def test_default_servo_beyond_the_overlap_bound_stops_clearly(pressure):
    """Unbounded, 500 x P0 from a loose packing collapsed h (LinAlgError 'Singular matrix') and
    1000 x flipped it every step (stress 0, RuntimeError after max_steps)."""
    with pytest.raises(OverlapError, match="max_overlap"):
        consolidate(loose_discs(), pressure, compaction_mu=0.1, max_steps=4000)


def test_servo_that_would_invert_the_cell_is_refused():
    """With the cap lifted (explicitly) the servo may ask for a strain of order 1 per step: the
    step that would reverse the cell (det(h) <= 0, or h flipped through 0 as a 2D isotropic
    strain of -180 per step does with det > 0) is refused, naming the cause."""
    c = loose_discs()
    c.knobs = CellKnobs(servo_gain=0.9, max_servo_strain_rate=1e9)
    with pytest.raises(ValueError, match=r"inside out.*det\(I \+ L dt\).*allowed"):
        for _ in range(20):
            c.deform(None, stress_target=np.array([-P0 * 1e4, -P0 * 1e4, 0.0]), steps=10)
    assert np.linalg.det(c.sim.cell.h) > 0


def test_strain_increment_that_would_invert_the_cell_is_refused(discs):
    c = rebuild(discs[0], dt_safety=0.2)
    with pytest.raises(ValueError, match=r"inside out.*det\(I \+ L dt\).*strain_increment"):
        c.deform(np.array([-1.5, 0.0, 0.0]), steps=1)


# --------------------------------------------------------------------------------------------
# shapes and grids
# --------------------------------------------------------------------------------------------


def packed_ellipses(
    aspect, cells_across=None, n=10, node_fraction=0.08, seed=2, pressure=P0, max_steps=20000
):
    """Consolidated level-set ellipses (semi-axes 0.5 d, 0.5 aspect d), volumetric law.

    cells_across None: max(24, 8 / aspect), i.e. at least 8 cells across the minor axis (fewer
    make the contact forces of thin grains non-conservative: see test_thin_grains_need_8_cells)."""
    if cells_across is None:
        cells_across = max(24, int(np.ceil(8 / aspect)))
    tpl = GrainTemplate.from_levelset(
        shapes.ellipse(0.5, 0.5 * aspect, cells_across=cells_across), max_node_spacing_fraction=node_fraction
    )
    law = ContactLaw("volumetric", kn=1e6, kt=1e6, mu=0.5, restitution=0.5)
    # bounding circles must fit at the start: solid fraction ~ aspect x 0.45
    spec = PackingSpec(
        n=n,
        sizes=SizeDistribution("uniform", low=0.8, high=1.2),
        seed=seed,
        initial_solid_fraction=0.45 * aspect,
    )
    cell = generate(pack_templates([tpl]), spec, law, local_damping=0.3)
    summary = consolidate(cell, pressure, compaction_mu=0.1, max_steps=max_steps)
    return cell, summary


@pytest.mark.parametrize("aspect", [1.0, 0.5, 0.2])
def test_aspect_ratio_down_to_0p2(aspect):
    cell, summary = packed_ellipses(aspect)
    assert summary["p"] == pytest.approx(P0, rel=0.02)
    assert_physical(drive(cell, BIAXIAL, 200))


@pytest.mark.parametrize("cells_across,drift", [(24, None), (40, 0.05)])
def test_thin_grains_need_8_cells_across_the_minor_axis(cells_across, drift):
    """Frictionless, undamped, elastic 0.2 ellipses at rest in a jammed packing: the energy must
    stay constant. With 8 cells across the minor axis (40 across) it does within 5 % (0.4-3.3 %
    over seeds 0-4); with 4.8 (24) the bilinear level set's forces are not conservative and the
    energy drifts by 5-200 % in 5000 steps (70 % for seed 2; consolidation may stall)."""
    tpl = GrainTemplate.from_levelset(shapes.ellipse(0.5, 0.1, cells_across=cells_across))
    law = ContactLaw("volumetric", kn=1e6, kt=1e6, mu=0.5, restitution=0.5)
    spec = PackingSpec(
        n=10, sizes=SizeDistribution("uniform", low=0.8, high=1.2), seed=2, initial_solid_fraction=0.09
    )
    cell = generate(pack_templates([tpl]), spec, law, local_damping=0.3)
    try:
        consolidate(cell, P0, compaction_mu=0.1, max_steps=6000)
    except RuntimeError:
        assert drift is None  # only the coarse grid may stall
    elastic = ContactLaw("volumetric", kn=1e6, kt=1e6, mu=0.0, restitution=1.0)
    st = cell.sim.state.copy()
    st.mu[:] = 0.0
    sim = Simulation(cell.sim.bank, st, elastic, cell=PeriodicCell(cell.sim.cell.h.copy()))
    e0 = energy(sim)
    worst = 0.0
    for _ in range(10):
        sim.step(500)
        worst = max(worst, abs(energy(sim) / e0 - 1))
    if drift is None:
        assert worst > 0.2  # documents the limit: if this starts to hold, update docs/tradeoffs.md
    else:
        assert worst < drift


def test_elongated_grains_need_a_dilute_start():
    """Aspect 0.2 at the discs' initial solid fraction: the bounding circles cannot be placed;
    the error says what to change."""
    tpl = GrainTemplate.from_levelset(shapes.ellipse(0.5, 0.1, cells_across=24))
    law = ContactLaw("volumetric", kn=1e6, kt=1e6, mu=0.5)
    spec = PackingSpec(n=10, seed=2, initial_solid_fraction=0.45)
    with pytest.raises(RuntimeError, match="initial_solid_fraction"):
        generate(pack_templates([tpl]), spec, law)


@pytest.mark.parametrize("shape", ["disc", "ellipse"])
@pytest.mark.parametrize("cells_across", [4, 8, 30, 100])
def test_grid_resolution_collision(shape, cells_across):
    """Frictionless elastic off-centre collision of two level-set grains on grids of 4 to 100
    cells across: mass properties close to exact, energy within 5 % throughout, no NaN."""
    ls = (
        shapes.disc(0.5, cells_across=cells_across)
        if shape == "disc"
        else shapes.ellipse(0.5, 0.25, cells_across=cells_across)
    )
    tpl = GrainTemplate.from_levelset(ls)
    exact = np.pi * 0.25 * (1.0 if shape == "disc" else 0.5)
    assert tpl.volume == pytest.approx(exact, rel=0.03 if cells_across < 8 else 0.005)
    law = ContactLaw("volumetric", kn=1e6, kt=1e6, mu=0.0, restitution=1.0)
    st = State.create([[0.0, 0.0], [1.1, 0.15]], law=law, orient=[[0.2], [1.0]])
    st.vel[0, 0], st.vel[1, 0] = 1.0, -1.0
    sim = Simulation(pack_templates([tpl]), st, law, dt_safety=0.1)
    e0, v0 = energy(sim), st.vel.copy()
    worst = 0.0
    for _ in range(200):  # 2000 steps: the collision is over after ~1300
        sim.step(10)
        worst = max(worst, abs(energy(sim) / e0 - 1))
    assert np.abs(st.vel - v0).max() > 0.3  # they did collide
    assert np.all(np.isfinite(st.pos)) and np.all(np.isfinite(st.vel))
    assert worst < 0.05


@pytest.mark.parametrize("cells_across", [12, 100])
def test_grid_resolution_packing(cells_across):
    """A packing of ellipses (aspect 0.5) on a coarse (6 cells across the minor axis) and the
    finest grid: consolidates and shears physically. On coarser grids the bilinear level set's
    contact forces are not conservative enough for a small packing to settle every time: it can
    keep moving at a steady unbalanced-force ratio (benchmarks/engine_accuracy.py --settling
    counts the seeds that settle)."""
    cell, summary = packed_ellipses(0.5, cells_across=cells_across, max_steps=20000)
    assert summary["p"] == pytest.approx(P0, rel=0.02)
    assert_physical(drive(cell, BIAXIAL, 200))


@pytest.mark.parametrize("cells_across", [3, 2.5])
def test_grid_too_coarse_is_refused(cells_across):
    with pytest.raises(ValueError, match="cells_across"):
        shapes.ellipse(0.5, 0.25, cells_across=cells_across)


# --------------------------------------------------------------------------------------------
# strain increments on a Cell and load reversal
# --------------------------------------------------------------------------------------------


def test_tiny_strain_increment_is_linear():
    """1e-9 on a relaxed hexagonal lattice: the stress change is C : de within 1 % (no round-off
    floor), and the same as 1e-6 scaled."""
    from cell_samples import hex_cell

    cell = hex_cell()
    cell.knobs = CellKnobs(steps_per_increment=100)
    D = cell.response(tangent="contact").tangent
    s0 = cell.response().stress
    snap = cell.snapshot()
    de = np.array([1.0, -0.5, 0.3])
    ds = {}
    for h in (1e-9, 1e-6):
        ds[h] = cell.deform(h * de).stress - s0
        cell.restore(snap)
        assert np.linalg.norm(ds[h] - h * D @ de) < 0.01 * np.linalg.norm(h * D @ de)
    assert np.allclose(ds[1e-9] * 1e3, ds[1e-6], rtol=1e-3, atol=1e-3 * np.abs(ds[1e-6]).max())


@pytest.mark.parametrize("de", [1e-9, 1e-1, -1e-1])
@pytest.mark.parametrize("steps", [20, 200])
def test_strain_increment_extremes_on_a_cell(discs, de, steps):
    """One increment of 1e-9 or 1e-1 (compression or extension) in 20 or 200 steps."""
    cell, _ = discs
    c = rebuild(cell, dt_safety=0.2)
    c.knobs = CellKnobs(steps_per_increment=steps)
    snap = c.snapshot()
    s_still = c.deform(np.zeros(3)).stress  # the residual dynamics of the packing alone
    c.restore(snap)
    try:
        r = c.deform(-de * np.array([0.5, 1.0, 0.0]))  # de > 0: compression
    except OverlapError as e:
        assert "max_overlap" in str(e)
        return
    assert np.all(np.isfinite(r.stress)) and np.all(np.isfinite(c.sim.state.pos))
    if abs(de) < 1e-6:
        # against the same steps without strain: a change of order E de, far below 1e-3 p
        assert np.abs(r.stress - s_still).max() < 1e-3 * P0
    elif de > 0:
        assert -r.stress[1] > 10 * P0  # 10 % compression: a much higher stress (no OverlapError)
    else:
        assert np.abs(r.stress).max() < 0.5 * P0  # 10 % extension: the contacts open


def test_strain_increment_nan_is_refused(discs):
    cell, _ = discs
    with pytest.raises(ValueError, match="strain_increment"):
        cell.deform(np.array([np.nan, 0.0, 0.0]))


@pytest.mark.parametrize("grains", ["disc", "ellipse"])
def test_load_reversal(discs, grains):
    """Biaxial compression by 1 % (lateral stress held), then extension back by 1 %: the stress
    goes back towards the start at once, no NaN; and in strain control a closed cycle dissipates
    (work in >= energy stored)."""
    if grains == "disc":
        cell = rebuild(discs[0], dt_safety=0.2)
    else:
        cell, _ = packed_ellipses(0.6, n=10)
    cell.knobs = CellKnobs(steps_per_increment=100)
    snap = cell.snapshot()
    s0 = cell.response().stress
    target = np.array([-P0, np.nan, np.nan])
    for _ in range(10):
        r = cell.deform(np.array([0.0, -1e-3, 0.0]), stress_target=target)
    peak = r.stress
    r = cell.deform(np.array([0.0, 1e-3, 0.0]), stress_target=target)
    assert r.stress[1] > peak[1] + 0.1 * (s0[1] - peak[1])  # the first unloading step unloads
    for _ in range(9):
        r = cell.deform(np.array([0.0, 1e-3, 0.0]), stress_target=target)
    assert np.all(np.isfinite(r.stress))
    assert peak[1] < s0[1] - 0.5 * P0  # the compression loaded it
    assert np.linalg.norm(r.stress - s0) < 0.5 * np.linalg.norm(peak - s0)
    cell.restore(snap)
    e0 = energy(cell.sim)
    a = drive(cell, np.array([0.005, -0.01, 0.0]), 300)
    b = drive(cell, np.array([-0.005, 0.01, 0.0]), 300)
    assert_physical(a)
    assert_physical(b)
    assert energy(cell.sim) - e0 <= a["W"] + b["W"] + 1e-9


def test_relaxation_keeps_the_controlled_stress(discs):
    """CellKnobs.relax under mixed control keeps servoing the stress-controlled components (it
    used to freeze the cell and drop the targets: the lateral stress went from -100 to -200
    within 10 increments of a drained biaxial test, biasing the peak friction angle by ~7 deg)."""
    c = rebuild(discs[0], dt_safety=0.2)
    c.knobs = CellKnobs(steps_per_increment=50, relax=True, unbalanced_tol=0.01)
    target = np.array([-P0, np.nan, np.nan])
    for _ in range(10):
        r = c.deform(np.array([0.0, -2e-3, 0.0]), stress_target=target)
    assert r.stress[0] == pytest.approx(-P0, rel=0.05)


def test_relaxation_by_servo_increments_keeps_the_controlled_stress(discs):
    """The workaround: relax with zero strain increments under the same stress target."""
    c = rebuild(discs[0], dt_safety=0.2)
    c.knobs = CellKnobs(steps_per_increment=50)
    target = np.array([-P0, np.nan, np.nan])
    for _ in range(10):
        r = c.deform(np.array([0.0, -2e-3, 0.0]), stress_target=target)
        for _ in range(40):
            if r.indicators["unbalanced_force"] < 0.01:
                break
            r = c.deform(np.zeros(3), stress_target=target, steps=50)
    assert r.stress[0] == pytest.approx(-P0, rel=0.05)
