"""The cell tests' shared sample: 60 discs consolidated to 100 (one per test module)."""

import pytest

from rve.contact import ContactLaw
from rve.engine import disc_bank
from rve.packing import PackingSpec, SizeDistribution, consolidate, generate


@pytest.fixture(scope="module")
def packed():
    law = ContactLaw("linear", kn=1e5, kt=1e5, mu=0.5, restitution=0.5)
    spec = PackingSpec(
        n=60, sizes=SizeDistribution("uniform", low=0.8, high=1.2), seed=4, initial_solid_fraction=0.5
    )
    cell = generate(disc_bank([0.5]), spec, law, local_damping=0.3)
    summary = consolidate(cell, 100.0, compaction_mu=0.1)
    return cell, summary
