"""FlightRecorder: the summary's measurement sections from recorded steps, without a flight."""

import math

import pytest

from offboard_fxt.link.base import LinkStats
from offboard_fxt.runtime.recorder import FlightRecorder


def test_tracking_metrics_start_after_the_take_off_and_the_take_off_has_its_own_section():
    """GIVEN 1 s of take-off with 0.5 m error then 2 s of hover with 0.02 m error, at 50 Hz
    WHEN the measurements are built THEN the tracking RMSE is the hover's 0.02 m (take-off
    excluded there) and the take-off section sees the 0.5 m; the implied hover thrust is the
    hover steps' median."""
    rec = FlightRecorder(settle_band_m=0.1)
    for k in range(150):
        t = k * 0.02
        takeoff = t < 1.0
        rec.step(t, 0.5 if takeoff else 0.02, "takeoff" if takeoff else "tracking",
                 0.9 if takeoff else 0.6, "takeoff" if takeoff else "hold", -0.5 if takeoff else 0.0)
    m = rec.measurements(hover_configured=0.6)
    assert m["tracking"]["rmse_m"] == pytest.approx(0.02, abs=1e-12)
    assert m["hover_thrust"] == {"configured": 0.6, "implied_by_observer": 0.6}
    assert rec.last_error_m == 0.02
    assert m["takeoff"]  # the take-off is reported, not dropped


def test_setpoint_rate_and_largest_gap_are_in_vehicle_time():
    """GIVEN setpoints at 50 Hz vehicle time with one 60 ms gap WHEN the link section is built
    THEN the largest gap is 60 ms and the rate is (n - 1) / span."""
    rec = FlightRecorder(0.1)
    times = [k * 0.02 for k in range(50)] + [0.98 + 0.06 + k * 0.02 for k in range(50)]
    for t in times:
        rec.sent(t)
    link = rec.link_section(None, LinkStats(), elapsed_wall_s=2.0)
    assert link["setpoint_max_gap_s_vehicle_time"] == pytest.approx(0.06)
    assert link["setpoint_rate_hz_vehicle_time"] == pytest.approx(99 / (times[-1] - times[0]))
    assert link["telemetry_rates_hz"] == {} and math.isnan(link["speed_factor"])
