"""Safety supervisor, limits and phase machine: pure checks with exact limit values."""

import math

import pytest
from hypothesis import given
from hypothesis import strategies as st

from offboard_fxt import frames
from offboard_fxt.mission.model import GeofenceBox, GeofenceCylinder, SafetyConfig
from offboard_fxt.runtime.config import MIN_STREAM_RATE_HZ, RuntimeConfig, SafetyLimits
from offboard_fxt.runtime.phases import ALLOWED, Phase, PhaseMachine, phase_for_segment
from offboard_fxt.runtime.supervisor import TILT_CHECK_TOL_RAD, Supervisor, tilt_of

TILT = math.radians(35.0)


def test_supervisor_checks_a_tilt_beyond_the_limit_and_raises_a_hold_fault():
    """GIVEN a command tilted 50 deg in roll against a 35 deg limit
    WHEN the supervisor checks it
    THEN it returns a hold fault naming both angles (it does not produce a reshaped command)."""
    sup = Supervisor(SafetyLimits(max_tilt_rad=TILT))
    f = sup.check_command(frames.euler_zyx_to_quat(math.radians(50), 0.0, math.radians(30)))
    assert f is not None and f.kind == "setpoint" and f.action == "hold"
    assert "50.00 deg" in f.message and "35 deg" in f.message


def test_supervisor_accepts_a_tilt_exactly_at_the_limit_and_a_thrust_in_range():
    """GIVEN a command tilted exactly 35 deg (rounding within TILT_CHECK_TOL_RAD) and thrust 0.7
    WHEN checked THEN no fault; a thrust of 1.01 is a fault."""
    sup = Supervisor(SafetyLimits(max_tilt_rad=TILT))
    q = frames.euler_zyx_to_quat(TILT, 0.0, 1.0)
    assert tilt_of(q) == pytest.approx(TILT, abs=1e-12)
    assert sup.check_command(q, 0.7) is None
    assert sup.check_command(frames.euler_zyx_to_quat(TILT + 2 * TILT_CHECK_TOL_RAD, 0.0, 1.0)) is not None
    assert sup.check_command(q, 1.01).kind == "setpoint"


def test_supervisor_has_no_command_reshaping_left():
    """GIVEN the supervisor WHEN its interface is listed THEN nothing returns a changed command:
    the tilt is limited once, in eq (3) of the control step."""
    import offboard_fxt.runtime.supervisor as mod

    assert not hasattr(mod, "limit_tilt")
    assert not hasattr(Supervisor, "saturate")


@given(st.floats(-1.4, 1.4), st.floats(-1.4, 1.4), st.floats(-math.pi, math.pi))
def test_tilt_check_faults_exactly_when_the_tilt_exceeds_the_limit(r, p, y):
    # property: fault <=> tilt > limit + tolerance, for any attitude
    q = frames.euler_zyx_to_quat(r, p, y)
    sup = Supervisor(SafetyLimits(max_tilt_rad=TILT))
    assert (sup.check_command(q) is not None) == (tilt_of(q) > TILT + TILT_CHECK_TOL_RAD)


def test_state_age_uses_the_larger_of_vehicle_and_scaled_wall_age():
    sup = Supervisor(SafetyLimits(telemetry_timeout_s=0.5))
    # GIVEN attitude still flowing (newest vehicle time 10.6 s) but the position stuck at 10.0 s
    assert sup.state_age_s(10.0, 10.6, 100.0, 100.01, 1.0) == pytest.approx(0.6)
    # GIVEN nothing arriving for 0.2 wall s from a plant at speed 5: 1.0 vehicle s
    assert sup.state_age_s(10.0, 10.0, 100.0, 100.2, 5.0) == pytest.approx(1.0)
    # THEN ages beyond 0.5 s are faults asking for hold, and 0.5 s exactly is not
    assert sup.check_age(0.5) is None
    f = sup.check_age(0.5001)
    assert f.kind == "stale" and f.action == "hold"


def test_geofence_breach_asks_hold_then_land_and_position_error_asks_hold():
    fence = GeofenceCylinder(centre_enu_m=(0.0, 0.0), radius_m=4.0, min_z_m=-0.5, max_z_m=8.0)
    sup = Supervisor(SafetyLimits(max_pos_error_m=1.5, geofence=fence))
    # GIVEN inside the fence with 1.5 m error exactly: no fault (the limit itself is allowed)
    assert sup.check_state([3.9, 0.0, 1.0], [1.5, 0.0, 0.0]) is None
    # WHEN 4.1 m out: geofence -> hold then land
    f = sup.check_state([4.1, 0.0, 1.0], [0.0, 0.0, 0.0])
    assert f.kind == "geofence" and f.action == "hold_then_land"
    # WHEN the error is 1.51 m: abort to hold
    f = sup.check_state([0.0, 0.0, 1.0], [1.51, 0.0, 0.0])
    assert f.kind == "position_error" and f.action == "hold"
    # AND a box fence works the same way
    box = Supervisor(SafetyLimits(geofence=GeofenceBox((-1, -1, -1), (1, 1, 3))))
    assert box.check_state([0, 0, 3.2], [0, 0, 0]).kind == "geofence"


def test_a_landing_below_the_fences_floor_is_no_breach_but_outside_its_walls_still_is():
    """GIVEN the shipped helix's fence (floor 0.5 m below the arming height) WHEN the estimate
    reads the landing vehicle 0.9 m below it (the land segment's descent goes on below the
    estimated ground until the real one stops it; PX4 SIH's EKF2 height wanders 0.2-0.8 m)
    THEN no fault in a landing, a breach otherwise; and 4.1 m out is a breach in a landing too."""
    fence = GeofenceCylinder(centre_enu_m=(0.0, 0.0), radius_m=4.0, min_z_m=-0.5, max_z_m=8.0)
    sup = Supervisor(SafetyLimits(max_pos_error_m=1.5, geofence=fence))
    assert sup.check_state([0.0, 0.0, -0.9], [0.0, 0.0, 0.0], landing=True) is None
    assert sup.check_state([0.0, 0.0, -0.9], [0.0, 0.0, 0.0]).kind == "geofence"
    assert sup.check_state([4.1, 0.0, -0.9], [0.0, 0.0, 0.0], landing=True).kind == "geofence"
    box = Supervisor(SafetyLimits(geofence=GeofenceBox((-1, -1, -0.5), (1, 1, 3))))
    assert box.check_state([0, 0, -0.9], [0, 0, 0], landing=True) is None


def test_stream_rate_never_below_10_hz_and_stream_before_offboard_at_least_1_s():
    assert MIN_STREAM_RATE_HZ == 10.0
    assert RuntimeConfig().setpoint_rate_hz == 50.0
    RuntimeConfig(setpoint_rate_hz=10.0)
    with pytest.raises(ValueError, match=r"setpoint_rate_hz: 9.99 is out of range, expected 10 <= value"):
        RuntimeConfig(setpoint_rate_hz=9.99)
    with pytest.raises(ValueError, match=r"stream_before_offboard_s: .* expected 1 <= value \[s\]"):
        RuntimeConfig(stream_before_offboard_s=0.5)


@pytest.mark.parametrize("kw", [dict(telemetry_timeout_s=0.0), dict(max_tilt_rad=2.0),
                                dict(max_pos_error_m=-1.0), dict(fault_action="pray")])
def test_invalid_safety_limits_are_refused(kw):
    with pytest.raises(ValueError):
        SafetyLimits(**kw)


def test_phase_machine_logs_transitions_and_refuses_illegal_ones():
    sm = PhaseMachine(0.0)
    sm.go(Phase.WAIT_READY, 1.0, 0.1, "hb")
    sm.go(Phase.STREAMING, 2.0, 0.2)
    # GIVEN streaming, WHEN jumping straight to TRACKING (skipping offboard and arming) THEN refused
    with pytest.raises(RuntimeError, match="not allowed"):
        sm.go(Phase.TRACKING, 3.0, 0.3)
    assert [h.phase for h in sm.history] == ["connecting", "wait_ready", "streaming"]
    # AND the elapsed time is the larger of vehicle and wall time
    assert sm.elapsed_s(2.5, 0.25) == pytest.approx(0.5)
    # AND every phase can reach FAILED except the terminal ones
    for ph, nxt in ALLOWED.items():
        assert (Phase.FAILED in nxt) or ph in (Phase.DONE, Phase.FAILED)


def test_segments_map_to_flying_phases():
    assert phase_for_segment("takeoff") is Phase.TAKEOFF
    assert phase_for_segment("land") is Phase.LANDING
    assert phase_for_segment("helix") is Phase.TRACKING


def test_safety_defaults_are_the_mission_safety_sections_defaults():
    # GIVEN no safety section at all WHEN the runtime's limits are built with their defaults
    lim, sec = SafetyLimits(), SafetyConfig()
    # THEN they are what a mission without those fields gets (one table owns them): a fault
    # ends in a landing, as docs/missions.md states
    assert lim.fault_action == sec.fault_action == "land"
    assert lim.telemetry_timeout_s == sec.telemetry_timeout_s == 0.5
    assert lim.max_pos_error_m == sec.max_position_error_m == 2.0
    assert lim.max_tilt_rad == math.radians(sec.max_tilt_deg) == math.radians(35.0)
