"""Geometric SE(3) position controller (Lee, Leok, McClamroch 2010): translation to ENU, desired
attitude construction, guards at their exact values, observer feed-forward, invalid input."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from offboard_fxt.control.base import PositionController
from offboard_fxt.control.baselines.geometric import (
    GeometricGains,
    GeometricPositionController,
    desired_rotation,
)
from offboard_fxt.control.config import Limits, ObserverParams, make_gains
from offboard_fxt.control.factory import make_position_controller
from offboard_fxt.control.observer import AdaptiveObserver
from offboard_fxt.frames import (
    enu_to_ned,
    euler_zyx_to_quat,
    q_enu_flu_to_ned_frd,
    quat_to_euler_zyx,
    quat_to_rotmat,
)
from offboard_fxt.types import Reference, VehicleState

M, G = 2.0, 9.8
FLOAT_TOL = 1e-9  # closed-form arithmetic only


def make(gains: GeometricGains | None = None, observer=None, limits=None):
    c = GeometricPositionController(mass_kg=M, g_m_s2=G, gains=gains, observer=observer,
                                    limits=limits)
    c.reset(VehicleState(0.0, np.zeros(3), np.zeros(3)), Reference(0.0, np.zeros(3)))
    return c


def test_geometric_implements_the_position_controller_protocol():
    c = make()
    assert isinstance(c, PositionController) and c.name == "geometric"


def test_defaults_are_lee_2010_gains():
    g = GeometricGains()
    # Lee et al. 2010 simulate m = 4.34 kg with k_x = 16 m and k_v = 5.6 m
    assert (g.kx_s2, g.kv_s, g.use_observer, g.project_thrust) == (16.0, 5.6, False, True)


def test_hover_on_setpoint_gives_mg_and_desired_yaw():
    cmd = make().update(0.0, VehicleState(0.0, [1, 2, 3], np.zeros(3)),
                        Reference(0.0, [1, 2, 3], yaw_rad=0.7))
    assert cmd.valid and not cmd.saturated
    assert cmd.thrust_n == pytest.approx(M * G, abs=FLOAT_TOL)
    assert quat_to_euler_zyx(cmd.q_wxyz) == pytest.approx((0.0, 0.0, 0.7), abs=FLOAT_TOL)


def test_enu_law_equals_lee_ned_law_through_the_frame_conversion():
    # GIVEN a tilted vehicle with position and velocity errors and a feed-forward acceleration
    q = euler_zyx_to_quat(0.1, -0.15, 0.4)
    state = VehicleState(0.0, [0.3, -0.2, 1.1], [0.5, 0.1, -0.3], q_wxyz=q)
    ref = Reference(0.0, [0.0, 0.1, 1.0], vel_enu_m_s=[0.2, 0.0, 0.1],
                    acc_enu_m_s2=[0.4, -0.3, 0.2], yaw_rad=0.4)
    cmd = make().update(0.0, state, ref)
    # WHEN the same law is evaluated as Lee writes it, in NED with e3 down and thrust along -R e3
    kx, kv = 16.0 * M, 5.6 * M
    ex = enu_to_ned(state.pos_enu_m - ref.pos_enu_m)
    ev = enu_to_ned(state.vel_enu_m_s - ref.vel_enu_m_s)
    e3 = np.array([0.0, 0.0, 1.0])
    a_d = enu_to_ned(ref.acc_enu_m_s2)
    A = -kx * ex - kv * ev - M * G * e3 + M * a_d
    R_ned = quat_to_rotmat(q_enu_flu_to_ned_frd(q))  # body FRD -> NED
    f_lee = float(-A @ (R_ned @ e3))
    b3d_lee = -A / np.linalg.norm(A)
    # THEN the collective thrust agrees, and our body +z (FLU, up) is Lee's -b3d (FRD z, down)
    assert cmd.thrust_n == pytest.approx(f_lee, abs=1e-9)
    b3_ours_ned = enu_to_ned(quat_to_rotmat(cmd.q_wxyz)[:, 2])
    assert b3_ours_ned == pytest.approx(-b3d_lee, abs=1e-9)


def test_desired_rotation_is_a_rotation_with_b3d_and_heading():
    b3d = np.array([0.2, -0.1, 0.97])
    b3d /= np.linalg.norm(b3d)
    R = desired_rotation(b3d, 1.2)
    assert R.T @ R == pytest.approx(np.eye(3), abs=1e-12)
    assert np.linalg.det(R) == pytest.approx(1.0, abs=1e-12)
    assert R[:, 2] == pytest.approx(b3d, abs=1e-12)
    # b1d lies in the vertical plane of the heading b1c = (cos 1.2, sin 1.2, 0)
    b1c = np.array([math.cos(1.2), math.sin(1.2), 0.0])
    assert float(np.cross(b3d, b1c) @ R[:, 0]) == pytest.approx(0.0, abs=1e-12)


def test_thrust_is_projected_on_the_current_body_axis():
    # GIVEN the vehicle tilted 0.3 rad in roll at its setpoint
    q = euler_zyx_to_quat(0.3, 0.0, 0.0)
    state = VehicleState(0.0, np.zeros(3), np.zeros(3), q_wxyz=q)
    ref = Reference(0.0, np.zeros(3))
    # THEN Lee's projected thrust is m g cos(0.3), the unprojected one m g
    assert make().update(0.0, state, ref).thrust_n == pytest.approx(M * G * math.cos(0.3), abs=1e-9)
    c = make(GeometricGains(project_thrust=False))
    assert c.update(0.0, state, ref).thrust_n == pytest.approx(M * G, abs=1e-9)


def test_tilt_guard_is_exact():
    # GIVEN a 10 m horizontal error: F_d asks atan(160/9.8) = 86.5 deg of tilt
    c = make(limits=Limits(max_tilt_rad=math.radians(35.0)))
    cmd = c.update(0.0, VehicleState(0.0, np.zeros(3), np.zeros(3)), Reference(0.0, [10, 0, 0]))
    tilt = math.acos(quat_to_rotmat(cmd.q_wxyz)[2, 2])
    # THEN the desired body axis is exactly at 35 deg, and the command says it is saturated
    assert tilt == pytest.approx(math.radians(35.0), abs=1e-9)
    assert cmd.saturated


def test_vertical_force_guard_is_exact():
    # GIVEN a far-below setpoint: F_d,z would be negative (ask to be pulled down)
    c = make(limits=Limits(uz_min_factor=-0.8))
    state = VehicleState(0.0, np.zeros(3), np.zeros(3))
    cmd = c.update(0.0, state, Reference(0.0, [0.0, 0.0, -10.0]))
    # THEN the vertical force is held at m g (1 - 0.8) = 3.92 N, level
    assert cmd.thrust_n == pytest.approx(M * G * 0.2, abs=1e-9)
    assert cmd.saturated


def test_thrust_range_guard_is_exact():
    c = make(limits=Limits(thrust_min_n=0.0, thrust_max_n=30.0))
    cmd = c.update(0.0, VehicleState(0.0, np.zeros(3), np.zeros(3)), Reference(0.0, [0, 0, 10]))
    assert cmd.thrust_n == pytest.approx(30.0, abs=1e-12)
    assert cmd.saturated


def test_observer_estimate_is_fed_forward_only_when_enabled():
    # GIVEN an observer that has converged on a constant disturbance d = (0.4, -0.2, 0.3) m/s^2:
    # open-loop, the vehicle holds hover thrust level and accelerates by d
    d = np.array([0.4, -0.2, 0.3])

    def converge(ctrl):
        dt = 0.001
        for k in range(4001):  # 4 s, twice Tp = 2 s
            v = d * (k * dt)
            ctrl.observer.update(dt if k else 0.0, v, np.zeros(3))
        return ctrl, v

    on = make(GeometricGains(use_observer=True), observer=AdaptiveObserver(ObserverParams()))
    off = make(GeometricGains(use_observer=False), observer=AdaptiveObserver(ObserverParams()))
    on, v = converge(on)
    off, _ = converge(off)
    # (same time as the controller's reset: the observer only re-evaluates, it does not step;
    # hover thrust along a level body is the zero applied acceleration used above)
    state = VehicleState(0.0, np.zeros(3), v)
    ref = Reference(0.0, np.zeros(3), vel_enu_m_s=v)
    c_on, c_off = on.update(0.0, state, ref), off.update(0.0, state, ref)
    # THEN both estimate d (predefined time Tp = 2 s; residual set by eps_o = 0.005 -> 1e-2)
    assert on.diagnostics.dhat_enu_m_s2 == pytest.approx(d, abs=1e-2)
    assert off.diagnostics.dhat_enu_m_s2 == pytest.approx(d, abs=1e-2)
    # AND only the feed-forward one removes m dhat from the desired force
    diff = c_off.accel_cmd_enu_m_s2 - c_on.accel_cmd_enu_m_s2
    assert diff == pytest.approx(on.diagnostics.dhat_enu_m_s2, abs=1e-12)


def test_use_observer_without_observer_is_refused():
    with pytest.raises(ValueError, match="needs an observer"):
        GeometricPositionController(mass_kg=M, g_m_s2=G, gains=GeometricGains(use_observer=True))


def test_factory_builds_geometric_with_the_shared_observer():
    c = make_position_controller("geometric", mass_kg=M, g_m_s2=G, gains={"use_observer": True})
    assert isinstance(c.observer, AdaptiveObserver) and c.gains.use_observer


def test_gains_reject_bad_values_naming_the_field():
    with pytest.raises(ValueError, match=r"^kx_s2: -1"):
        make_gains("geometric", {"kx_s2": -1.0})
    with pytest.raises(ValueError, match=r"^use_observer: expected true or false"):
        make_gains("geometric", {"use_observer": "yes"})
    with pytest.raises(ValueError, match=r"^kp: unknown"):
        make_gains("geometric", {"kp": 1.0})


@pytest.mark.parametrize(
    "state,ref",
    [
        (VehicleState(0.0, [np.nan, 0, 0], np.zeros(3)), Reference(0.0, np.zeros(3))),
        (VehicleState(0.0, np.zeros(3), np.zeros(3)), Reference(0.0, np.zeros(3), yaw_rad=np.inf)),
    ],
    ids=["nan-state", "inf-yaw"],
)
def test_invalid_input_gives_invalid_but_finite_command(state, ref):
    cmd = make().update(0.0, state, ref)
    assert not cmd.valid and cmd.is_finite()


finite = st.floats(-30.0, 30.0, allow_nan=False)
vec3 = st.tuples(finite, finite, finite)


@settings(max_examples=150, deadline=None)
@given(pos=vec3, vel=vec3, acc=vec3, yaw=st.floats(-math.pi, math.pi),
       roll=st.floats(-1.2, 1.2), pitch=st.floats(-1.2, 1.2))
def test_output_always_finite_unit_quaternion_within_guards(pos, vel, acc, yaw, roll, pitch):
    c = make()
    state = VehicleState(0.0, pos, vel, q_wxyz=euler_zyx_to_quat(roll, pitch, 0.0))
    cmd = c.update(0.0, state, Reference(0.0, np.zeros(3), acc_enu_m_s2=acc, yaw_rad=yaw))
    assert cmd.valid and cmd.is_finite()
    assert np.linalg.norm(cmd.q_wxyz) == pytest.approx(1.0, abs=1e-12)
    assert math.acos(min(1.0, quat_to_rotmat(cmd.q_wxyz)[2, 2])) <= math.radians(35.0) + 1e-9
    assert cmd.thrust_n >= 0.0
