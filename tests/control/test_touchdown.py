"""The touchdown decision (control/robust.py TouchdownDetector): when a landing vehicle stands.

Fed at 30 Hz (PX4's LOCAL_POSITION_NED rate) with the estimated climb rate, the thrust sent (in
hover thrusts), the height above the landing reference and the height above the arming point.
"""

from __future__ import annotations

import math

import pytest

from offboard_fxt.control.robust import TouchdownCriteria, TouchdownDetector

RATE_HZ = 30.0


def _feed(det, seconds, *, vz, thrust, above_ref, height, t0=0.0):
    """Feed ``seconds`` of samples; the callables take the time since ``t0`` [s]. Returns the
    time of the first True (NaN if none)."""
    n = int(round(seconds * RATE_HZ))
    for k in range(n):
        t = k / RATE_HZ
        if det.update(t0 + t, vz(t), thrust(t), above_ref(t), height(t)):
            return t0 + t
    return math.nan


def _descent(det, seconds=3.0):
    # a steady descent at 0.5 m/s on the descent's thrust, 1 cm above the reference, from 2 m
    _feed(det, seconds, vz=lambda t: -0.5, thrust=lambda t: 0.95, above_ref=lambda t: 0.01,
          height=lambda t: 2.0 - 0.5 * t)
    return seconds


def test_touchdown_criteria_defaults_are_the_documented_ones():
    c = TouchdownCriteria()
    assert (c.above_ref_m, c.thrust_frac, c.climb_m_s, c.hold_s, c.average_tau_s, c.descent_tau_s,
            c.near_ground_m, c.impact_m_s, c.impact_window_s) == (0.05, 0.8, 0.1, 0.3, 0.25, 1.0, 0.10, 0.25, 0.1)


def test_a_loop_cycling_on_the_ground_below_its_reference_is_taken_as_landed_at_once():
    """Seen over a slow link: the vehicle bounces at 4-7 cm with thrust swinging 0.15 <-> 1.0 hover
    (mean near the descent's), its reference still above it, climb rate +-0.25 m/s at 3 Hz (mean
    zero): neither the thrust nor the height above the reference says landed (without the height
    it is never declared), its height above the arming point does, on the first sample."""
    def cycling(det, height):
        t0 = _descent(det)
        return _feed(det, 3.0, vz=lambda t: 0.25 * math.sin(2 * math.pi * 3 * t),
                     thrust=lambda t: 1.0 if math.sin(2 * math.pi * 3 * t) < 0 else 0.15,
                     above_ref=lambda t: -0.04, height=height, t0=t0) - t0
    assert cycling(TouchdownDetector(), lambda t: 0.055 + 0.015 * math.sin(2 * math.pi * 3 * t)) == 0.0
    assert math.isnan(cycling(TouchdownDetector(), lambda t: math.inf))


def test_the_same_cycling_in_the_air_is_not_taken_as_landed():
    # GIVEN the same bouncing 0.5 m up (a limit cycle in the air, not a touchdown)
    det = TouchdownDetector()
    t0 = _descent(det)
    t = _feed(det, 5.0, vz=lambda t: 0.25 * math.sin(2 * math.pi * 3 * t),
              thrust=lambda t: 1.0 if math.sin(2 * math.pi * 3 * t) < 0 else 0.15,
              above_ref=lambda t: -0.04, height=lambda t: 0.5, t0=t0)
    assert math.isnan(t)


def test_a_descent_is_taken_as_landed_when_it_reaches_the_near_ground_band_not_before():
    # GIVEN the descent carried on from 0.5 m at 0.3 m/s on the descent's thrust: it reaches
    # 10 cm above the arming point after 1.33 s (the first 30 Hz sample at or below it: 1.35 s)
    det = TouchdownDetector()
    t0 = _descent(det)
    t = _feed(det, 2.0, vz=lambda t: -0.3, thrust=lambda t: 0.95, above_ref=lambda t: 0.0,
              height=lambda t: 0.5 - 0.3 * t, t0=t0)
    assert t - t0 == pytest.approx(1.35, abs=1.0 / RATE_HZ)


def test_standing_above_the_reference_or_dropping_the_thrust_is_taken_as_landed():
    # the two criteria that need no height: 8 cm above the reference at rest, or the thrust
    # fallen to half the descent's with the vehicle at rest, both 1 m above the arming point
    for above, thrust in ((0.08, 0.95), (0.0, 0.45)):
        det = TouchdownDetector()
        t0 = _descent(det)
        t = _feed(det, 2.0, vz=lambda t: 0.0, thrust=lambda t, u=thrust: u,
                  above_ref=lambda t, a=above: a, height=lambda t: 1.0, t0=t0)
        assert t - t0 < 1.0, (above, thrust)


def test_a_descent_stopped_by_the_ground_is_taken_as_landed_on_the_impact():
    """GIVEN the 0.5 m/s descent on the descent's thrust, 1 m above the arming point by the
    estimate (its height drifted: PX4 SIH's EKF2 read 0.17 m at the contact), WHEN the ground
    stops it within one sample and it stands there (climb rate 0.03 m/s, the thrust unchanged:
    in the air it would have kept descending), THEN touchdown is declared once it has stood
    for the impact window: the fourth 30 Hz sample after the stop, 0.1 s, where the 0.3 s hold
    takes 0.4 s and more."""
    det = TouchdownDetector()
    t0 = _descent(det)
    t = _feed(det, 2.0, vz=lambda t: 0.03, thrust=lambda t: 0.95, above_ref=lambda t: 0.0,
              height=lambda t: 1.0, t0=t0)
    assert t - t0 == pytest.approx(0.1, abs=0.5 / RATE_HZ)


def test_a_descent_the_thrust_slows_to_a_hover_is_not_an_impact():
    """GIVEN the 0.5 m/s descent, WHEN the thrust rises to 1.2 hover and the vehicle slows
    to a hover 1 m up as that thrust explains (2 m/s^2: 0.25 s), then hovers on the descent's
    thrust at its reference, THEN no touchdown (in the air nothing stopped it but its thrust)."""
    det = TouchdownDetector()
    t0 = _descent(det)
    t = _feed(det, 3.0, vz=lambda t: min(0.0, -0.5 + 1.962 * t), thrust=lambda t: 1.2 if t < 0.255 else 0.95,
              above_ref=lambda t: 0.0, height=lambda t: 1.0, t0=t0)
    assert math.isnan(t)


@pytest.mark.parametrize("field", ["near_ground_m", "above_ref_m", "hold_s", "impact_m_s", "impact_window_s"])
def test_touchdown_criteria_refuse_non_positive_values(field):
    with pytest.raises(ValueError, match=field):
        TouchdownCriteria(**{field: 0.0})
