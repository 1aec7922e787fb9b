"""Fixed-time check of section 14: settling time against the initial error on a scalar double
integrator, e0 from 0.1 to 1000 (section 16 table)."""

import math

import pytest

from offboard_fxt.control.bounds import theorem6_bound
from offboard_fxt.control.config import default_gains
from offboard_fxt.sim.sweep import IC_SWEEP_E0, ic_sweep, settling_time_double_integrator

SPEC16_SWEEP = {
    "fxt": (0.43, 1.35, 2.15, 2.42, 2.51),
    "smc": (1.01, 2.48, 3.91, 5.24, 6.53),
    "ft": (2.10, 2.16, 4.04, 10.15, math.inf),
}


@pytest.fixture(scope="module")
def sweep():
    return ic_sweep(("fxt", "smc", "ft"), IC_SWEEP_E0)


def test_fxt_settles_under_its_fixed_time_bound_for_every_initial_error(sweep):
    bound = theorem6_bound(default_gains("fxt"))
    # The double integrator has no observer phase, so the bound without Tp applies too.
    assert all(t < bound - 2.0 for t in sweep["fxt"])
    # AND the settling time saturates: from 100 to 1000 it grows by under 0.1 s
    assert sweep["fxt"][4] - sweep["fxt"][3] < 0.1


def test_smc_grows_like_log_e0_and_ft_grows_faster(sweep):
    smc = sweep["smc"]
    steps = [smc[i + 1] - smc[i] for i in range(1, 4)]
    # Each decade of e0 adds a constant: the reaching phase ln(1 + q|s0|/k)/q adds at most
    # ln(10)/q and the exponential sliding phase at most ln(10)/c (q = c = 2): between
    # 1.15 s and 2.30 s per decade, i.e. logarithmic growth, unbounded
    assert all(math.log(10) / 2 <= s <= 2 * math.log(10) / 2 for s in steps)
    assert sweep["ft"][3] > 2 * sweep["ft"][2] and sweep["ft"][4] > 15.0


@pytest.mark.parametrize("name", sorted(SPEC16_SWEEP))
def test_sweep_matches_the_section_16_table(sweep, name):
    # Deterministic ODE, RK4 at 0.1 ms: the reference table is reproduced to its 2 decimals.
    for got, ref in zip(sweep[name], SPEC16_SWEEP[name], strict=True):
        if math.isinf(ref):
            assert math.isinf(got)
        else:
            assert got == pytest.approx(ref, abs=0.011)


def test_settling_time_is_zero_when_starting_inside_the_band():
    assert settling_time_double_integrator("fxt", 0.01) == 0.0
