"""Bounds of the runtime that its command line checks before it claims the vehicle's port.

This module loads nothing: ``fly`` parses its options and takes the port before the flight code
(and numpy) loads, so a second ``fly`` on a live flight's URL is refused at once.
:class:`~offboard_fxt.runtime.config.RuntimeConfig` takes its bounds from here, so the command
line and the configuration accept the same values.
"""

from __future__ import annotations

MIN_STREAM_RATE_HZ = 10.0
"""The setpoint stream never runs slower than this while in offboard [Hz, vehicle time]."""

MAX_STREAM_RATE_HZ = 250.0
"""Largest lowest-rate of the setpoint stream [Hz, vehicle time]: PX4's attitude controller runs
at 250 Hz, so faster repeats of the same setpoint only load the link (and at a plant speed-up the
wall rate is this times the speed)."""
