"""consolidate's stall_checks: a packing whose unbalanced-force ratio stops improving ends with
stalled=True instead of running to max_steps (and without it, a clear RuntimeError).

The 8-ellipse packing used here used to lock into a limit cycle (a surface node entering and
leaving a contact every 75 steps, the ratio cycling between 0.03 and 0.2); since the level-set
dashpot is the pair's (issue 12) it consolidates in 3000 steps. What cannot improve now is the
ratio at its round-off floor (~1e-12): a target below it (UNREACHABLE) is never met."""

import numpy as np
import pytest

from rve import shapes
from rve.contact import ContactLaw
from rve.packing import PackingSpec, SizeDistribution, consolidate, generate
from rve.presets import apply_preset
from rve.template import GrainTemplate, pack_templates

UNREACHABLE = 1e-14  # an unbalanced-force ratio below the round-off floor of this packing


def _chattering_cell():
    """8 level-set ellipses at the fast preset's old knobs (0.08 d nodes, dt 0.25 dt_crit, float32),
    seed 0."""
    k = apply_preset("fast", {"n_grains": 8, "max_node_spacing_fraction": 0.08, "dt_safety": 0.25})
    tpl = GrainTemplate.from_levelset(
        shapes.ellipse(0.5, 0.35, cells_across=k["cells_across"]),
        max_node_spacing_fraction=k["max_node_spacing_fraction"],
    ).with_dtype(np.float32)
    law = ContactLaw("volumetric", kn=1e6, kt=1e6, mu=0.5, restitution=0.5)
    spec = PackingSpec(
        n=8, sizes=SizeDistribution("uniform", low=0.8, high=1.2), seed=0, initial_solid_fraction=0.35
    )
    return generate(pack_templates([tpl]), spec, law, dt_safety=k["dt_safety"], local_damping=0.3)


def test_a_ratio_that_stops_improving_raises_without_stall_checks():
    with pytest.raises(RuntimeError, match="not reached in 20000 steps"):
        consolidate(
            _chattering_cell(), 100.0, compaction_mu=0.05, max_steps=20000, unbalanced_tol=UNREACHABLE
        )


def test_a_ratio_that_stops_improving_ends_as_stalled_with_stall_checks():
    out = consolidate(
        _chattering_cell(),
        100.0,
        compaction_mu=0.05,
        max_steps=40000,
        stall_checks=20,
        unbalanced_tol=UNREACHABLE,
    )
    assert out["stalled"] is True
    assert out["p"] == pytest.approx(100.0, rel=0.05)
    assert UNREACHABLE < out["unbalanced_force"] < 1e-9  # the floor it would not go below
    assert out["steps"] < 40000


def test_stall_checks_leave_a_settling_packing_alone():
    k = apply_preset("fast", {"n_grains": 16})
    tpl = GrainTemplate.from_levelset(
        shapes.ellipse(0.5, 0.35, cells_across=k["cells_across"]),
        max_node_spacing_fraction=k["max_node_spacing_fraction"],
    )
    law = ContactLaw("volumetric", kn=1e6, kt=1e6, mu=0.5, restitution=0.5)
    spec = PackingSpec(
        n=16, sizes=SizeDistribution("uniform", low=0.8, high=1.2), seed=0, initial_solid_fraction=0.35
    )
    out = consolidate(
        generate(pack_templates([tpl]), spec, law, dt_safety=k["dt_safety"], local_damping=0.3),
        100.0,
        compaction_mu=0.05,
        stall_checks=20,
    )
    assert out["stalled"] is False and out["unbalanced_force"] < 0.02


@pytest.mark.parametrize("bad", [0, -3, 2.5, True])
def test_stall_checks_is_checked(bad):
    with pytest.raises(ValueError, match="stall_checks"):
        consolidate(_chattering_cell(), 100.0, stall_checks=bad)
