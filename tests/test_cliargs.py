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
