"""Command-line value types: the exact limits each accepts."""

import argparse

import pytest

from offboard_fxt import cliargs


@pytest.mark.parametrize("fn,ok,bad", [
    (cliargs.finite, ["-1e300", "0", "2.5"], ["nan", "inf", "-inf", "x", ""]),
    (cliargs.positive, ["1e-300", "3"], ["0", "-0", "-1", "nan", "inf"]),
    (cliargs.nonneg, ["0", "-0", "7"], ["-1e-9", "nan", "inf"]),
    (cliargs.probability, ["0", "1", "0.02"], ["1.0000001", "-0.1", "nan"]),
    (cliargs.port, ["1", "65535"], ["0", "65536", "14540.5", "x"]),
])
def test_each_type_accepts_exactly_its_range(fn, ok, bad):
    for text in ok:
        fn(text)
    for text in bad:
        with pytest.raises(argparse.ArgumentTypeError, match="expected"):
            fn(text)


def test_a_later_number_looks_up_its_bounds_once_at_first_use():
    # GIVEN a Number whose bounds come from a function (a module the command line need not load)
    calls = []

    def bounds():
        calls.append(1)
        return cliargs.Number(0.0, 1.0, hi_open=True, unit="m")

    n = cliargs.Number.later(bounds)
    # THEN nothing is looked up until a value is parsed; then once, with the bounds' own limits
    assert calls == []
    assert n("0") == 0.0 and n("0.5") == 0.5
    for text in ("1", "-0.1", "nan"):
        with pytest.raises(argparse.ArgumentTypeError, match=r"0 <= value < 1 \[m\]"):
            n(text)
    assert n.range_text() == "0 <= value < 1 [m]" and calls == [1]


def test_fly_and_demo_options_accept_exactly_the_files_and_the_plants_ranges():
    # the fly/demo command line declares its bounds without loading the mission tables or the
    # plant (it claims the vehicle's port first); they are those tables' and the plant's own
    import sitl_plant.cli as plant
    from offboard_fxt.fieldspec import field_of, field_spec
    from offboard_fxt.mission.fields import VEHICLE
    from offboard_fxt.runtime import cli
    from offboard_fxt.runtime.config import RuntimeConfig

    assert cli.RATE.range_text() == cliargs.Number.of(field_spec(RuntimeConfig, "setpoint_rate_hz")).range_text()
    assert cli.RATE.range_text() == "10 <= value <= 250 [Hz]"
    assert cli.HOVER_THRUST.range_text() == cliargs.Number.of(field_of(VEHICLE, "hover_thrust")).range_text()
    assert cli.HOVER_THRUST.range_text() == "0 < value < 1"
    for name in ("SPEED", "LATENCY_MS", "ESTIMATE_NOISE", "ESTIMATE_DELAY_MS"):
        assert getattr(cli, name).range_text() == getattr(plant, name).range_text(), name
