"""Packings: random polydisperse generation and isotropic consolidation under servo control.

``generate`` places grains drawn from templates at random, non-overlapping positions (bounding
spheres) in a periodic cell (or a box) at a low initial solid fraction; ``consolidate`` then
compresses them isotropically with the cell's stress servo to a target pressure. Density is set
by the friction used while compressing: low friction gives a dense packing, high friction a
loose one (``compaction_mu``); the working friction is restored afterwards.

Sizes: ``SizeDistribution`` (uniform, lognormal, or a grading curve of sizes and mass-passing
fractions), as equivalent diameters; each grain's template is scaled to its sampled diameter.
Everything is seeded.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field

import numpy as np

from .cell import Cell, box_walls
from .engine import ContactLaw, PeriodicCell, Simulation, State


@dataclass(frozen=True)
class SizeDistribution:
    """Equivalent diameters. kind: "uniform" (low, high), "lognormal" (mean, std of d), or
    "grading" (sizes ascending, passing fractions by volume in [0, 1] ascending)."""

    kind: str = "uniform"
    low: float = 1.0
    high: float = 1.0
    mean: float = 1.0
    std: float = 0.0
    sizes: tuple = ()
    passing: tuple = ()

    def __post_init__(self):
        if self.kind not in ("uniform", "lognormal", "grading"):
            raise ValueError(f"sizes.kind: {self.kind!r}; allowed: 'uniform', 'lognormal', 'grading'")
        if self.kind == "uniform" and not (0 < self.low <= self.high):
            raise ValueError(f"sizes.low/high: {self.low}, {self.high}; allowed: 0 < low <= high")
        if self.kind == "lognormal" and not (self.mean > 0 and self.std >= 0):
            raise ValueError(f"sizes.mean/std: {self.mean}, {self.std}; allowed: mean > 0, std >= 0")
        if self.kind == "grading":
            s, p = np.asarray(self.sizes, float), np.asarray(self.passing, float)
            if (
                s.size < 2
                or s.shape != p.shape
                or np.any(np.diff(s) <= 0)
                or np.any(np.diff(p) < 0)
                or p[0] < 0
                or p[-1] != 1
                or np.any(s <= 0)
            ):
                raise ValueError(
                    "sizes.sizes/passing: need >= 2 ascending sizes > 0 and non-decreasing passing "
                    f"fractions ending at 1; got sizes={self.sizes}, passing={self.passing}"
                )

    def sample(self, rng, n, dim) -> np.ndarray:
        if self.kind == "uniform":
            return rng.uniform(self.low, self.high, n)
        if self.kind == "lognormal":
            if self.std == 0:
                return np.full(n, self.mean)
            s2 = np.log(1 + (self.std / self.mean) ** 2)
            return rng.lognormal(np.log(self.mean) - 0.5 * s2, np.sqrt(s2), n)
        # grading curve by volume -> by number: weight each size class by 1/d^dim
        s, p = np.asarray(self.sizes, float), np.asarray(self.passing, float)
        u = rng.uniform(0, 1, 4 * n + 16)
        d = np.interp(u, p, s)  # volume-weighted samples
        w = d ** (-float(dim))
        w /= w.sum()
        return rng.choice(d, size=n, p=w)


def equivalent_diameter(volume, dim) -> np.ndarray:
    v = np.asarray(volume, float)
    return 2.0 * np.sqrt(v / np.pi) if dim == 2 else (6.0 * v / np.pi) ** (1.0 / 3.0)


@dataclass(frozen=True)
class PackingSpec:
    """What to generate. fractions: probability of each template in the bank (None = equal)."""

    n: int
    sizes: SizeDistribution = field(default_factory=SizeDistribution)
    fractions: tuple | None = None
    initial_solid_fraction: float = 0.3
    aspect: tuple | None = None  # cell side ratios (None = cube/square)
    seed: int = 0
    random_orientation: bool = True

    def __post_init__(self):
        if self.n < 1:
            raise ValueError(f"packing.n: {self.n}; allowed: >= 1")
        if not (0 < self.initial_solid_fraction < 0.6):
            raise ValueError(
                f"packing.initial_solid_fraction: {self.initial_solid_fraction}; allowed: (0, 0.6)"
            )


def generate(bank, spec: PackingSpec, law: ContactLaw, density=1.0, mode="periodic", **sim_kw) -> Cell:
    """Random non-overlapping placement in a periodic cell (mode "periodic") or a box ("box")."""
    rng = np.random.default_rng(spec.seed)
    dim = bank.dim
    nt = bank.radius.shape[0]
    frac = np.full(nt, 1.0 / nt) if spec.fractions is None else np.asarray(spec.fractions, float)
    if frac.shape != (nt,) or np.any(frac < 0) or not np.isclose(frac.sum(), 1.0):
        raise ValueError(
            f"packing.fractions: {spec.fractions}; allowed: {nt} non-negative numbers summing to 1"
        )
    tmpl = rng.choice(nt, size=spec.n, p=frac)
    d = spec.sizes.sample(rng, spec.n, dim)
    deq = equivalent_diameter(bank.volume, dim)
    scale = d / deq[tmpl]
    # big grains first (random sequential addition packs better that way); stable for determinism
    order = np.argsort(-scale, kind="stable")
    tmpl, scale = tmpl[order], scale[order]
    vs = float(np.sum(bank.volume[tmpl] * scale**dim))
    ratios = np.ones(dim) if spec.aspect is None else np.asarray(spec.aspect, float)
    if ratios.shape != (dim,) or np.any(ratios <= 0):
        raise ValueError(f"packing.aspect: {spec.aspect}; allowed: {dim} positive side ratios")
    vol = vs / spec.initial_solid_fraction
    side = ratios * (vol / np.prod(ratios)) ** (1.0 / dim)
    rad = bank.radius[tmpl] * scale
    if np.any(side <= 2 * rad.max() * 1.05):
        raise ValueError(
            f"packing: a cell of side {side.min():.4g} cannot hold a grain of bounding diameter "
            f"{2 * rad.max():.4g}; allowed: more grains or a lower initial_solid_fraction"
        )
    pos = np.zeros((spec.n, dim))
    periodic = mode == "periodic"
    # cell-list accelerated rejection sampling
    cs = 2.0 * rad.max()
    nb = np.maximum(1, (side // cs).astype(int))
    buckets: dict = {}
    for g in range(spec.n):
        for _attempt in range(20000):
            if periodic:
                x = rng.uniform(0, 1, dim) * side
            else:
                x = rad[g] + rng.uniform(0, 1, dim) * (side - 2 * rad[g])
            b = tuple((x // (side / nb)).astype(int) % nb)
            ok = True
            for off in np.ndindex(*(3,) * dim):
                nbk = tuple((np.array(b) + np.array(off) - 1) % nb)
                for h in buckets.get(nbk, ()):
                    dx = pos[h] - x
                    if periodic:
                        dx -= side * np.round(dx / side)
                    if dx @ dx < (rad[h] + rad[g]) ** 2:
                        ok = False
                        break
                if not ok:
                    break
            if ok:
                pos[g] = x
                buckets.setdefault(b, []).append(g)
                break
        else:
            raise RuntimeError(
                f"packing: could not place grain {g} of {spec.n} after 20000 tries; "
                "lower initial_solid_fraction"
            )
    if dim == 2:
        orient = rng.uniform(0, 2 * np.pi, (spec.n, 1)) if spec.random_orientation else np.zeros((spec.n, 1))
    else:
        orient = (
            rng.normal(size=(spec.n, 4)) if spec.random_orientation else np.tile([1.0, 0, 0, 0], (spec.n, 1))
        )
    st = State.create(pos, template=tmpl, scale=scale, density=density, law=law, orient=orient)
    if periodic:
        sim = Simulation(bank, st, law, cell=PeriodicCell(np.diag(side)), **sim_kw)
        return Cell(sim, mode="periodic")
    walls = box_walls(np.zeros(dim), side)
    sim = Simulation(
        bank, st, law, cell=PeriodicCell(np.diag(side * 1.0), periodic=(False,) * dim), walls=walls, **sim_kw
    )
    return Cell(sim, mode="box")


def consolidate(
    cell: Cell,
    pressure: float,
    compaction_mu: float | None = 0.0,
    tol=0.01,
    max_steps=400000,
    check_every=200,
    unbalanced_tol=0.02,
    progress=None,
    servo_gain=0.1,
    stall_checks: int | None = None,
) -> dict:
    """Isotropic compression to ``pressure`` (compression positive) under servo control.

    Every grain uses ``compaction_mu`` while compressing (None = keep the working friction);
    the working friction comes back before a final stress-controlled relaxation at the target.
    Done when every normal stress is within ``tol`` of the target and the unbalanced ratio (the
    larger of the unbalanced-force and -torque ratios, Cell.unbalanced) is below
    ``unbalanced_tol``. ``servo_gain`` replaces the cell's gain while consolidating (0.1: the
    cell's 0.2 can oscillate on small, widely graded packings). In box mode the walls' reactions
    are what must reach the target. Returns a summary (steps, p, void ratio, stalled).

    ``stall_checks`` (None: off) ends a phase that has the stress within ``tol`` but whose
    unbalanced ratio has not reached a new minimum for that many checks in a row: small or
    angular level-set packings can keep moving (a surface node entering and leaving a contact,
    or the non-conservative contact forces of a coarse grid) at a ratio that never falls below
    ``unbalanced_tol`` (docs/tradeoffs.md, "Safe envelope"). The summary then says
    ``stalled: True`` with the ratio reached; without it such a packing raises RuntimeError
    after ``max_steps``.
    """
    if not pressure > 0:
        raise ValueError(f"consolidate.pressure: {pressure}; allowed: > 0 (compression positive)")
    sim = cell.sim
    knobs_work = cell.knobs
    cell.knobs = dataclasses.replace(cell.knobs, servo_gain=servo_gain)
    mu_work = sim.state.mu.copy()
    if compaction_mu is not None:
        if compaction_mu < 0:
            raise ValueError(f"consolidate.compaction_mu: {compaction_mu}; allowed: >= 0")
        sim.state.mu[:] = compaction_mu
    dim, nv = cell.dim, cell.nv
    target = np.full(nv, np.nan)
    target[:dim] = -pressure
    if cell.mode == "periodic":
        target[dim:] = 0.0  # shear stresses servo-controlled to zero: an isotropic start
    if stall_checks is not None and (
        isinstance(stall_checks, bool) or not isinstance(stall_checks, int) or stall_checks < 1
    ):
        raise ValueError(
            f"consolidate.stall_checks: {stall_checks!r}; allowed: None (off) or an integer >= 1"
        )
    steps = 0
    phase = 0
    done = False
    stalled = False
    best, since_best = math.inf, 0
    while steps < max_steps:
        if cell.mode == "periodic":
            cell.deform(np.zeros(nv), stress_target=target, steps=check_every)
        else:
            _servo_walls(cell, pressure)
            sim.step(check_every)
        steps += check_every
        r = cell.response()
        sig = r.stress[:dim] if cell.mode == "periodic" else cell.wall_stress()
        err = np.max(np.abs(sig + pressure)) / pressure
        if progress is not None:
            progress(steps, r)
        unb = max(r.indicators["unbalanced_force"], r.indicators["unbalanced_torque"])
        ok = unb < unbalanced_tol
        if stall_checks is not None and err < tol and not ok:
            if unb < best:
                best, since_best = unb, 0
            else:
                since_best += 1
            if since_best >= stall_checks:
                ok = stalled = True
        if err < tol and ok:
            if phase == 0 and compaction_mu is not None:
                sim.state.mu[:] = mu_work
                phase = 1
                stalled = False
                best, since_best = math.inf, 0
                continue
            done = True
            break
    sim.state.mu[:] = mu_work
    cell.knobs = knobs_work
    if cell.mode == "periodic":
        sim.step(0, L=np.zeros((sim.state.dim, sim.state.dim)))
    else:
        for w in sim.walls:
            w.velocity[:] = 0.0
            w.target_force = None
    r = cell.response()
    ind = r.indicators
    if not done:
        unb = max(ind["unbalanced_force"], ind["unbalanced_torque"])
        raise RuntimeError(
            f"consolidate: target pressure {pressure} not reached in {max_steps} steps "
            f"(p = {r.diagnostics['p']:.4g}, unbalanced = {unb:.3g}); raise max_steps or the "
            "servo gain"
        )
    return {
        "steps": steps,
        "p": r.diagnostics["p"],
        "void_ratio": r.diagnostics["void_ratio"],
        "stress": r.stress,
        "coordination": r.diagnostics["coordination"],
        "stalled": stalled,
        "unbalanced_force": ind["unbalanced_force"],
        "unbalanced_torque": ind["unbalanced_torque"],
    }


def _servo_walls(cell: Cell, pressure: float, gain_fraction=0.002):
    """Box mode: force-controlled walls pushing with pressure x face area.

    The wall gain is per servo time (Cell.servo_time: max(dt, 0.2 dt_critical)), as the cell's
    stress servo: below the default time step the walls' speed does not grow as 1 / dt."""
    sim = cell.sim
    V = cell.volume()
    M = float(np.max(cell.modulus_estimate()))
    tau = cell.servo_time()
    for a in range(cell.dim):
        lo, hi = sim.walls[2 * a], sim.walls[2 * a + 1]
        length = abs(hi.point[a] - lo.point[a])
        area = V / length
        for w in (lo, hi):
            w.target_force = pressure * area
            # velocity per unit force error: a fraction of the length per servo time at a stress error M
            w.gain = gain_fraction * length / (M * area * tau)


def chapter2_recipe(
    n=1438,
    mode="box",
    seed=0,
    pressure=100.0,
    mu=0.5,
    kn=7.5e4,
    kt=7.5e4,
    density=1.0,
    dense=True,
    aspect=(1.0, 1.0),
    **sim_kw,
):
    """The thesis' Chapter 2 sample: polydisperse discs, mean diameter 0.6, +/-66.74 %,
    mu = 0.5, k_n = k_t = 7.5e4, hydrostatic pressure 100 (consistent units).

    aspect: the cell's side ratios (width, height); the thesis' Fig. 2.10 core is 25.3 x 22.15.
    Returns (cell, summary) after consolidation (low friction while compressing when dense).
    """
    from .engine import disc_bank

    law = ContactLaw("linear", kn=kn, kt=kt, mu=mu, restitution=0.5)
    bank = disc_bank([0.5], dim=2)  # unit-diameter disc template, scaled per grain
    sizes = SizeDistribution("uniform", low=0.6 * (1 - 0.6674), high=0.6 * (1 + 0.6674))
    spec = PackingSpec(n=n, sizes=sizes, seed=seed, initial_solid_fraction=0.5, aspect=tuple(aspect))
    sim_kw.setdefault("local_damping", 0.3)
    cell = generate(bank, spec, law, density=density, mode=mode, **sim_kw)
    summary = consolidate(cell, pressure, compaction_mu=0.0 if dense else None)
    return cell, summary
