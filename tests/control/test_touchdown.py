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
            c.near_ground_m, c.impact_m_s, c.impact_window_s, c.suspect_m_s) == (
                0.05, 0.8, 0.1, 0.3, 0.25, 1.0, 0.10, 0.15, 0.1, 0.075)


def _cycling_on_the_feet(det, t0, height):
    """Seen over a slow link: the vehicle bounces at 4-7 cm with thrust swinging 0.15 <-> 1.0
    hover (mean near half the descent's: the ground carries the rest), its reference still
    above it, climb rate +-0.25 m/s at 3 Hz (mean zero). Returns the time of the decision
    after ``t0`` (NaN if none)."""
    return _feed(det, 3.0, vz=lambda t: 0.25 * math.sin(2 * math.pi * 3 * t),
                 thrust=lambda t: 1.0 if math.sin(2 * math.pi * 3 * t) < 0 else 0.15,
                 above_ref=lambda t: -0.04, height=height, t0=t0) - t0


def test_a_loop_cycling_on_its_feet_is_taken_as_landed_within_a_tenth_of_a_second():
    """GIVEN the cycling on the feet WHEN it follows the 0.5 m/s descent THEN the descent's stop
    is an impact (the thrust, swinging down, explains none of it): landed on the fourth sample,
    with the height or without it. WHEN it follows a 0.1 m/s arrival (too slow for an impact)
    THEN within the 10 cm band the falling thrust needs no hold: the fourth sample too; without
    the height the hold of 0.3 s applies (0.43 s)."""
    band = lambda t: 0.055 + 0.015 * math.sin(2 * math.pi * 3 * t)  # noqa: E731
    for height in (band, lambda t: math.inf):
        det = TouchdownDetector()
        assert _cycling_on_the_feet(det, _descent(det), height) == pytest.approx(0.1, abs=0.5 / RATE_HZ)
    slow = []
    for height in (band, lambda t: math.inf):
        det = TouchdownDetector()
        _feed(det, 3.0, vz=lambda t: -0.1, thrust=lambda t: 0.95, above_ref=lambda t: 0.01,
              height=lambda t: 0.4 - 0.1 * t)
        slow.append(_cycling_on_the_feet(det, 3.0, height))
    assert slow[0] == pytest.approx(0.1, abs=0.5 / RATE_HZ)
    assert slow[1] == pytest.approx(0.43, abs=1.0 / RATE_HZ)


def test_a_limit_cycle_in_the_air_is_not_taken_as_landed():
    """GIVEN the 0.5 m/s descent braked to a hover 0.5 m up by 1.2 hover of thrust (as that
    thrust explains), WHEN the loop then cycles there at 3 Hz, climb rate +-0.25 m/s with the
    thrust that explains it (0.95 (1 +- 0.48) hover), 4 cm below its reference, THEN no
    touchdown in 5 s: the troughs of the swing are no steady descent, its mean thrust is the
    descent's."""
    det = TouchdownDetector()
    t0 = _descent(det)
    assert math.isnan(_feed(det, 0.255, vz=lambda t: min(0.0, -0.5 + 1.962 * t), thrust=lambda t: 1.2,
                            above_ref=lambda t: 0.0, height=lambda t: 0.5, t0=t0))
    w = 2 * math.pi * 3
    amp = 0.25 * w / 9.81
    t = _feed(det, 5.0, vz=lambda t: 0.25 * math.sin(w * t), thrust=lambda t: 0.95 * (1 + amp * math.cos(w * t)),
              above_ref=lambda t: -0.04, height=lambda t: 0.5, t0=t0 + 0.255)
    assert math.isnan(t)


def test_a_descent_through_the_near_ground_band_in_the_air_is_not_taken_as_landed():
    """GIVEN the descent carried on at 0.3 m/s on the descent's thrust, WHEN the estimated
    height passes 10 cm above the arming point and then below it, the vehicle still in the
    air (PX4 SIH's EKF2 height wanders 0.2-0.8 m from the truth over a minute: taken as landed
    there, a vehicle 0.9 m up falls at the touchdown thrust) THEN no touchdown; WHEN it then
    stands there with the thrust down to half the descent's THEN landed without the hold."""
    det = TouchdownDetector()
    t0 = 3.0
    assert math.isnan(_feed(det, t0 + 2.0, vz=lambda t: -0.3, thrust=lambda t: 0.95, above_ref=lambda t: 0.0,
                            height=lambda t: 1.4 - 0.3 * t))
    t = _feed(det, 1.0, vz=lambda t: 0.0, thrust=lambda t: 0.45, above_ref=lambda t: 0.0,
              height=lambda t: 0.05, t0=t0 + 2.0)
    assert t - (t0 + 2.0) < 0.2


def test_an_estimate_that_reads_on_after_the_stop_still_gives_the_impact():
    """GIVEN the 0.5 m/s descent, WHEN the ground stops it and the inertial estimate reads
    -0.15 m/s on (the plant's EKF2-like estimate after a 0.47 m/s stop; PX4 SIH's EKF2 read
    -0.1 to -0.3 m/s for seconds on the ground) or rebounds to +0.15 m/s, THEN the impact
    holds: landed after the impact window. WHEN instead it only slows to -0.4 m/s (a stop of
    0.1 m/s, under the 0.15 impact) or to -0.3 (0.2 m/s, under half the descent's: an
    estimate's correction, not the ground's stop) THEN nothing."""
    for after in (-0.15, 0.15):
        det = TouchdownDetector()
        t0 = _descent(det)
        t = _feed(det, 1.0, vz=lambda t, a=after: a, thrust=lambda t: 0.95, above_ref=lambda t: 0.0,
                  height=lambda t: 1.0, t0=t0)
        assert t - t0 == pytest.approx(0.1, abs=0.5 / RATE_HZ), after
    for slower in (-0.4, -0.3):
        det = TouchdownDetector()
        t0 = _descent(det)
        t = _feed(det, 0.25, vz=lambda t, v=slower: v, thrust=lambda t: 0.95, above_ref=lambda t: 0.0,
                  height=lambda t: 1.0, t0=t0)
        assert math.isnan(t), slower


def test_a_descent_on_a_thrust_below_the_vehicle_files_hover_is_no_impact():
    """GIVEN a vehicle file whose hover thrust is 25 % high (the vehicle descends steadily on
    0.8 of it), WHEN it descends at 0.5 m/s for 3 s THEN no impact: the thrust's explanation is
    measured against the descent's own thrust (against the file's, 0.2 g would be unexplained
    every 0.1 s: 0.2 m/s, above the 0.15 threshold), and no contact is ever suspected (the loop
    would be levelled on every window of a steady descent)."""
    det = TouchdownDetector()
    suspected = []
    for k in range(int(3.0 * RATE_HZ)):
        t = k / RATE_HZ
        assert not det.update(t, -0.5, 0.8, 0.01, 2.0 - 0.5 * t)
        suspected.append(det.contact_suspected)
    assert not any(suspected)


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


@pytest.mark.parametrize("field", ["near_ground_m", "above_ref_m", "hold_s", "impact_m_s", "impact_window_s",
                                   "suspect_m_s"])
def test_touchdown_criteria_refuse_non_positive_values(field):
    with pytest.raises(ValueError, match=field):
        TouchdownCriteria(**{field: 0.0})


def _stop_caught_midway(first_vz, then_vz):
    """The 0.5 m/s descent, then one sample at ``first_vz`` and the vehicle standing at
    ``then_vz`` [m/s]: (suspected on that first sample and not yet landed, time from it to the
    touchdown [s])."""
    det = TouchdownDetector()
    t0 = _descent(det)
    det.update(t0, first_vz, 0.95, 0.0, 1.0)
    suspected = det.contact_suspected and not det.landed
    t = _feed(det, 1.0, vz=lambda t: then_vz, thrust=lambda t: 0.95, above_ref=lambda t: 0.0,
              height=lambda t: 1.0, t0=t0 + 1.0 / RATE_HZ)
    return suspected, t - t0


def test_the_first_sample_of_a_stop_is_suspected_at_once_and_a_partial_one_is_dropped():
    """GIVEN the 0.5 m/s descent WHEN the first sample of the ground's stop reads -0.32 m/s
    (telemetry caught it midway: seen over MAVLink at the contact) and the next -0.03 THEN the
    contact is suspected on the first (the loop levels there instead of answering the stop, it
    had commanded 16 deg on that sample) and landed 0.1 s later. WHEN the descent only slows to
    -0.3 m/s THEN it is suspected for at most two windows (0.2 s, levelled on the descent's
    thrust), then dropped, and never landed."""
    suspected, landed_after_s = _stop_caught_midway(-0.32, -0.03)
    assert suspected
    assert landed_after_s == pytest.approx(0.1, abs=0.5 / RATE_HZ)
    det = TouchdownDetector()
    t0 = _descent(det)
    suspected = []
    for k in range(15):
        assert not det.update(t0 + k / RATE_HZ, -0.3, 0.95, 0.0, 1.0)
        suspected.append(det.contact_suspected)
    assert suspected[0] and not any(suspected[7:])


def test_a_first_sample_that_caught_a_small_part_of_the_stop_is_suspected_already():
    """GIVEN the 0.5 m/s descent WHEN the first sample after the contact reads -0.41 m/s (0.09
    of the stop: x500's legs on the plant under case 1) and the next ones -0.02 THEN the contact
    is suspected on that first sample (the window's gain, 0.09, is under impact_m_s; its one
    sample's step is over suspect_m_s), and landed once the stop has lasted the window. Before,
    the loop answered that sample with 6 deg."""
    suspected, landed_after_s = _stop_caught_midway(-0.41, -0.02)
    assert suspected
    assert landed_after_s == pytest.approx(0.1, abs=0.5 / RATE_HZ)


def test_a_one_sample_spike_in_the_air_is_suspected_for_that_sample_only():
    """GIVEN the 0.5 m/s descent WHEN one sample reads -0.41 m/s (an estimate's noise spike, 3
    sigma of PX4 SIH's sample-to-sample velocity noise) and the descent goes on at -0.5 THEN it
    is suspected on that sample, dropped on the next (the vehicle levelled for one sample), and
    never landed; a step under suspect_m_s (-0.43) is not suspected at all."""
    for spike, expect in ((-0.41, True), (-0.43, False)):
        det = TouchdownDetector()
        t0 = _descent(det)
        det.update(t0, spike, 0.95, 0.0, 1.0)
        assert det.contact_suspected is expect
        suspected = []
        for k in range(1, 30):
            assert not det.update(t0 + k / RATE_HZ, -0.5, 0.95, 0.0, 1.0)
            suspected.append(det.contact_suspected)
        assert not any(suspected)
