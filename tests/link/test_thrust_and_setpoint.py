"""ThrustModel limits (exact values) and the final finiteness/range gate of SET_ATTITUDE_TARGET."""

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from offboard_fxt import frames
from offboard_fxt.link.setpoint import (
    TYPE_MASK_ATTITUDE_THRUST,
    AttitudeSetpoint,
    SetpointRefused,
    check_setpoint,
    encode_attitude_target,
    idle_setpoint,
)
from offboard_fxt.link.thrust import ThrustModel
from offboard_fxt.types import AttitudeThrustCommand

X500 = ThrustModel(mass_kg=2.0, g_m_s2=9.81, hover_thrust=0.6, thr_min=0.12, thr_max=1.0)


def test_hover_force_maps_to_hover_thrust_exactly():
    # GIVEN the x500 model / WHEN asked for m g / THEN the command is the hover thrust, unsaturated
    assert X500.to_normalized(2.0 * 9.81) == (pytest.approx(0.6, abs=1e-15), False)


def test_thrust_is_clamped_to_exact_limits():
    # GIVEN thr_min 0.12 and thr_max 1.0
    # WHEN asked for 0 N, a negative force and 3 g
    # THEN the outputs are exactly the limits and flagged saturated
    assert X500.to_normalized(0.0) == (0.12, True)
    assert X500.to_normalized(-5.0) == (0.12, True)
    assert X500.to_normalized(3 * 2.0 * 9.81) == (1.0, True)
    # AND a non-finite request becomes the minimum, never NaN
    assert X500.to_normalized(math.nan) == (0.12, True)
    assert X500.to_normalized(math.inf) == (0.12, True)


@given(st.floats(0.12, 1.0))
def test_normalized_and_newton_round_trip_inside_limits(u):
    # GIVEN any command inside the limits, WHEN converted to N and back, THEN it is unchanged
    back, sat = X500.to_normalized(X500.to_newton(u))
    assert back == pytest.approx(u, abs=1e-12) and not sat


def test_implied_hover_thrust_from_observer_residual():
    # GIVEN a vehicle that needs 10 % more thrust than modelled: the observer sees dhat_z = -0.1 g
    # WHEN the implied hover is computed / THEN it is 0.6 * 1.1
    assert X500.implied_hover_thrust(-0.981) == pytest.approx(0.66)


@pytest.mark.parametrize("kw", [dict(hover_thrust=1.2), dict(thr_min=0.7), dict(mass_kg=-1.0),
                                dict(hover_thrust=math.nan)])
def test_invalid_thrust_models_are_refused(kw):
    # GIVEN a model with an impossible parameter / THEN construction fails naming it
    args = dict(mass_kg=2.0, g_m_s2=9.81, hover_thrust=0.6) | kw
    with pytest.raises(ValueError):
        ThrustModel(**args)


def _cmd(q=(1.0, 0, 0, 0), thrust_n=19.62, **kw):
    return AttitudeThrustCommand(t_s=0.0, q_wxyz=np.array(q, dtype=float), thrust_n=thrust_n, **kw)


def test_level_east_facing_command_becomes_level_heading_90deg_ned():
    # GIVEN level attitude facing ENU east (yaw_ENU 0) at hover force
    sp = encode_attitude_target(_cmd(), X500)
    # THEN on the wire it is level, heading 90 deg (east) in NED, mask 7, thrust = hover
    r, p, y = frames.quat_to_euler_zyx(sp.q_wxyz_ned_frd)
    assert abs(r) < 1e-12 and abs(p) < 1e-12 and y == pytest.approx(math.pi / 2)
    assert sp.type_mask == TYPE_MASK_ATTITUDE_THRUST == 7
    assert sp.thrust_norm == pytest.approx(0.6)


def test_pitch_sign_nose_down_in_flu_is_nose_down_in_frd():
    # GIVEN FLU pitch +0.2 rad about body y-left (nose down: thrust leans forward)
    q = frames.euler_zyx_to_quat(0.0, 0.2, 0.0)
    sp = encode_attitude_target(_cmd(q=q), X500)
    # THEN the FRD pitch is -0.2 (nose down in aerospace convention), so the vehicle accelerates forward
    _, p, _ = frames.quat_to_euler_zyx(sp.q_wxyz_ned_frd)
    assert p == pytest.approx(-0.2)


@pytest.mark.parametrize(
    "cmd",
    [
        _cmd(thrust_n=math.nan),
        _cmd(q=(math.nan, 0, 0, 0)),
        _cmd(q=(0.0, 0.0, 0.0, 0.0)),
        _cmd(valid=False),
        _cmd(body_rate_flu_rad_s=np.array([0.0, math.inf, 0.0])),
    ],
)
def test_nothing_non_finite_or_invalid_is_encoded(cmd):
    # GIVEN a command with a NaN, an inf, a zero quaternion or valid=False / THEN it is refused
    with pytest.raises(SetpointRefused):
        encode_attitude_target(cmd, X500, rate_feedforward=True)


@pytest.mark.parametrize(
    "sp",
    [
        AttitudeSetpoint(np.array([1.0, 0, 0, 0]), 1.2, np.zeros(3), 7, 0.0, False),
        AttitudeSetpoint(np.array([1.0, 0, 0, 0]), -0.1, np.zeros(3), 7, 0.0, False),
        AttitudeSetpoint(np.array([1.1, 0, 0, 0]), 0.5, np.zeros(3), 7, 0.0, False),
        AttitudeSetpoint(np.array([1.0, 0, 0, 0]), 0.5, np.array([0, 0, 7.0]), 0, 0.0, False),
        AttitudeSetpoint(np.array([1.0, 0, 0, 0]), 0.5, np.zeros(3), 7 | 64, 0.0, False),
    ],
)
def test_final_gate_refuses_out_of_range_setpoints(sp):
    # GIVEN thrust outside [0,1], a non-unit q, rates beyond 2 pi rad/s, or THROTTLE_IGNORE
    # THEN the last check before the socket refuses it
    with pytest.raises(SetpointRefused):
        check_setpoint(sp)


def test_idle_setpoint_is_level_with_zero_thrust_at_the_given_heading():
    # GIVEN heading 30 deg NED / THEN level attitude at that heading, thrust 0 (PX4 8.1 sequence)
    sp = idle_setpoint(math.radians(30))
    r, p, y = frames.quat_to_euler_zyx(sp.q_wxyz_ned_frd)
    assert (abs(r), abs(p), sp.thrust_norm) == (pytest.approx(0), pytest.approx(0), 0.0)
    assert y == pytest.approx(math.radians(30))
