"""rve.util.cost: the estimates made before any work, against numbers worked out by hand from the
named rates (GRAIN_STEPS_PER_SECOND, BYTES_PER_GRAIN), and the refusals they lead to."""

import pytest

from rve.util import cost
from rve.util.cost import CostError, Estimate, check, human_bytes, human_seconds, rve_cost


def test_rve_cost_is_grains_times_steps_over_the_rate():
    # 2D discs: 100 grains x 2000 B + 1e5 B of fixed overhead; 100 x 5e4 steps / 5e6 per s = 1 s
    assert rve_cost(2, 100, 5e4, False) == (100 * 2000 + 1e5, 1.0)
    # 3D level-set grains with 1 MB of templates: 10 x 64 kB + 1 MB + 0.1 MB; 10 x 4e4 / 4e4 = 10 s
    b, s = rve_cost(3, 10, 4e4, True, template_bytes=1e6)
    assert b == pytest.approx(10 * 64_000 + 1e6 + 1e5) and s == pytest.approx(10.0)


@pytest.mark.parametrize(
    "b, text",
    [(0, "0 B"), (999, "999 B"), (1000, "1 kB"), (1.5e6, "1.5 MB"), (2.25e9, "2.25 GB"), (3e12, "3 TB")],
)
def test_human_bytes(b, text):
    assert human_bytes(b) == text


@pytest.mark.parametrize(
    "s, text",
    [
        (0.5, "0.5 s"),
        (59, "59 s"),
        (90, "1.5 min"),
        (7200, "2 h"),
        (3 * 86400, "3 days"),
        (2 * 31536000, "2 years"),
    ],
)
def test_human_seconds(s, text):
    assert human_seconds(s) == text


def test_check_refuses_what_does_not_fit_and_asks_for_a_long_run():
    mem = 10e9
    check(
        Estimate(bytes=cost.MEMORY_FRACTION * mem, seconds=1.0), yes=False, flag="f", memory=mem
    )  # at the limit
    with pytest.raises(CostError, match="about 8.01 GB of memory; this machine has 10 GB"):
        check(Estimate(bytes=8.01e9, seconds=1.0, lines=["x"]), yes=True, flag="f", memory=mem)
    long = Estimate(bytes=1.0, seconds=cost.LONG_RUN_SECONDS * 1.5)
    with pytest.raises(CostError, match=r"about 3 h .*--yes or set rve\.long_run = true"):
        check(long, yes=False, flag="rve.long_run", memory=mem)
    check(long, yes=True, flag="rve.long_run", memory=mem)  # the say-so


def test_summary_lists_the_lines_then_the_bounds():
    e = Estimate(2e6, 120.0, ["64 discs"])
    assert e.summary() == "64 discs; estimated memory 2 MB, time 2 min (one core, order of magnitude)"
