"""Suite-wide configuration.

Tests marked ``network`` fly real plants over real loopback sockets in real time, on a machine
whose two cores are shared with everything else that runs. A scheduling stall of a few hundred
milliseconds there is indistinguishable, to the runtime, from stale telemetry (and is handled as
such: HOLD), so such a test may fail for a reason that is not the behaviour it checks. Those
tests get one rerun; a second failure fails the suite, and every rerun is reported in the
summary ("R"), so a real regression still shows. Pure-math tests are deterministic and get none.
"""

import pytest


def pytest_collection_modifyitems(config, items):
    for item in items:
        if item.get_closest_marker("network") is not None and item.get_closest_marker("flaky") is None:
            item.add_marker(pytest.mark.flaky(reruns=1, reruns_delay=1))
