"""PX4 v1.16 offboard rules, failsafe, auto-disarm and mode encoding (in process, plant time)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from sitl_plant.commander import (
    ACCEPTED,
    DENIED,
    IN_AIR,
    ON_GROUND,
    TEMPORARILY_REJECTED,
    ArduCommander,
    Commander,
    px4_custom_mode,
)
from sitl_plant.params import ARDUPILOT_DEFAULTS, PX4_DEFAULTS, ParamStore
from sitl_plant.vehicle import SimVehicle

LEVEL = [1.0, 0.0, 0.0, 0.0]


def _px4(ready_after_s: float = 0.0) -> Commander:
    c = Commander(SimVehicle("x500"), ready_after_s=ready_after_s)
    c.step(0.01)
    return c


def _stream(c: Commander, seconds: float, thrust: float, mask: int = 7, rate_hz: float = 50.0):
    for _ in range(round(seconds * rate_hz)):
        c.on_attitude_target(mask, LEVEL, (0.0, 0.0, 0.0), thrust)
        c.step(1.0 / rate_hz)


def test_px4_custom_mode_encoding_matches_px4_custom_mode_h():
    # (sub << 24) | (main << 16); values from mavlink.md 1.3
    assert px4_custom_mode(6) == 393216  # OFFBOARD
    assert px4_custom_mode(3) == 196608  # POSCTL
    assert px4_custom_mode(4, 3) == 50593792  # AUTO.LOITER (Hold)
    assert px4_custom_mode(4, 6) == 100925440  # AUTO.LAND
    assert px4_custom_mode(4, 2) == 33816576  # AUTO.TAKEOFF


def test_arming_is_refused_until_the_estimator_is_ready():
    # GIVEN a plant that becomes ready 4.5 s after boot
    c = _px4(ready_after_s=4.5)
    # WHEN arming at 1 s THEN TEMPORARILY_REJECTED; after 4.5 s THEN accepted
    c.step(1.0)
    assert c.cmd_arm(True) == TEMPORARILY_REJECTED
    c.step(3.6)
    assert c.ready
    assert c.cmd_arm(True) == ACCEPTED


def test_force_arm_skips_the_checks():
    c = _px4(ready_after_s=100.0)
    assert c.cmd_arm(True, force=True) == ACCEPTED


def test_disarmed_offboard_is_accepted_without_setpoints():
    c = _px4()
    assert c.cmd_set_mode(1, 6, 0) == ACCEPTED
    assert c.mode == "OFFBOARD"


def test_arming_in_offboard_needs_a_fresh_setpoint():
    # GIVEN OFFBOARD selected while disarmed, no stream
    c = _px4()
    c.cmd_set_mode(1, 6, 0)
    # WHEN arming THEN refused
    assert c.cmd_arm(True) == TEMPORARILY_REJECTED
    # WHEN 0.3 s of a 50 Hz stream THEN accepted
    _stream(c, 0.3, 0.0)
    assert c.cmd_arm(True) == ACCEPTED


def test_arming_in_offboard_with_a_stale_setpoint_is_refused():
    # GIVEN one setpoint, then 1.2 s of silence (> COM_OF_LOSS_T = 1.0 s)
    c = _px4()
    c.cmd_set_mode(1, 6, 0)
    _stream(c, 0.02, 0.0)
    c.step(1.2)
    assert c.cmd_arm(True) == TEMPORARILY_REJECTED


def test_offboard_when_armed_elsewhere_needs_a_stream_and_is_not_remembered():
    # GIVEN armed in POSCTL without setpoints
    c = _px4()
    assert c.cmd_arm(True) == ACCEPTED
    # WHEN OFFBOARD is requested THEN refused, and the mode stays POSCTL
    assert c.cmd_set_mode(1 | 128, 6, 0) == TEMPORARILY_REJECTED
    assert c.mode == "POSCTL"
    # WHEN setpoints then arrive THEN the earlier request does not take effect by itself
    _stream(c, 0.1, 0.0)
    assert c.mode == "POSCTL"
    # AND a new request is accepted
    assert c.cmd_set_mode(1 | 128, 6, 0) == ACCEPTED
    assert c.mode == "OFFBOARD"


def test_attitude_setpoint_without_thrust_is_not_proof_of_life():
    # GIVEN THROTTLE_IGNORE (64) attitude-only setpoints (PX4 PR 27627)
    c = _px4()
    c.cmd_set_mode(1, 6, 0)
    _stream(c, 0.3, 0.0, mask=7 | 64)
    assert not c.setpoint_fresh()
    assert c.cmd_arm(True) == TEMPORARILY_REJECTED


def test_position_setpoint_is_proof_of_life():
    c = _px4()
    c.cmd_set_mode(1, 6, 0)
    assert c.on_position_target(2552, 1, (0.0, 0.0, -2.0), (0.0, 0.0, 0.0), 0.0)
    assert c.cmd_arm(True) == ACCEPTED


def test_stream_loss_in_offboard_fails_safe_to_position_mode_after_com_of_loss_t():
    # GIVEN flying in OFFBOARD at 2 m
    c = _px4()
    c.cmd_set_mode(1, 6, 0)
    _stream(c, 0.2, 0.0)
    c.cmd_arm(True)
    _stream(c, 1.5, 0.75)
    _stream(c, 1.0, 0.6)
    assert c.in_air and c.mode == "OFFBOARD"
    # WHEN the stream stops THEN still OFFBOARD at 0.9 s, POSCTL (failsafe) by 1.1 s
    t_stop = c.t_s
    while c.t_s - t_stop < 0.9:
        c.step(0.01)
    assert c.mode == "OFFBOARD"
    while c.t_s - t_stop < 1.1:
        c.step(0.01)
    assert c.mode == "POSCTL" and c.failsafe
    assert c.system_status() == 5  # MAV_STATE_CRITICAL while in failsafe
    # AND it holds position: 5 s later, within 1 m of where it was when the failsafe hit
    z_fs = c._hold_sp.pos_ned_m[2]
    c.step(5.0)
    s = c.vehicle.state
    assert abs(s.pos_ned_m[2] - z_fs) < 1.0  # it brakes from its climb rate, then holds
    assert math.hypot(*s.vel_ned_m_s) < 0.2


def test_takeoff_climbs_to_mis_takeoff_alt_then_holds():
    c = _px4()
    c.cmd_arm(True)
    assert c.cmd_takeoff(math.nan) == ACCEPTED
    assert c.mode == "TAKEOFF"
    c.step(8.0)
    assert c.mode == "HOLD"
    assert -c.vehicle.state.pos_ned_m[2] == pytest.approx(2.5, abs=0.15)
    assert c.landed_state == IN_AIR


def test_land_then_auto_disarm_after_com_disarm_land():
    # GIVEN hovering at 2.5 m in Hold
    c = _px4()
    c.cmd_arm(True)
    c.cmd_takeoff(math.nan)
    c.step(8.0)
    # WHEN NAV_LAND THEN it descends at MPC_LAND_SPEED and lands
    assert c.cmd_land() == ACCEPTED
    c.step(2.0)
    vz = c.vehicle.state.vel_ned_m_s[2]
    assert vz == pytest.approx(0.7, abs=0.1)
    t_land = None
    while c.armed and c.t_s < 40:
        c.step(0.05)
        if t_land is None and c.landed_state == ON_GROUND:
            t_land = c.t_s
    # THEN disarmed COM_DISARM_LAND (2 s) after the land detector fired
    assert not c.armed
    assert c.t_s - t_land == pytest.approx(2.0, abs=0.1)


def test_auto_disarm_without_takeoff_after_com_disarm_prflt():
    c = _px4()
    c.cmd_arm(True)
    c.step(9.9)
    assert c.armed
    c.step(0.2)
    assert not c.armed


def test_unknown_mode_is_denied_and_manual_modes_are_not_available():
    c = _px4()
    assert c.cmd_set_mode(1, 42, 0) == DENIED
    assert c.cmd_set_mode(0, 6, 0) == DENIED  # no CUSTOM_MODE_ENABLED flag
    assert c.cmd_set_mode(1, 1, 0) == TEMPORARILY_REJECTED  # MANUAL without RC


def test_px4_heartbeat_base_mode_examples():
    # mavlink.md 1.3: disarmed Hold -> 29 + HIL; armed adds 128
    c = _px4()
    c.set_mode("HOLD")
    assert c.base_mode() == 29 | 32
    c.cmd_arm(True)
    assert c.base_mode() == 157 | 32


def _apm() -> ArduCommander:
    ps = ParamStore(PX4_DEFAULTS + ARDUPILOT_DEFAULTS, bytewise=False)
    ps.set("MPC_THR_HOVER", 0.6)
    c = ArduCommander(SimVehicle("x500", params=ps), ready_after_s=0.0)
    c.step(0.01)
    return c


def test_ardupilot_thrust_is_a_climb_rate_unless_guid_options_bit_3():
    # GIVEN GUIDED_NOGPS, armed, thrust 0.7 -> (0.7 - 0.5) * 2 * 2.5 m/s = 1.0 m/s climb
    c = _apm()
    assert c.cmd_set_mode(1, 20, 0) == ACCEPTED
    assert c.custom_mode() == 20
    assert c.cmd_arm(True) == ACCEPTED
    _stream(c, 3.0, 0.7)
    assert -c.vehicle.state.vel_ned_m_s[2] == pytest.approx(1.0, abs=0.1)
    # WHEN GUID_OPTIONS = 8 THEN thrust is collective: 0.6 (hover) holds the climb rate ~ const
    c.params.set("GUID_OPTIONS", 8)
    _stream(c, 0.5, 0.6)
    assert c.vehicle.thrust_setpoint == pytest.approx(0.6)


def test_ardupilot_guid_timeout_levels_and_holds_altitude():
    c = _apm()
    c.cmd_set_mode(1, 20, 0)
    c.cmd_arm(True)
    _stream(c, 2.0, 0.7)
    c.step(3.0 + 2.0)  # GUID_TIMEOUT 3 s, then 2 s to settle
    assert abs(c.vehicle.state.vel_ned_m_s[2]) < 0.1
    assert c.armed and c.in_air


def test_ardupilot_attitude_target_outside_guided_is_ignored():
    c = _apm()
    assert not c.on_attitude_target(7, LEVEL, (0, 0, 0), 0.6)  # STABILIZE
    c.cmd_set_mode(1, 4, 0)
    assert c.on_attitude_target(7, LEVEL, (0, 0, 0), 0.6)
    assert not c.on_attitude_target(7, [1.0, 0.1, 0.0, 0.0], (0, 0, 0), 0.6)  # not unit


def test_ardupilot_collective_thrust_gets_the_angle_boost():
    # GIVEN GUIDED_NOGPS with GUID_OPTIONS 8 (thrust is collective), armed, the vehicle rolled
    # 30 deg in the air
    c = _apm()
    c.params.set("GUID_OPTIONS", 8)
    c.cmd_set_mode(1, 20, 0)
    c.cmd_arm(True)
    s = c.vehicle.state
    h = math.radians(30.0) / 2
    q30 = [math.cos(h), math.sin(h), 0.0, 0.0]
    c.vehicle.state = type(s)(s.t_s, np.array([0.0, 0.0, -5.0]), np.zeros(3), np.array(q30),
                              np.zeros(3), s.rotor_thrust_n, False, np.zeros(3))
    # WHEN thrust 0.5 is sent THEN ArduCopter's ATC_ANGLE_BOOST divides it by cos 30 deg
    assert c.on_attitude_target(7, q30, (0, 0, 0), 0.5)
    assert c.vehicle.thrust_setpoint == pytest.approx(0.5 / math.cos(math.radians(30.0)), rel=1e-9)
    # ... and with ATC_ANGLE_BOOST 0 it passes unchanged
    c.params.set("ATC_ANGLE_BOOST", 0)
    assert c.on_attitude_target(7, q30, (0, 0, 0), 0.5)
    assert c.vehicle.thrust_setpoint == 0.5
