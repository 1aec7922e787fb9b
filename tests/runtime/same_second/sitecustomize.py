"""Put a process in one fixed calendar second: ``time.localtime()`` (with or without a time) and
``time.strftime()`` without one report the second given in ``OFFBOARD_FXT_TEST_SECOND`` (Unix
seconds); the clocks themselves (``time.time``, ``time.monotonic``), and with them the
sub-second part of a time, stay real.

Loaded by the interpreter from ``PYTHONPATH`` (``sitecustomize``), so two commands started by a
test can be made to name their run folders in the same second, which real start-up times only
do by chance. Without the variable nothing changes.
"""

import os
import time

_second = os.environ.get("OFFBOARD_FXT_TEST_SECOND")
if _second:
    _frozen = int(_second)
    _localtime, _strftime = time.localtime, time.strftime

    def _fixed_localtime(secs=None):
        return _localtime(_frozen)  # any time given falls in the fixed second

    def _fixed_strftime(fmt, t=None):
        return _strftime(fmt, _localtime(_frozen) if t is None else t)

    time.localtime = _fixed_localtime
    time.strftime = _fixed_strftime
