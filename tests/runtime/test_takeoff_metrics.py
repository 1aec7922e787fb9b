"""Take-off figures in the flight summary: overshoot, RMSE and peak of the take-off itself."""

import math

import numpy as np
import pytest

from offboard_fxt.runtime.flightlog import TAKEOFF_SETTLE_S, takeoff_metrics


def test_takeoff_overshoot_rmse_and_peak_are_exact_for_a_known_trace():
    """GIVEN 4 take-off ticks with errors 0.3, 0.4, 0.1, 0.2 m (vertical -0.3, -0.4, 0.1, 0.2)
    and hold ticks whose vertical error is 0.12 m at 1 s and 0.5 m at 10 s after the take-off
    WHEN the take-off metrics are computed
    THEN RMSE = sqrt(0.3/4), peak 0.4 m, overshoot 0.2 m (the 0.5 m is outside the 3 s window)."""
    t = np.array([0.0, 1.0, 2.0, 3.0, 4.0, 13.0])
    e = np.array([0.3, 0.4, 0.1, 0.2, 0.12, 0.5])
    ez = np.array([-0.3, -0.4, 0.1, 0.2, 0.12, 0.5])
    kinds = np.array(["takeoff"] * 4 + ["hold"] * 2, dtype=object)
    m = takeoff_metrics(t, e, ez, kinds)
    assert m["rmse_m"] == pytest.approx(math.sqrt((0.09 + 0.16 + 0.01 + 0.04) / 4), rel=1e-12)
    assert m["peak_m"] == 0.4 and m["overshoot_m"] == 0.2
    assert m["duration_s"] == 3.0 and m["n"] == 4 and m["settle_window_s"] == TAKEOFF_SETTLE_S == 3.0


def test_takeoff_never_above_the_reference_has_zero_overshoot_and_no_takeoff_is_nan():
    """GIVEN a take-off that stays below its reference THEN overshoot 0; GIVEN no take-off
    segment THEN NaN figures and n = 0."""
    m = takeoff_metrics([0.0, 1.0], [0.2, 0.1], [-0.2, -0.1], np.array(["takeoff", "hold"], dtype=object))
    assert m["overshoot_m"] == 0.0
    m = takeoff_metrics([0.0], [0.2], [0.2], np.array(["hold"], dtype=object))
    assert math.isnan(m["overshoot_m"]) and m["n"] == 0
