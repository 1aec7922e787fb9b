"""Physics, inner loop and airframe data of the plant (pure, no sockets)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from offboard_fxt.disturbances import case1
from offboard_fxt.errors import ConfigError
from offboard_fxt.frames import euler_zyx_to_quat, quat_to_euler_zyx
from sitl_plant.airframe import load_airframe, parse_airframe
from sitl_plant.autopilot import AttitudeControl, Mixer, PositionControl, PositionSetpoint
from sitl_plant.cli import fxt_attitude_law
from sitl_plant.params import PX4_DEFAULTS, ParamStore
from sitl_plant.physics import ExternalInput, MotorCommand, Physics, PlantState
from sitl_plant.vehicle import Environment, SimVehicle, parse_disturbance

X500 = load_airframe("x500")


def _airborne(phys: Physics, thrust_each_n: float, q=(1.0, 0.0, 0.0, 0.0)) -> PlantState:
    return PlantState(
        pos_ned_m=np.array([0.0, 0.0, -10.0]), q_wxyz=np.array(q, dtype=float),
        rotor_thrust_n=np.full(4, thrust_each_n), on_ground=False,
    )


def test_x500_airframe_has_the_documented_mass_inertia_and_hover_thrust():
    # GIVEN the bundled x500 file WHEN loaded THEN the values of the issue are there, and the
    # maximum thrust follows from hover 0.60 with the linear model: 2 * 9.81 / 0.6 = 32.7 N.
    assert X500.mass_kg == 2.0
    assert X500.inertia_kg_m2 == (0.0217, 0.0217, 0.040)
    assert X500.hover_thrust == 0.60
    assert X500.max_thrust_n == pytest.approx(2.0 * 9.81 / 0.60, rel=1e-12)


def test_hover_thrust_holds_altitude_in_free_flight():
    # GIVEN motors at the hover command and the rotors already spun up
    phys = Physics(X500)
    s = _airborne(phys, X500.mass_kg * X500.g_m_s2 / 4)
    cmd = MotorCommand(np.full(4, X500.hover_thrust))
    # WHEN 2 s pass
    for _ in range(2000):
        s = phys.step(s, cmd, 1e-3)
    # THEN the height has not moved (only float round-off: < 1 mm) and it stays level
    assert s.pos_ned_m[2] == pytest.approx(-10.0, abs=1e-3)
    assert np.allclose(s.vel_ned_m_s, 0.0, atol=1e-3)
    assert np.allclose(s.q_wxyz, [1, 0, 0, 0], atol=1e-9)


def test_known_tilt_gives_the_expected_horizontal_acceleration():
    # GIVEN 20 deg of pitch (nose up) with thrust balancing gravity along the body axis
    phys = Physics(X500)
    theta = math.radians(20.0)
    q = euler_zyx_to_quat(0.0, theta, 0.0)
    t_total = X500.mass_kg * X500.g_m_s2
    s = _airborne(phys, t_total / 4, q)
    u = X500.hover_thrust  # linear model: this command gives exactly m g in total
    # WHEN one step is taken with no drag contribution (at rest)
    s1 = phys.step(s, MotorCommand(np.full(4, u)), 1e-3)
    # THEN a_north = -T/m sin(theta) (nose up tilts the thrust backwards), a_down = g - T/m cos
    a = s1.accel_ned_m_s2
    assert a[0] == pytest.approx(-t_total / X500.mass_kg * math.sin(theta), rel=1e-6)
    assert a[2] == pytest.approx(X500.g_m_s2 - t_total / X500.mass_kg * math.cos(theta), rel=1e-6)
    assert a[1] == pytest.approx(0.0, abs=1e-9)


def test_motor_lag_reaches_63_percent_after_one_time_constant():
    # GIVEN stopped rotors WHEN full command for tau_up THEN 1 - 1/e of the maximum thrust
    phys = Physics(X500)
    s = _airborne(phys, 0.0)
    n = round(X500.motor_tau_up_s / 1e-4)
    for _ in range(n):
        s = phys.step(s, MotorCommand(np.ones(4)), 1e-4)
    assert s.rotor_thrust_n[0] / X500.rotor_max_thrust_n == pytest.approx(1 - math.exp(-1), rel=1e-6)


def test_per_motor_thrust_is_limited_to_the_maximum():
    # GIVEN commands above 1 and below 0 WHEN settled THEN thrust is clipped to [0, T_max] exactly
    phys = Physics(X500)
    s = _airborne(phys, 0.0)
    for _ in range(1000):
        s = phys.step(s, MotorCommand(np.array([5.0, 1.0, -3.0, 0.0])), 1e-3)
    assert s.rotor_thrust_n[0] == pytest.approx(X500.rotor_max_thrust_n, rel=1e-9)
    assert s.rotor_thrust_n[1] == pytest.approx(X500.rotor_max_thrust_n, rel=1e-9)
    assert s.rotor_thrust_n[2] == pytest.approx(0.0, abs=1e-12)


def test_quadratic_thrust_model_option():
    # GIVEN thrust_model_factor 1 WHEN commanding u = 0.5 THEN thrust is T_max * 0.25
    data = {
        "mass_kg": 2.0, "inertia_kg_m2": [0.02, 0.02, 0.04], "hover_thrust": 0.6,
        "thrust_model_factor": 1.0,
        "rotors": [{"x_m": 0.2, "y_m": 0.2, "spin": "ccw"}, {"x_m": -0.2, "y_m": -0.2, "spin": "ccw"},
                   {"x_m": 0.2, "y_m": -0.2, "spin": "cw"}, {"x_m": -0.2, "y_m": 0.2, "spin": "cw"}],
    }
    af = parse_airframe(data, "quad.yaml")
    phys = Physics(af)
    s = _airborne(phys, 0.0)
    for _ in range(2000):
        s = phys.step(s, MotorCommand(np.full(4, 0.5)), 1e-3)
    assert s.rotor_thrust_n[0] == pytest.approx(0.25 * af.rotor_max_thrust_n, rel=1e-6)
    # and hover 0.6 still balances gravity: 4 * T_max * 0.36 = m g
    assert 4 * af.rotor_max_thrust_n * 0.36 == pytest.approx(2.0 * 9.81, rel=1e-12)


def test_vehicle_stands_on_its_legs_and_cannot_sink():
    # GIVEN a vehicle on the ground with motors at 2/3 of its weight (0.4 against hover 0.6)
    phys = Physics(X500)
    gear = X500.gear
    s = phys.initial_state(yaw_rad=0.3)
    for _ in range(500):
        s = phys.step(s, MotorCommand(np.full(4, 0.4)), 1e-3)
    # THEN it stands on its feet, the legs carrying the rest of the weight: at equilibrium each
    # leg's compression is the deflection times the weight share left, so the centre of mass
    # rises by deflection * 2/3 (1e-7 m: the spring-damper settling left after 0.5 s); at rest,
    # level, heading kept
    assert s.on_ground
    assert s.pos_ned_m[2] == pytest.approx(-gear.deflection_m * 0.4 / X500.hover_thrust, abs=1e-7)
    assert np.allclose(s.vel_ned_m_s, 0.0, atol=1e-6)
    assert quat_to_euler_zyx(s.q_wxyz)[0:2] == pytest.approx((0.0, 0.0), abs=1e-9)
    assert quat_to_euler_zyx(s.q_wxyz)[2] == pytest.approx(0.3, abs=1e-12)
    # WHEN it falls from 1 m with motors off THEN the legs stop it: they compress by less than
    # 3 cm beyond their rest (4.4 m/s into critically damped legs), and it comes to rest
    # standing, the centre of mass back at z = 0 within 0.1 mm
    s = PlantState(pos_ned_m=np.array([0.0, 0.0, -1.0]), on_ground=False)
    deepest = -1.0
    for _ in range(3000):
        s = phys.step(s, MotorCommand(np.zeros(4)), 1e-3)
        deepest = max(deepest, float(s.pos_ned_m[2]))
    assert 0.0 < deepest < 0.03
    assert s.on_ground and s.pos_ned_m[2] == pytest.approx(0.0, abs=1e-4)
    assert quat_to_euler_zyx(s.q_wxyz)[0:2] == pytest.approx((0.0, 0.0), abs=1e-9)


def test_external_acceleration_acts_as_configured():
    # GIVEN hover and an external acceleration of (0.5, -0.2, 0.3) m/s^2 NED
    phys = Physics(X500)
    s = _airborne(phys, X500.mass_kg * X500.g_m_s2 / 4)
    ext = ExternalInput(accel_ned_m_s2=(0.5, -0.2, 0.3), ang_accel_frd_rad_s2=(0.1, 0.0, -0.2))
    s1 = phys.step(s, MotorCommand(np.full(4, X500.hover_thrust)), 1e-3, ext)
    # THEN the body accelerates by exactly that (no drag at rest)
    assert np.allclose(s1.accel_ned_m_s2, [0.5, -0.2, 0.3], atol=1e-9)
    assert np.allclose(s1.omega_frd_rad_s / 1e-3, [0.1, 0.0, -0.2], atol=1e-9)


def test_case1_disturbance_is_converted_from_enu_flu_to_ned_frd():
    # GIVEN case 1 (ENU accelerations, FLU angular accelerations) WHEN sampled at t = 1.3 s
    env = Environment("case1")
    d = case1(1.3)
    e = env(1.3)
    # THEN north = d_y, east = d_x, down = -d_z; FRD = (roll, -pitch, -yaw); table step 5 ms
    assert e.accel_ned_m_s2 == pytest.approx((d[1], d[0], -d[2]), abs=2e-5)
    assert e.ang_accel_frd_rad_s2 == pytest.approx((d[3], -d[4], -d[5]), abs=2e-5)


def test_wind_pushes_the_vehicle_downwind_through_drag():
    # GIVEN a 5 m/s wind towards east WHEN hovering level for 1 s THEN it drifts east
    v = SimVehicle("x500", disturbance="wind:0,5,0")
    v.state = PlantState(pos_ned_m=np.array([0.0, 0.0, -5.0]),
                         rotor_thrust_n=np.full(4, 2 * 9.81 / 4), on_ground=False)
    v.arm()
    v.set_attitude_target([1, 0, 0, 0], X500.hover_thrust)
    v.step(1.0)
    # expected ~ (drag/m) * wind * t^2 / 2 = 0.125 * 5 * 0.5 = 0.31 m; drag decay makes it less
    assert 0.2 < v.state.pos_ned_m[1] < 0.32


def test_bad_disturbance_text_is_a_user_error():
    with pytest.raises(Exception, match="wind:N,E,D"):
        parse_disturbance("wind:1,2")


@settings(max_examples=40, deadline=None)
@given(st.lists(st.floats(-20, 20), min_size=3, max_size=3))
def test_attitude_stays_a_unit_quaternion_under_any_body_rate(rate):
    # GIVEN any body rate held for 200 steps THEN |q| = 1 within round-off
    phys = Physics(X500)
    s = PlantState(pos_ned_m=np.array([0.0, 0.0, -100.0]), omega_frd_rad_s=np.array(rate),
                   on_ground=False)
    for _ in range(200):
        s = phys.step(s, MotorCommand(np.full(4, 0.6)), 1e-3)
    assert float(np.linalg.norm(s.q_wxyz)) == pytest.approx(1.0, abs=1e-12)


def test_roll_step_response_is_px4_like():
    # GIVEN the x500 hovering WHEN a 10 deg roll step is commanded
    v = SimVehicle("x500")
    v.state = PlantState(pos_ned_m=np.array([0.0, 0.0, -10.0]),
                         rotor_thrust_n=np.full(4, 2 * 9.81 / 4), on_ground=False)
    v.arm()
    v.set_attitude_target(euler_zyx_to_quat(math.radians(10), 0, 0), X500.hover_thrust)
    rolls = []
    for _ in range(100):
        v.step(0.005)
        rolls.append(math.degrees(quat_to_euler_zyx(v.state.q_wxyz)[0]))
    rolls = np.array(rolls)
    # THEN (PX4 x500 with default MC_* gains: ~0.2-0.3 s to 90 %, little overshoot)
    t90 = (np.argmax(rolls >= 9.0) + 1) * 0.005
    assert 0.1 <= t90 <= 0.35
    assert rolls.max() <= 11.0  # < 10 % overshoot
    assert rolls[-1] == pytest.approx(10.0, abs=0.3)


def test_rate_setpoint_is_limited_to_mc_rate_max():
    # GIVEN a 170 deg roll error WHEN the attitude loop runs THEN rate = MC_ROLLRATE_MAX exactly
    ps = ParamStore(PX4_DEFAULTS)
    ac = AttitudeControl(ps)
    r = ac.update(np.array([1.0, 0, 0, 0]), euler_zyx_to_quat(math.radians(170), 0, 0))
    assert r[0] == pytest.approx(math.radians(220.0), rel=1e-12)
    ps.set("MC_ROLLRATE_MAX", 90.0)
    r = ac.update(np.array([1.0, 0, 0, 0]), euler_zyx_to_quat(math.radians(170), 0, 0))
    assert r[0] == pytest.approx(math.radians(90.0), rel=1e-12)


def test_position_controller_tilt_and_thrust_limits_are_exact():
    ps = ParamStore(PX4_DEFAULTS)
    ps.set("MPC_THR_HOVER", 0.6)
    pc = PositionControl(ps)
    # GIVEN a 100 m position error north while flying 10 m/s south (the demanded acceleration
    # 1.8 * 15 m/s^2 asks for 70 deg) WHEN controlled THEN the tilt is MPC_TILTMAX_AIR (45 deg)
    q, thr = pc.update(np.zeros(3), np.array([-10.0, 0, 0]),
                       PositionSetpoint(np.array([100.0, 0, 0]), np.zeros(3), 0.0), 0.01)
    roll, pitch, _ = quat_to_euler_zyx(q)
    assert math.degrees(-pitch) == pytest.approx(45.0, abs=1e-9)
    # GIVEN a large downward error THEN thrust is MPC_THR_MIN (0.12) exactly
    pc.reset()
    _, thr = pc.update(np.zeros(3), np.array([0, 0, -5.0]),
                       PositionSetpoint(np.array([0, 0, 100.0]), np.zeros(3), 0.0), 0.01)
    assert thr == 0.12
    # GIVEN a large upward error THEN thrust is MPC_THR_MAX (1.0) exactly
    pc.reset()
    _, thr = pc.update(np.zeros(3), np.array([0, 0, 5.0]),
                       PositionSetpoint(np.array([0, 0, -100.0]), np.zeros(3), 0.0), 0.01)
    assert thr == 1.0


def test_mixer_keeps_commands_in_range_and_prioritises_roll_over_yaw():
    ps = ParamStore(PX4_DEFAULTS)
    mx = Mixer(X500, ps)
    u = mx.allocate(0.9, np.array([0.8, 0.0, 1.0]))
    assert np.all((u >= 0.0) & (u <= 1.0))
    # roll torque still produced with the right sign: left rotors (y < 0) higher
    left = [i for i, r in enumerate(X500.rotors) if r.y_m < 0]
    right = [i for i, r in enumerate(X500.rotors) if r.y_m > 0]
    assert u[left].mean() > u[right].mean()
    assert mx.saturation[2] == 1.0  # yaw gave way


def test_mixer_normalisation_does_not_depend_on_the_airframes_scale():
    """GIVEN the x500 and the same airframe at 345940 kg (a mass the airframe fuzz test drew,
    which made the mixer divide by zero: its absolute 1e-6 threshold saw no non-zero entry in
    a pseudo-inverse scaled by 1 / rotor thrust) WHEN each mixer is built THEN both normalised
    matrices are equal (the normalisation is scale-free) and allocate within [0, 1]."""
    import dataclasses

    big = dataclasses.replace(X500, mass_kg=345940.0)
    ps = ParamStore(PX4_DEFAULTS)
    a, b = Mixer(X500, ps), Mixer(big, ps)
    assert np.allclose(a.mix, b.mix, rtol=1e-9, atol=0.0)
    u = b.allocate(0.5, np.array([0.2, -0.1, 0.05]))
    assert np.all((u >= 0.0) & (u <= 1.0))


def test_airframe_errors_name_file_field_and_value(tmp_path):
    p = tmp_path / "bad.yaml"
    p.write_text("mass_kg: -1\ninertia_kg_m2: [1, 1, 1]\nhover_thrust: 0.5\nrotors: []\n")
    with pytest.raises(ConfigError) as e:
        load_airframe(p)
    assert str(p) in str(e.value) and "mass_kg" in str(e.value) and "-1" in str(e.value)
    p.write_text("mass_kg: 1\ninertia_kg_m2: [1, 1]\nhover_thrust: 0.5\nrotors: []\n")
    with pytest.raises(ConfigError, match=r"inertia_kg_m2.*\[1, 1\]"):
        load_airframe(p)
    p.write_text("mass_kg: [\n")
    with pytest.raises(ConfigError, match="line"):
        load_airframe(p)
    with pytest.raises(ConfigError, match="no such airframe"):
        load_airframe("nonexistent_frame")


def test_fxt_attitude_loop_option_tracks_an_attitude_step():
    # GIVEN the paper's FxT law as inner loop WHEN a (10, -5, 17) deg step is commanded
    v = SimVehicle("x500", attitude_law=fxt_attitude_law())
    v.state = PlantState(pos_ned_m=np.array([0.0, 0.0, -10.0]),
                         rotor_thrust_n=np.full(4, 2 * 9.81 / 4), on_ground=False)
    v.arm()
    v.set_attitude_target(euler_zyx_to_quat(math.radians(10), math.radians(-5), 0.3), 0.6)
    v.step(1.5)
    r, p, y = quat_to_euler_zyx(v.state.q_wxyz)
    # THEN within 0.5 deg after 1.5 s (section 13 attitude gains, settling ~0.6 s)
    assert math.degrees(r) == pytest.approx(10.0, abs=0.5)
    assert math.degrees(p) == pytest.approx(-5.0, abs=0.5)
    assert y == pytest.approx(0.3, abs=math.radians(0.5))


def test_position_controller_velocity_limits_are_exact():
    ps = ParamStore(PX4_DEFAULTS)
    ps.set("MPC_THR_HOVER", 0.6)
    ps.set("MPC_THR_MAX", 5.0)  # lift the thrust clip so the vertical velocity limit shows
    g = 9.81
    pc = PositionControl(ps, g)
    # GIVEN far away north at rest WHEN controlled THEN vel_sp = MPC_XY_CRUISE (5 m/s), so the
    # tilt is atan(MPC_XY_VEL_P_ACC * 5 / g) = atan(1.8 * 5 / 9.81)
    q, _ = pc.update(np.zeros(3), np.zeros(3), PositionSetpoint(np.array([1e3, 0, 0]), np.zeros(3), 0.0), 1e-9)
    assert -quat_to_euler_zyx(q)[1] == pytest.approx(math.atan(1.8 * 5.0 / g), abs=1e-12)
    # far below the setpoint at rest THEN vz_sp = -MPC_Z_VEL_MAX_UP (3 m/s):
    # thrust = hover (1 + MPC_Z_VEL_P_ACC * 3 / g)
    pc.reset()
    _, thr = pc.update(np.zeros(3), np.zeros(3), PositionSetpoint(np.array([0, 0, -1e3]), np.zeros(3), 0.0), 1e-9)
    assert thr == pytest.approx(0.6 * (1 + 4.0 * 3.0 / g), rel=1e-9)
    # far above THEN vz_sp = MPC_Z_VEL_MAX_DN (1.5 m/s): thrust = hover (1 - 4 * 1.5 / g)
    pc.reset()
    _, thr = pc.update(np.zeros(3), np.zeros(3), PositionSetpoint(np.array([0, 0, 1e3]), np.zeros(3), 0.0), 1e-9)
    assert thr == pytest.approx(0.6 * (1 - 4.0 * 1.5 / g), rel=1e-9)


def test_rate_integrator_is_limited_to_mc_rr_int_lim():
    # GIVEN a constant 0.5 rad/s roll-rate error for 100 s WHEN integrated THEN the integral
    # stops at MC_RR_INT_LIM (0.3) exactly; pitch (no error) stays 0
    from sitl_plant.autopilot import RateControl

    rc = RateControl(ParamStore(PX4_DEFAULTS))
    for _ in range(50000):
        rc.update(np.zeros(3), np.array([0.5, 0.0, 0.0]), 2e-3, False)
    assert rc.integral[0] == 0.3
    assert rc.integral[1] == 0.0
    # and landed resets it (PX4 resets the integrators on the ground)
    rc.update(np.zeros(3), np.array([0.5, 0.0, 0.0]), 2e-3, True)
    assert rc.integral[0] == 0.0


@settings(max_examples=200, deadline=None)
@given(st.floats(-1.0, 2.0), st.lists(st.floats(-3.0, 3.0), min_size=3, max_size=3))
def test_mixer_commands_always_in_unit_range(thrust, torque):
    mx = Mixer(X500, ParamStore(PX4_DEFAULTS))
    u = mx.allocate(thrust, np.array(torque))
    assert np.all(np.isfinite(u)) and np.all(u >= 0.0) and np.all(u <= 1.0)


@settings(max_examples=200, deadline=None)
@given(st.lists(st.floats(-1.0, 1.0), min_size=3, max_size=3), st.floats(-math.pi, math.pi))
def test_attitude_from_body_z_points_the_body_z_axis(z, yaw):
    from offboard_fxt.frames import quat_to_rotmat
    from sitl_plant.autopilot import attitude_from_body_z

    z = np.array(z)
    assume(np.linalg.norm(z) > 1e-3 and z[2] > 0.05)  # upright hemisphere, as PX4 uses it
    q = attitude_from_body_z(z, yaw)
    assert float(np.linalg.norm(q)) == pytest.approx(1.0, abs=1e-12)
    assert np.allclose(quat_to_rotmat(q)[:, 2], z / np.linalg.norm(z), atol=1e-9)


@pytest.mark.parametrize("spec", ["case1", "case2", "wind:1,2,0", "wind:1,2,0,0.5"])
def test_per_step_disturbance_rows_equal_the_external_input(spec):
    # the vehicle's fast per-step path must apply exactly what Environment(t) states
    env = Environment(spec, seed=3, duration_s=60.0)
    out = np.zeros(9)
    for t in (0.0, 0.0123, 1.3, 17.77, 500.0):
        e = env(t)
        env.row_into(t, out)
        ref = [*e.accel_ned_m_s2, *e.ang_accel_frd_rad_s2, *e.wind_ned_m_s]
        assert np.allclose(out, ref, atol=1e-12)
