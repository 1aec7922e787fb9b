"""Safety supervisor, limits and phase machine: pure checks with exact limit values."""

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from offboard_fxt import frames
from offboard_fxt.mission.schema import GeofenceBox, GeofenceCylinder
from offboard_fxt.runtime.config import MIN_STREAM_RATE_HZ, RuntimeConfig, SafetyLimits
from offboard_fxt.runtime.phases import ALLOWED, Phase, PhaseMachine, phase_for_segment
from offboard_fxt.runtime.supervisor import Supervisor, limit_tilt, tilt_of
from offboard_fxt.types import AttitudeThrustCommand

TILT = math.radians(35.0)


def _cmd(q):
    return AttitudeThrustCommand(t_s=0.0, q_wxyz=q, thrust_n=20.0)


def test_tilt_beyond_limit_is_saturated_to_exactly_the_limit_keeping_heading_and_lean():
    # GIVEN a command tilted 50 deg in roll at heading 30 deg (ENU)
    q = frames.euler_zyx_to_quat(math.radians(50), 0.0, math.radians(30))
    out, sat = limit_tilt(_cmd(q), TILT)
    # THEN it is tilted exactly 35 deg, flagged, and still heads 30 deg leaning the same way
    assert sat and out.saturated
    assert tilt_of(out.q_wxyz) == pytest.approx(TILT, abs=1e-12)
    r, p, y = frames.quat_to_euler_zyx(out.q_wxyz)
    assert y == pytest.approx(math.radians(30), abs=1e-9)
    assert r == pytest.approx(TILT, abs=1e-9) and abs(p) < 1e-9


def test_tilt_within_limit_is_untouched():
    # GIVEN 20 deg of pitch / THEN the command passes unchanged and unflagged
    q = frames.euler_zyx_to_quat(0.0, math.radians(20), 1.0)
    out, sat = limit_tilt(_cmd(q), TILT)
    assert not sat and out.q_wxyz is _cmd(q).q_wxyz or np.allclose(out.q_wxyz, q)


@given(st.floats(-1.4, 1.4), st.floats(-1.4, 1.4), st.floats(-math.pi, math.pi))
def test_saturated_tilt_never_exceeds_the_limit(r, p, y):
    # property: whatever the input, the output tilt is <= the limit (to rounding)
    out, _ = limit_tilt(_cmd(frames.euler_zyx_to_quat(r, p, y)), TILT)
    assert tilt_of(out.q_wxyz) <= TILT + 1e-9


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


def test_stream_rate_never_below_10_hz_and_stream_before_offboard_at_least_1_s():
    assert MIN_STREAM_RATE_HZ == 10.0
    assert RuntimeConfig().setpoint_rate_hz == 50.0
    RuntimeConfig(setpoint_rate_hz=10.0)
    with pytest.raises(ValueError, match="at least 10"):
        RuntimeConfig(setpoint_rate_hz=9.99)
    with pytest.raises(ValueError, match="at least 1 s"):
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
