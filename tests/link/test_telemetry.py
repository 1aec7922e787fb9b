"""Telemetry decoding into VehicleState (vehicle time, ENU/FLU) and the vehicle clock."""

import math

import numpy as np
import pytest
from pymavlink.dialects.v20 import common as mav

from offboard_fxt import frames
from offboard_fxt.link.dialects import PX4, px4_custom_mode
from offboard_fxt.link.telemetry import Telemetry, VehicleClock

ENC = mav.MAVLink(None, srcSystem=1, srcComponent=1)


def _msg(factory, *args):
    m = factory(*args)
    m.pack(ENC)  # fixes float32 rounding exactly as on the wire
    return mav.MAVLink(None).decode(bytearray(m.get_msgbuf()))


def test_position_and_attitude_decode_to_enu_flu_with_vehicle_time():
    # GIVEN the vehicle 1 m north, 2 m east, 3 m up, moving north, heading east (90 deg NED)
    tel = Telemetry(PX4)
    q_ned = frames.euler_zyx_to_quat(0.0, 0.0, math.pi / 2)
    tel.handle(_msg(ENC.attitude_quaternion_encode, 1000, *q_ned, 0.1, 0.2, 0.3, [0, 0, 0, 0]), 5.0)
    tel.handle(_msg(ENC.local_position_ned_encode, 1010, 1.0, 2.0, -3.0, 1.0, 0.0, 0.0), 5.001)
    s = tel.take_state()
    # THEN the state is ENU (east 2, north 1, up 3), stamped with the vehicle's 1.010 s
    assert s.state.t_s == pytest.approx(1.010)
    np.testing.assert_allclose(s.state.pos_enu_m, [2.0, 1.0, 3.0])
    np.testing.assert_allclose(s.state.vel_enu_m_s, [0.0, 1.0, 0.0])
    # AND facing east in NED is yaw 0 in ENU; FRD rates become FLU (p, -q, -r)
    _, _, yaw = frames.quat_to_euler_zyx(s.state.q_wxyz)
    assert yaw == pytest.approx(0.0, abs=1e-6)
    np.testing.assert_allclose(s.state.omega_flu_rad_s, [0.1, -0.2, -0.3], rtol=1e-6)
    # AND the same sample is not handed out twice
    assert tel.take_state() is None


def test_position_before_any_attitude_gives_no_state():
    # GIVEN LOCAL_POSITION_NED but no ATTITUDE_QUATERNION yet / THEN no state (it would lack q)
    tel = Telemetry(PX4)
    tel.handle(_msg(ENC.local_position_ned_encode, 10, 0, 0, 0, 0, 0, 0), 0.0)
    assert tel.take_state() is None


def test_reordered_or_duplicate_samples_are_dropped():
    # GIVEN a state at 2.0 s then an older one at 1.9 s / THEN only the first is a new state
    tel = Telemetry(PX4)
    tel.handle(_msg(ENC.attitude_quaternion_encode, 1, 1, 0, 0, 0, 0, 0, 0, [0, 0, 0, 0]), 0.0)
    tel.handle(_msg(ENC.local_position_ned_encode, 2000, 0, 0, 0, 0, 0, 0), 0.1)
    assert tel.take_state() is not None
    tel.handle(_msg(ENC.local_position_ned_encode, 1900, 0, 0, 0, 0, 0, 0), 0.2)
    assert tel.take_state() is None


def test_heartbeat_decodes_armed_and_px4_mode_and_prearm_readiness():
    # GIVEN an armed OFFBOARD heartbeat and a SYS_STATUS with PREARM_CHECK healthy
    tel = Telemetry(PX4)
    tel.handle(_msg(ENC.heartbeat_encode, 2, 12, 157, px4_custom_mode(6), 4, 3), 0.0)
    assert tel.armed and tel.mode_name() == "OFFBOARD"
    assert not tel.ready  # a position stream alone is not readiness (mavlink.md 8.1)
    bits = 0x10000000 | 0x1
    tel.handle(_msg(ENC.sys_status_encode, bits, bits, bits, 0, 12000, -1, 100, 0, 0, 0, 0, 0, 0), 0.1)
    assert tel.ready


def test_vehicle_clock_measures_plant_speed_factor():
    # GIVEN timestamps advancing 5 vehicle seconds per wall second for 2 wall seconds
    c = VehicleClock()
    for k in range(201):
        c.observe(k * 0.05, k * 0.01)
    # THEN the speed is 5 and the clock extrapolates vehicle time between samples
    assert c.speed == pytest.approx(5.0)
    assert c.now(2.1) == pytest.approx(10.5)
