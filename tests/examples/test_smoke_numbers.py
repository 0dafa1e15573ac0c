"""Every example (but the FE² ones) runs at its smoke size, and its documented number is in range.

The FE² examples are run by the test files of ``example_runs.FE2_EXAMPLES`` (docs/testing.md,
"Examples"); the last test holds that map complete."""

import pytest

from example_runs import EXAMPLES, FE2_EXAMPLES, ROOT


@pytest.mark.parametrize("name", EXAMPLES)
def test_smoke_run_and_its_documented_number(example, name):
    ex = example(name)
    assert isinstance(ex.out, dict) and ex.out
    if hasattr(ex.module, "SMOKE_RANGE"):
        lo, hi = ex.module.SMOKE_RANGE
        assert lo <= ex.out["number"] <= hi, (name, ex.out["number"])


def test_every_example_is_in_the_smoke_test_or_named_with_the_test_file_that_runs_it():
    on_disk = {p.stem for p in (ROOT / "examples").glob("*.py")}
    assert set(EXAMPLES) | set(FE2_EXAMPLES) == on_disk
    assert not set(EXAMPLES) & set(FE2_EXAMPLES)
    for name, test_file in FE2_EXAMPLES.items():
        text = (ROOT / test_file).read_text()
        assert f'"{name}"' in text or f"{name}.py" in text, (name, test_file)
