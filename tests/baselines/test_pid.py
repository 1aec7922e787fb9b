"""PX4-style cascaded position controller: behaviour tests named after PX4's PositionControlTest.

Every limit is checked at its exact value. The vehicle is the paper's body (m = 2 kg, g = 9.8),
so with PX4's hover thrust 0.5 one unit of normalized thrust is m g / 0.5 = 39.2 N.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from offboard_fxt.control.base import PositionController
from offboard_fxt.control.baselines.pid import (
    PX4_NAMES,
    PidGains,
    PidPositionController,
    limit_tilt,
)
from offboard_fxt.control.config import gain_schema
from offboard_fxt.control.factory import make_position_controller
from offboard_fxt.errors import ConfigError
from offboard_fxt.frames import euler_zyx_to_quat, quat_to_euler_zyx, quat_to_rotmat
from offboard_fxt.mission.loader import parse_mission_text
from offboard_fxt.types import Reference, VehicleState

M, G = 2.0, 9.8
N_PER_NORM = M * G / 0.5  # 39.2 N per unit normalized thrust (PX4 hover thrust 0.5)
FLOAT_TOL = 1e-9  # pure float arithmetic, no integration


def make(gains: PidGains | None = None) -> PidPositionController:
    c = PidPositionController(mass_kg=M, g_m_s2=G, gains=gains)
    c.reset(VehicleState(0.0, np.zeros(3), np.zeros(3)), Reference(0.0, np.zeros(3)))
    return c


def at_origin(t: float = 0.0) -> VehicleState:
    return VehicleState(t, np.zeros(3), np.zeros(3))


def tilt_rad(q: np.ndarray) -> float:
    return math.acos(float(np.clip(quat_to_rotmat(q)[2, 2], -1.0, 1.0)))


def test_pid_implements_the_position_controller_protocol():
    assert isinstance(make(), PositionController)
    assert make().name == "pid"


def test_defaults_are_px4_mpc_defaults():
    # GIVEN PX4's documented defaults (mc_pos_control *_params.yaml)
    px4 = {
        "MPC_XY_P": 0.95, "MPC_Z_P": 1.0, "MPC_XY_VEL_P_ACC": 1.8, "MPC_XY_VEL_I_ACC": 0.4,
        "MPC_XY_VEL_D_ACC": 0.2, "MPC_Z_VEL_P_ACC": 4.0, "MPC_Z_VEL_I_ACC": 2.0,
        "MPC_Z_VEL_D_ACC": 0.0, "MPC_XY_VEL_MAX": 12.0, "MPC_Z_VEL_MAX_UP": 3.0,
        "MPC_Z_VEL_MAX_DN": 1.5, "MPC_TILTMAX_AIR": 45.0, "MPC_THR_MIN": 0.12,
        "MPC_THR_MAX": 1.0, "MPC_THR_HOVER": 0.5, "MPC_THR_XY_MARG": 0.3, "MPC_VELD_LP": 5.0,
    }
    g = PidGains()
    schema = gain_schema("pid")
    # THEN every gain's default, the dataclass default and the schema agree with PX4
    assert set(schema) == set(PX4_NAMES)
    for name, spec in schema.items():
        assert getattr(g, name) == spec.default == px4[PX4_NAMES[name]], name
        assert spec.unit and spec.description, name
    assert set(px4) == set(PX4_NAMES.values())


def test_factory_builds_pid_without_observer():
    c = make_position_controller("pid", mass_kg=M, g_m_s2=G, gains={"xy_p": 1.1})
    assert isinstance(c, PidPositionController)
    assert c.gains.xy_p == 1.1


def test_hover_at_setpoint_gives_hover_thrust_and_level_attitude():
    # GIVEN the vehicle at rest on its setpoint with yaw 0.3 rad
    c = make()
    cmd = c.update(0.0, at_origin(), Reference(0.0, np.zeros(3), yaw_rad=0.3))
    # THEN thrust is exactly m g and the attitude is level with the desired yaw
    assert cmd.valid and not cmd.saturated
    assert cmd.thrust_n == pytest.approx(M * G, abs=FLOAT_TOL)
    roll, pitch, yaw = quat_to_euler_zyx(cmd.q_wxyz)
    assert (roll, pitch, yaw) == pytest.approx((0.0, 0.0, 0.3), abs=FLOAT_TOL)


def test_position_error_tilts_thrust_towards_setpoint():
    # GIVEN a setpoint 0.1 m east, north and up (PX4 PositionDirection)
    cmd = make().update(0.0, at_origin(), Reference(0.0, [0.1, 0.1, 0.1]))
    b3 = quat_to_rotmat(cmd.q_wxyz)[:, 2]
    # THEN the body z axis leans east and north, and thrust exceeds hover
    assert b3[0] > 0 and b3[1] > 0 and b3[2] > 0
    assert cmd.thrust_n > M * G


def test_acceleration_feed_forward_with_zero_error_is_reproduced():
    # GIVEN zero error and a feed-forward acceleration below every limit
    a_ff = np.array([1.0, -0.5, 0.8])
    cmd = make().update(0.0, at_origin(), Reference(0.0, np.zeros(3), acc_enu_m_s2=a_ff))
    # THEN the commanded force is m (a_ff + g e3) except for PX4's level-thrust direction:
    # the direction is normalize(a_x, a_y, g), the magnitude (a_z + g) / cos(tilt)
    b3 = quat_to_rotmat(cmd.q_wxyz)[:, 2]
    expected_dir = np.array([a_ff[0], a_ff[1], G]) / np.linalg.norm([a_ff[0], a_ff[1], G])
    assert b3 == pytest.approx(expected_dir, abs=FLOAT_TOL)
    assert cmd.thrust_n == pytest.approx(M * (a_ff[2] + G) / expected_dir[2], abs=FLOAT_TOL)


@pytest.mark.parametrize("tilt_deg", [45.0, 30.0, 20.0])
def test_tilt_limit_is_exact(tilt_deg):
    # GIVEN a far horizontal setpoint that asks for more tilt than allowed
    c = make(PidGains(tilt_max_deg=tilt_deg))
    cmd = c.update(0.0, at_origin(), Reference(0.0, [10.0, 10.0, 0.0]))
    # THEN the thrust direction sits exactly on the tilt limit and saturation is reported
    assert tilt_rad(cmd.q_wxyz) == pytest.approx(math.radians(tilt_deg), abs=1e-9)
    assert cmd.saturated


def test_velocity_limits_are_exact():
    # GIVEN far setpoints up and down
    c = make()
    c.update(0.0, at_origin(), Reference(0.0, [100.0, 100.0, 100.0]))
    v = c.velocity_setpoint_enu_m_s
    # THEN horizontal speed is MPC_XY_VEL_MAX and climb is MPC_Z_VEL_MAX_UP
    assert np.linalg.norm(v[:2]) == pytest.approx(12.0, abs=FLOAT_TOL)
    assert v[2] == pytest.approx(3.0, abs=FLOAT_TOL)
    c.update(0.0, at_origin(), Reference(0.0, [0.0, 0.0, -100.0]))
    # THEN descent is MPC_Z_VEL_MAX_DN
    assert c.velocity_setpoint_enu_m_s[2] == pytest.approx(-1.5, abs=FLOAT_TOL)


def test_velocity_limit_keeps_position_term_priority():
    # GIVEN a position term already at the limit and a perpendicular feed-forward
    c = make()
    c.update(0.0, at_origin(), Reference(0.0, [100.0, 0.0, 0.0], vel_enu_m_s=[0.0, 5.0, 0.0]))
    # THEN the horizontal setpoint points along the position error only (constrainXY)
    v = c.velocity_setpoint_enu_m_s
    assert v[:2] == pytest.approx([12.0, 0.0], abs=FLOAT_TOL)


def test_max_thrust_limit_is_exact_with_horizontal_margin():
    # GIVEN a setpoint that saturates vertical and horizontal thrust (PX4 MaxThrustLimit)
    cmd = make().update(0.0, at_origin(), Reference(0.0, [10.0, 10.0, 10.0]))
    R = quat_to_rotmat(cmd.q_wxyz)
    thr = cmd.thrust_n * R[:, 2] / N_PER_NORM  # normalized thrust vector
    # THEN the collective is MPC_THR_MAX (39.2 N) and the horizontal part is the margin 0.3
    assert cmd.thrust_n == pytest.approx(1.0 * N_PER_NORM, abs=1e-9)
    assert np.linalg.norm(thr[:2]) == pytest.approx(0.3, abs=1e-9)
    assert thr[2] == pytest.approx(math.sqrt(1.0 - 0.3**2), abs=1e-9)
    assert thr[0] == pytest.approx(thr[1], abs=1e-9)
    assert cmd.saturated


def test_min_thrust_limit_is_exact():
    # GIVEN a large downward feed-forward acceleration (PX4 IdleThrustInput)
    ref = Reference(0.0, np.zeros(3), acc_enu_m_s2=[0.0, 0.0, -100.0])
    cmd = make().update(0.0, at_origin(), ref)
    # THEN the thrust is MPC_THR_MIN * m g / hover = 4.704 N, level
    assert cmd.thrust_n == pytest.approx(0.12 * N_PER_NORM, abs=1e-9)
    assert tilt_rad(cmd.q_wxyz) == pytest.approx(0.0, abs=1e-9)
    assert cmd.saturated


def test_vertical_integrator_frozen_while_thrust_saturated():
    # GIVEN a vehicle held 100 m below its setpoint: thrust saturates at MPC_THR_MAX upward
    c = make()
    for k in range(200):
        cmd = c.update(0.01 * k, at_origin(0.01 * k), Reference(0.01 * k, [0.0, 0.0, 100.0]))
    assert cmd.thrust_n == pytest.approx(N_PER_NORM, abs=1e-9)
    # THEN the vertical integrator did not wind up
    assert c.integrator_enu_m_s2[2] == 0.0
    # AND WHEN the error is small (no saturation) the same integrator does integrate
    c2 = make()
    for k in range(200):
        c2.update(0.01 * k, at_origin(0.01 * k), Reference(0.01 * k, [0.0, 0.0, 0.1]))
    # i_z = Ki_z * (Kp_z * 0.1) * (199 * 0.01 s) = 2.0 * 0.1 * 1.99 (no motion, so no D term)
    assert c2.integrator_enu_m_s2[2] == pytest.approx(2.0 * 0.1 * 1.99, rel=1e-9)


def test_horizontal_tracking_anti_windup_converges_to_its_equilibrium():
    # GIVEN a vehicle held still 1000 m from its setpoint: the velocity setpoint is at its
    # 12 m/s limit, the P term asks 1.8*12 = 21.6 m/s^2 and the 45 deg tilt limit produces
    # g tan(45 deg) = 9.8 m/s^2.
    c = make()
    ref = Reference(0.0, [1000.0 / math.sqrt(2), 1000.0 / math.sqrt(2), 0.0])
    for k in range(6000):
        t = 0.01 * k
        c.update(t, at_origin(t), ref)
    # THEN the tracking anti-windup (gain 2/K_vp) holds the integrator where
    # |v_err| = (2/K_vp)(a_sp - a_produced): a_sp = 9.8 + 0.9*12 = 20.6 -> i = 20.6 - 21.6 = -1.0
    # along the error direction (time constant 1/(Ki*2/Kp*...) = 2.25 s, 60 s elapsed).
    i = c.integrator_enu_m_s2
    assert i[:2] == pytest.approx([-1.0 / math.sqrt(2)] * 2, abs=1e-6)


def test_vertical_integrator_is_limited_to_g():
    # GIVEN a persistent small climb error over a long time, and a low hover thrust (0.3) so
    # the thrust does not saturate before the integrator reaches g (with hover 0.5 it would
    # saturate at i_z = 7.8 m/s^2 and the anti-windup would freeze it there)
    c = make(PidGains(z_vel_i=3.0, thr_hover=0.3))
    for k in range(3000):
        t = 0.01 * k
        c.update(t, at_origin(t), Reference(t, [0.0, 0.0, 0.5]))
    # THEN |i_z| stops at g
    assert c.integrator_enu_m_s2[2] == pytest.approx(G, abs=FLOAT_TOL)


@pytest.mark.parametrize(
    "state",
    [
        VehicleState(0.0, [np.nan, 0, 0], np.zeros(3)),
        VehicleState(0.0, np.zeros(3), [0, np.inf, 0]),
        VehicleState(0.0, np.zeros(3), np.zeros(3), q_wxyz=[np.nan, 0, 0, 0]),
    ],
    ids=["nan-position", "inf-velocity", "nan-attitude"],
)
def test_invalid_state_gives_invalid_but_finite_command(state):
    # GIVEN a controller that has integrated for a while
    c = make()
    for k in range(10):
        c.update(0.01 * k, at_origin(0.01 * k), Reference(0.01 * k, [0.0, 0.0, 0.1]))
    before = c.integrator_enu_m_s2
    # WHEN the state is not finite
    cmd = c.update(0.2, state, Reference(0.2, [0.0, 0.0, 0.1]))
    # THEN the command is flagged invalid, contains no NaN, and the integrator is untouched
    assert not cmd.valid
    assert cmd.is_finite()
    assert np.array_equal(c.integrator_enu_m_s2, before)


def test_invalid_reference_gives_invalid_but_finite_command():
    cmd = make().update(0.0, at_origin(), Reference(0.0, [np.nan, 0.0, 0.0]))
    assert not cmd.valid and cmd.is_finite()


def test_same_time_twice_does_not_integrate():
    # GIVEN two updates at the same vehicle time
    c = make()
    ref = Reference(0.0, [0.0, 0.0, 0.1])
    c.update(0.0, at_origin(), ref)
    c.update(0.0, at_origin(), ref)
    # THEN the integrator has not moved (dt = 0)
    assert np.all(c.integrator_enu_m_s2 == 0.0)


def _mission_with_gains(gains: str) -> str:
    return ("vehicle: {mass_kg: 1.5, hover_thrust: 0.5}\n"
            f"controller:\n  name: pid\n  gains: {gains}\n"
            "segments: [{type: takeoff, height_m: 1.0}]\n")


def test_mission_gains_load_by_px4_name_and_bad_values_name_the_key_as_written():
    # GIVEN a mission's gains block mixing a PX4 parameter name and a field name
    m = parse_mission_text(_mission_with_gains("{MPC_XY_P: 1.2, z_vel_p: 5}"), "m.yaml")
    # THEN both reach the gains through the one loading path
    assert m.controller.gains.xy_p == 1.2 and m.controller.gains.z_vel_p == 5.0
    # AND an out-of-range value given by its PX4 name is reported under that name, with its line
    with pytest.raises(ConfigError, match=r"m.yaml: line 4: controller.gains.MPC_TILTMAX_AIR: 95"):
        parse_mission_text(_mission_with_gains("{MPC_TILTMAX_AIR: 95}"), "m.yaml")
    with pytest.raises(ConfigError, match=r"controller.gains.*xy_pp: unknown"):
        parse_mission_text(_mission_with_gains("{xy_pp: 1.0}"), "m.yaml")
    with pytest.raises(ConfigError, match=r"thr_min"):
        parse_mission_text(_mission_with_gains("{thr_min: 0.5, thr_max: 0.4}"), "m.yaml")
    with pytest.raises(ValueError, match=r"xy_p is given twice"):
        make_position_controller("pid", mass_kg=M, g_m_s2=G, gains={"xy_p": 1.0, "MPC_XY_P": 1.1})


def test_observer_is_refused():
    with pytest.raises(ValueError, match="no disturbance observer"):
        PidPositionController(mass_kg=M, g_m_s2=G, observer=object())


finite = st.floats(-50.0, 50.0, allow_nan=False)
vec3 = st.tuples(finite, finite, finite)


@settings(max_examples=150, deadline=None)
@given(
    pos=vec3,
    vel=vec3,
    ref_pos=vec3,
    acc=vec3,
    yaw=st.floats(-math.pi, math.pi),
    roll=st.floats(-1.0, 1.0),
    pitch=st.floats(-1.0, 1.0),
)
def test_output_always_finite_and_within_limits(pos, vel, ref_pos, acc, yaw, roll, pitch):
    # GIVEN any finite state and reference
    c = make()
    state = VehicleState(0.01, pos, vel, q_wxyz=euler_zyx_to_quat(roll, pitch, 0.0))
    cmd = c.update(0.01, state, Reference(0.01, ref_pos, acc_enu_m_s2=acc, yaw_rad=yaw))
    # THEN the command is valid, finite, thrust within [thr_min, thr_max] and tilt <= 45 deg
    assert cmd.valid and cmd.is_finite()
    assert 0.12 * N_PER_NORM - 1e-9 <= cmd.thrust_n <= 1.0 * N_PER_NORM + 1e-9
    assert tilt_rad(cmd.q_wxyz) <= math.radians(45.0) + 1e-9
    assert np.linalg.norm(cmd.q_wxyz) == pytest.approx(1.0, abs=1e-12)


@settings(max_examples=100, deadline=None)
@given(
    x=st.floats(-1, 1), y=st.floats(-1, 1), z=st.floats(-1, 1), lim=st.floats(0.05, 1.5)
)
def test_limit_tilt_keeps_unit_length_azimuth_and_bound(x, y, z, lim):
    v = np.array([x, y, z])
    if np.linalg.norm(v) < 1e-3:
        return
    v = v / np.linalg.norm(v)
    out = limit_tilt(v, lim)
    assert np.linalg.norm(out) == pytest.approx(1.0, abs=1e-12)
    assert math.acos(min(1.0, out[2])) <= lim + 1e-9
    if np.linalg.norm(v[:2]) > 1e-6 and math.acos(min(1.0, v[2])) > lim:
        # azimuth preserved: horizontal parts parallel
        assert float(out[0] * v[1] - out[1] * v[0]) == pytest.approx(0.0, abs=1e-9)
        assert float(out[:2] @ v[:2]) > 0
