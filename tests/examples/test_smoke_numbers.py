"""Every example (but the FE² ones) runs at its smoke size, and its documented number is in range."""

import pytest

from example_runs import EXAMPLES


@pytest.mark.parametrize("name", EXAMPLES)
def test_smoke_run_and_its_documented_number(example, name):
    ex = example(name)
    assert isinstance(ex.out, dict) and ex.out
    if hasattr(ex.module, "SMOKE_RANGE"):
        lo, hi = ex.module.SMOKE_RANGE
        assert lo <= ex.out["number"] <= hi, (name, ex.out["number"])
