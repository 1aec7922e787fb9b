"""The plant on the ground: legs and friction, tip-over and crash, the autopilot's land detector
and crash reaction, the estimate's drift while the vehicle stands (pure, no sockets)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from offboard_fxt.errors import ConfigError
from sitl_plant.airframe import load_airframe, parse_airframe
from sitl_plant.commander import Commander
from sitl_plant.estimate import Estimator
from sitl_plant.physics import ExternalInput, MotorCommand, Physics, PlantState
from sitl_plant.vehicle import SimVehicle

G = 9.81


def _roll_q(deg: float) -> np.ndarray:
    h = math.radians(deg) / 2
    return np.array([math.cos(h), math.sin(h), 0.0, 0.0])  # roll about body x (FRD -> NED)


def _tilt_deg(q) -> float:
    w, x, y, z = q
    return math.degrees(math.acos(max(-1.0, min(1.0, 1 - 2 * (x * x + y * y)))))


def _low_wide(mu_s: float = 0.6, mu_k: float = 0.4):
    # feet 0.3 m out and 3 cm below the centre of mass: a push at the centre of mass would need
    # 10 g to tip it (tan tip = 10), so only friction decides whether it slides
    return parse_airframe({
        "name": "low_wide", "mass_kg": 1.0, "inertia_kg_m2": [0.02, 0.02, 0.04], "hover_thrust": 0.5,
        "rotors": [{"x_m": 0.2, "y_m": 0.2, "spin": "ccw"}, {"x_m": -0.2, "y_m": -0.2, "spin": "ccw"},
                   {"x_m": 0.2, "y_m": -0.2, "spin": "cw"}, {"x_m": -0.2, "y_m": 0.2, "spin": "cw"}],
        "landing_gear": {"foot_x_m": 0.3, "foot_y_m": 0.3, "foot_z_m": 0.03,
                         "friction_static": mu_s, "friction_kinetic": mu_k},
    }, "low_wide.yaml")


def _push(phys: Physics, s: PlantState, accel_north_m_s2: float, seconds: float) -> PlantState:
    ext = ExternalInput(accel_ned_m_s2=(accel_north_m_s2, 0.0, 0.0))
    off = MotorCommand(np.zeros(4))
    for _ in range(int(round(seconds / 1e-3))):
        s = phys.step(s, off, 1e-3, ext)
    return s


# ---------------------------------------------------------------------------------- airframes
def test_bundled_landing_gear_values_and_tip_angles():
    # GIVEN the bundled airframes WHEN loaded THEN their feet are the cited / stated values
    # (x500: PX4's Gazebo x500 skids; sih_quadx and arducopter_quad: the same gear scaled to
    # their arm) and the tip angle is atan(min(x, y) / z) exactly: 28.8 deg for all three
    x5, sih, apm = (load_airframe(n).gear for n in ("x500", "sih_quadx", "arducopter_quad"))
    assert (x5.foot_x_m, x5.foot_y_m, x5.foot_z_m) == (0.125, 0.132, 0.227)
    assert (x5.friction_static, x5.friction_kinetic) == (1.0, 1.0)
    assert (sih.foot_x_m, sih.foot_y_m, sih.foot_z_m) == (0.1437, 0.1517, 0.2609)
    assert (apm.foot_x_m, apm.foot_y_m, apm.foot_z_m) == (0.0889, 0.0938, 0.1614)
    for g in (sih, apm):
        assert (g.friction_static, g.friction_kinetic, g.deflection_m) == (0.6, 0.45, 0.002)
    assert x5.tip_angle_rad == math.atan(0.125 / 0.227)
    assert math.degrees(x5.tip_angle_rad) == pytest.approx(28.84, abs=0.01)
    assert math.degrees(sih.tip_angle_rad) == pytest.approx(28.84, abs=0.01)
    assert math.degrees(apm.tip_angle_rad) == pytest.approx(28.84, abs=0.02)


def test_family_members_scale_the_gear_with_their_size():
    # GIVEN a 5 kg member (lengths x 5^(1/3)) THEN its feet scale with it and its tip angle is
    # sih_quadx's
    big = load_airframe("family:mass=5").gear
    sih = load_airframe("sih_quadx").gear
    k = 5 ** (1 / 3)
    assert big.foot_z_m == pytest.approx(sih.foot_z_m * k, rel=1e-12)
    assert big.tip_angle_rad == pytest.approx(sih.tip_angle_rad, rel=1e-12)


@pytest.mark.parametrize("field, value, says", [
    ("foot_z_m", 0.0, "must be > 0.0"),
    ("friction_static", -0.1, "must be >= 0.0"),
    ("deflection_m", 0.2, "must be <= 0.05"),
    ("wheels", 1, "unknown field"),
    ("model", "skids", "must be one of legs, sih, got 'skids'"),
])
def test_bad_landing_gear_is_one_line_naming_the_field(field, value, says):
    data = {"mass_kg": 1.0, "inertia_kg_m2": [0.02, 0.02, 0.04], "hover_thrust": 0.5,
            "rotors": [{"x_m": 0.2, "y_m": 0.2, "spin": "ccw"}, {"x_m": -0.2, "y_m": -0.2, "spin": "ccw"},
                       {"x_m": 0.2, "y_m": -0.2, "spin": "cw"}, {"x_m": -0.2, "y_m": 0.2, "spin": "cw"}],
            "landing_gear": {field: value}}
    with pytest.raises(ConfigError, match=f"landing_gear.{field}: {says}"):
        parse_airframe(data, "q.yaml")


def test_kinetic_friction_above_static_is_refused():
    with pytest.raises(ConfigError, match="friction_kinetic: must be <= friction_static"):
        _low_wide(mu_s=0.3, mu_k=0.5)


# ---------------------------------------------------------------------------------- friction
def test_friction_holds_below_the_static_limit_and_slides_above_it():
    af = _low_wide(mu_s=0.6, mu_k=0.4)
    phys = Physics(af)
    s = _push(phys, phys.initial_state(), 0.0, 0.2)
    # WHEN pushed north at 0.8 x the static limit for 2 s THEN it stands: only the feet's
    # tangential springs give (0.8 * 0.6 g / (4 k_t) = 0.96 mm at k_t = m g / (4 * 2 mm))
    held = _push(phys, s, 0.8 * 0.6 * G, 2.0)
    assert abs(held.pos_ned_m[0]) < 1.5e-3
    assert abs(held.vel_ned_m_s[0]) < 1e-3
    # WHEN pushed at 1.2 x the static limit THEN it breaks away and slides at the kinetic
    # friction: after 1 s its speed is (1.2 * 0.6 - 0.4) g * 1 s (2 %: the breakaway takes a
    # few milliseconds to load the springs)
    slid = _push(phys, s, 1.2 * 0.6 * G, 1.0)
    assert slid.vel_ned_m_s[0] == pytest.approx((1.2 * 0.6 - 0.4) * G, rel=0.02)


def test_a_sliding_vehicle_keeps_sliding_between_the_kinetic_and_static_limits_then_grips():
    af = _low_wide(mu_s=0.6, mu_k=0.4)
    phys = Physics(af)
    s = _push(phys, phys.initial_state(), 0.0, 0.2)
    # GIVEN it broke away (0.8 g push for 0.3 s)
    s = _push(phys, s, 0.8 * G, 0.3)
    v0 = float(s.vel_ned_m_s[0])
    assert v0 > 0.5
    # WHEN the push drops to 0.5 g, below the static but above the kinetic limit THEN it does
    # not stop: it keeps accelerating at (0.5 - 0.4) g (2 %)
    s = _push(phys, s, 0.5 * G, 0.5)
    assert s.vel_ned_m_s[0] - v0 == pytest.approx(0.1 * G * 0.5, rel=0.02)
    # WHEN the push drops to 0.3 g, below the kinetic limit THEN it slows at 0.1 g, stops and
    # grips: standing still after the stop (1 mm/s: the re-gripping springs settling)
    s = _push(phys, s, 0.3 * G, (s.vel_ned_m_s[0] / (0.1 * G)) + 0.5)
    assert abs(s.vel_ned_m_s[0]) < 1e-3
    x_stop = float(s.pos_ned_m[0])
    s = _push(phys, s, 0.3 * G, 1.0)
    assert abs(s.pos_ned_m[0] - x_stop) < 1e-3


@pytest.mark.parametrize("name", ["sih_quadx", "x500"])
def test_a_small_horizontal_thrust_share_does_not_slide_it_a_large_one_does(name):
    # GIVEN the vehicle armed on its legs, PX4's attitude loop asked for a small tilt at half
    # hover thrust: horizontal share 0.5 W sin 5 deg = 0.04 W against a static friction of at
    # least 0.6 (W - 0.5 W cos 5 deg) = 0.3 W
    v = SimVehicle(name, disturbance="none")
    v.arm()
    v.set_attitude_target(_roll_q(5.0), 0.5 * v.airframe.hover_thrust)
    v.step(1.0)
    # THEN it stands where it stood (2 mm: the legs' springs), no foot slides
    assert np.hypot(*v.state.pos_ned_m[:2]) < 2e-3
    assert not np.any(v._gear[:4, 2] == 2.0)
    # GIVEN the same at 0.97 hover thrust and 8 deg: share 0.97 W sin 8 deg = 0.135 W against
    # 0.6 (W - 0.97 W cos 8 deg) = 0.024 W (x500: 1.0 x 0.039 W, so it slides slower)
    v = SimVehicle(name, disturbance="none")
    v.arm()
    v.set_attitude_target(_roll_q(8.0), 0.97 * v.airframe.hover_thrust)
    slid = 0.0
    for _ in range(100):
        v.step(0.01)
        if v.state.on_ground:
            slid = max(slid, float(abs(v.state.pos_ned_m[1])))
    # THEN it slides sideways along the ground: more than 8 cm within 1 s while still touching
    # (measured 0.32 m sih_quadx, 0.13 m x500; standing it moved under 2 mm)
    assert slid > 0.08
    assert not v.crashed


# ---------------------------------------------------------------------------------- tip-over
def _on_right_edge(phys: Physics, tilt_deg: float) -> PlantState:
    """At rest on the two right feet (body y > 0), rolled right by ``tilt_deg``: the feet just
    compressed by the half weight each carries."""
    g = phys.airframe.gear
    th = math.radians(tilt_deg)
    foot_z_world = g.foot_y_m * math.sin(th) + g.foot_z_m * math.cos(th)
    plane_z = g.foot_z_m - g.deflection_m
    z = plane_z - foot_z_world + 2 * g.deflection_m
    return PlantState(pos_ned_m=np.array([0.0, 0.0, z]), q_wxyz=_roll_q(tilt_deg), on_ground=True,
                      rotor_thrust_n=np.zeros(4))


@pytest.mark.parametrize("name", ["x500", "sih_quadx", "arducopter_quad"])
def test_the_vehicle_falls_back_below_its_tip_angle_and_over_above_it(name):
    af = load_airframe(name)
    phys = Physics(af)
    tip = math.degrees(math.atan(af.gear.foot_y_m / af.gear.foot_z_m))  # the roll edge
    off = MotorCommand(np.zeros(4))
    # 1.5 deg either side: the legs' compression (a few mm against 0.16-0.26 m of leg) moves the
    # pivot by well under a degree
    for delta, back in ((-1.5, True), (1.5, False)):
        s = _on_right_edge(phys, tip + delta)
        for _ in range(3000):
            s = phys.step(s, off, 1e-3)
        tilt = _tilt_deg(s.q_wxyz)
        if back:
            assert tilt < 1.0, (name, delta, tilt)  # back on its four feet
        else:
            assert tilt > 60.0, (name, delta, tilt)  # over the edge, onto its side


def test_tilted_past_the_tip_angle_with_thrust_it_crashes_and_the_rotors_stay_stopped():
    # GIVEN sih_quadx armed on the ground, PX4's attitude loop asked for 35 deg of roll at half
    # hover thrust (the real take-offs' command)
    v = SimVehicle("sih_quadx", disturbance="none")
    v.arm()
    v.set_attitude_target(_roll_q(35.0), 0.5 * v.airframe.hover_thrust)
    tip = math.degrees(v.airframe.gear.tip_angle_rad)
    # WHEN it rolls on its feet THEN the crash is latched the moment the tilt passes the tip
    # angle (the first step beyond it: 0.3 deg at most at the rate it falls)
    for _ in range(300):
        v.step(0.01)
        if v.crashed:
            break
    assert v.crashed
    assert tip < _tilt_deg(v.state.q_wxyz) < tip + 1.5
    assert "tipped over on the ground" in v.crash_reason and "tip angle 28.8 deg" in v.crash_reason
    assert v.state.rotor_thrust_n.sum() == 0.0
    # ... and it stays crashed with the rotors stopped, whatever is commanded
    v.set_attitude_target([1.0, 0.0, 0.0, 0.0], 1.0)
    for _ in range(100):
        v.step(0.01)
        assert v.crashed and v.state.rotor_thrust_n.sum() == 0.0
    assert v.thrust_ceiling() == 0.0


def test_sih_ground_holds_the_position_lets_the_attitude_lean_and_lets_go_above_the_weight():
    # GIVEN sih_quadx_ekf2 on PX4 SIH's own ground (no feet), armed, PX4's attitude loop asked
    # for 35 deg of roll at half hover thrust (the real take-offs' command on the ground)
    v = SimVehicle("sih_quadx_ekf2", disturbance="none")
    assert v.airframe.gear.model == "sih"
    v.arm()
    v.set_attitude_target(_roll_q(35.0), 0.5 * v.airframe.hover_thrust)
    for _ in range(200):
        v.step(0.01)
    s = v.state
    # THEN after 2 s it stands where it stood, to the bit, leaning 35 deg (within 0.5 deg: PX4's
    # attitude loop has settled), on the ground and not crashed: SIH's ground cancels every
    # force, takes no torque, and nothing tips over (sih_quadx on legs crashes here)
    assert np.array_equal(s.pos_ned_m, np.zeros(3)) and np.array_equal(s.vel_ned_m_s, np.zeros(3))
    assert _tilt_deg(s.q_wxyz) == pytest.approx(35.0, abs=0.5)
    assert s.on_ground and not v.crashed
    # WHEN the thrust's vertical part passes the weight (1.5 hover x cos 35 = 1.23 weight)
    v.set_attitude_target(_roll_q(35.0), 1.5 * v.airframe.hover_thrust)
    for _ in range(50):
        v.step(0.01)
    s = v.state
    # THEN the ground lets go: it climbs and lurches to its right (east: +y NED at yaw 0)
    assert not s.on_ground and s.pos_ned_m[2] < -0.02 and s.pos_ned_m[1] > 0.05, s.pos_ned_m


def test_the_disturbances_torque_does_not_turn_a_vehicle_parked_on_sih_ground_but_turns_it_aloft():
    """GIVEN sih_quadx_ekf2 disarmed on SIH's ground under case 1 (its angular accelerations:
    0.5 sin t, 0.5 cos t rad/s^2 about roll and pitch) WHEN 5 s pass THEN it stands level (SIH's
    ground takes no moment, so the paper's disturbance torque, meant for a vehicle in flight,
    would spin it: 39 deg within 2.5 s of a landing before; any real contact holds that
    0.0125 N m). AND the same disturbance acts in the air: dropped from 10 m, disarmed, it
    turns by more than 10 deg within 1 s."""
    v = SimVehicle("sih_quadx_ekf2", disturbance="case1")
    for _ in range(500):
        v.step(0.01)
    assert v.state.on_ground and _tilt_deg(v.state.q_wxyz) < 1e-9
    aloft = SimVehicle("sih_quadx_ekf2", disturbance="case1")
    aloft._x[2] = -10.0
    aloft._ground = False
    aloft._cache = None
    for _ in range(100):
        aloft.step(0.01)
    assert not aloft.state.on_ground and _tilt_deg(aloft.state.q_wxyz) > 10.0


def test_sih_estimate_velocity_reads_against_the_lean_on_the_ground():
    # GIVEN sih_quadx_ekf2 (tilt coupling 0.33 m/s per unit sine, time constant 0.1 s) armed on
    # SIH's ground, leaning 30 deg to its right for 1.5 s at half hover thrust
    v = SimVehicle("sih_quadx_ekf2", disturbance="none", seed=2)
    m = v.airframe.estimate
    assert (m.ground_tilt_vel_m_s, m.ground_tilt_vel_tau_s) == (0.33, 0.1)
    v.arm()
    v.set_attitude_target(_roll_q(30.0), 0.5 * v.airframe.hover_thrust)
    for _ in range(150):
        v.step(0.01)
        _ = v.reported
    lean = math.sin(math.radians(_tilt_deg(v.state.q_wxyz)))
    # THEN the coupled velocity error is 0.33 x sin(tilt) to the west (against the lean), none
    # north or down: 1 % allowed (15 time constants have passed; the attitude settled within
    # 0.5 s)
    gt = v.estimator._gt
    assert gt[1] == pytest.approx(-0.33 * lean, rel=0.01), (gt, lean)
    assert abs(gt[0]) < 0.003 and gt[2] == 0.0, gt
    # ... and the x500 and sih_quadx (on legs, the attitude held level by the feet) have none
    for name in ("x500", "sih_quadx", "arducopter_quad"):
        assert load_airframe(name).estimate.ground_tilt_vel_m_s == 0.0, name


def test_px4_locks_the_motors_down_and_disarms_as_its_failure_detector_does():
    # GIVEN PX4's profile: a tip-over within COM_LKDOWN_TKO (3 s) of the take-off detection
    c = Commander(SimVehicle("sih_quadx", disturbance="none"), ready_after_s=0.0)
    c.set_mode("OFFBOARD")
    c.on_attitude_target(7, _roll_q(35.0), (0, 0, 0), 0.5 * 0.4905)
    c.cmd_arm(True)
    texts = []
    while c.t_s < 12.0 and c.armed:
        c.on_attitude_target(7, _roll_q(35.0), (0, 0, 0), 0.5 * 0.4905)
        c.step(0.02)
        texts += [(round(c.t_s, 2), t) for _, t in c.events]
        c.events.clear()
    said = [t for _, t in texts]
    # THEN the failure detector (roll beyond FD_FAIL_R 60 deg for FD_FAIL_R_TTRI 0.3 s) locks
    # the motors down, and PX4 disarms (its land detector: thrust at zero on the ground ->
    # landed after LNDMC_TRIG_TIME, then COM_DISARM_LAND; or COM_KILL_DISARM after the lockdown)
    assert "Critical failure detected: lockdown" in said
    assert not c.armed
    assert said[-1] in ("Disarmed by landing", "Disarmed by lockdown")
    t_lock = next(t for t, x in texts if x == "Critical failure detected: lockdown")
    t_crash = c.vehicle.crash_t_s
    assert t_crash < t_lock < t_crash + 1.5


def test_ardupilot_crash_check_disarms_with_its_message():
    # GIVEN ArduCopter's profile on arducopter_quad, 35 deg asked after the 2.5 s arming window
    v = SimVehicle("arducopter_quad", disturbance="none", autopilot="ardupilot")
    v.arm()
    v.step(2.6)
    v.set_attitude_target(_roll_q(35.0), 0.5 * v.airframe.hover_thrust)
    texts = []
    while v.t_s < 12.0 and v.armed:
        v.step(0.02)
        texts += [t for _, t in v.events]
        v.events.clear()
    # THEN its crash check (lean > 15, angle error > 30 deg, filtered accel < 3 m/s^2 for 2 s)
    # disarms with ArduCopter's text
    assert v.crashed and not v.armed
    crash = [t for t in texts if t.startswith("Crash: Disarming: AngErr=")]
    assert crash and crash[0].endswith("<3.0") and ">30" in crash[0]
    assert v.t_s - v.crash_t_s == pytest.approx(2.0 + 0.5, abs=1.0)  # 2 s check + the wreck settling


# ---------------------------------------------------------------------------------- land detector
def test_px4_landed_state_leaves_on_ground_when_the_thrust_leaves_idle_before_any_motion():
    v = SimVehicle("sih_quadx", disturbance="none")
    v.arm()
    # GIVEN idle thrust (0.08 <= MPC_MANTHR_MIN + 0.01 = 0.09) THEN landed
    v.set_attitude_target([1.0, 0.0, 0.0, 0.0], 0.08)
    v.step(1.0)
    assert v.landed
    # WHEN the offboard thrust leaves idle (0.1) THEN "not landed" within one land-detector
    # period (20 ms at 50 Hz), though the vehicle stands where it stood (0.2 mm: its legs)
    v.set_attitude_target([1.0, 0.0, 0.0, 0.0], 0.1)
    v.step(0.02)
    assert not v.landed
    assert v.state.on_ground and abs(v.state.pos_ned_m[2]) < 2e-3
    assert (6, "Takeoff detected") in v.events


def test_px4_threshold_is_manthr_min_plus_0_01_without_climb_rate_control():
    v = SimVehicle("sih_quadx", disturbance="none")
    det = v.land_detector
    assert det.takeoff_threshold(False) == pytest.approx(0.08 + 0.01, abs=1e-12)
    # with PX4's position controller: MPC_THR_MIN + 0.1 (MPC_THR_HOVER - MPC_THR_MIN)
    assert det.takeoff_threshold(True) == pytest.approx(0.12 + 0.1 * (0.4905 - 0.12), abs=1e-12)


def test_px4_own_takeoff_holds_idle_for_com_spoolup_time_then_not_landed():
    # GIVEN PX4's TAKEOFF (its position controller) right after arming
    c = Commander(SimVehicle("sih_quadx", disturbance="none"), ready_after_s=0.0)
    c.cmd_arm(True)
    c.cmd_takeoff(math.nan)
    t_arm = c.t_s
    # WHEN the first second passes THEN the motors stay at idle (COM_SPOOLUP_TIME 1.0 s) and
    # the land detector says landed; within 0.1 s after it, "not landed"
    while c.t_s - t_arm < 0.98:
        c.step(0.01)
        assert c.vehicle._thrust_out == 0.0 and c.vehicle.landed
    c.step(0.12)
    assert not c.vehicle.landed


def test_ardupilot_land_complete_clears_once_spooled_up_with_positive_thrust():
    v = SimVehicle("arducopter_quad", disturbance="none", autopilot="ardupilot")
    v.arm()
    v.set_attitude_target([1.0, 0.0, 0.0, 0.0], 0.2)
    # GIVEN positive thrust from arming WHEN within the 2 s arming delay and 0.5 s spool-up THEN
    # landed (the throttle is held at zero); within one detector period after, not landed
    v.step(2.48)
    assert v.landed
    v.step(0.06)
    assert not v.landed


def test_px4_landing_detected_after_touchdown_then_disarm_after_com_disarm_land():
    # GIVEN hovering at 2.5 m in PX4's Hold, then NAV_LAND
    c = Commander(SimVehicle("sih_quadx", disturbance="none"), ready_after_s=0.0)
    c.cmd_arm(True)
    c.cmd_takeoff(math.nan)
    c.step(9.0)
    c.cmd_land()
    t_touch = t_landed = None
    while c.armed and c.t_s < 40.0:
        c.step(0.01)
        if t_touch is None and c.vehicle.state.on_ground:
            t_touch = c.t_s
        if t_landed is None and c.vehicle.landed:
            t_landed = c.t_s
    # THEN landed 0.5 s after the feet touched (10 ms: the detector's 50 Hz and the commander's
    # 100 Hz), disarmed COM_DISARM_LAND (2 s) later
    assert t_landed - t_touch == pytest.approx(0.5, abs=0.03)
    assert not c.armed and c.t_s - t_landed == pytest.approx(2.0, abs=0.03)


# ---------------------------------------------------------------------------------- estimate
def _ground_drift(seed: int, seconds: float, name: str = "sih_quadx", estimate=None) -> tuple[float, float]:
    v = SimVehicle(name, disturbance="none", seed=seed, estimate=estimate)
    v.arm()
    v.set_attitude_target([1.0, 0.0, 0.0, 0.0], 0.3 * v.airframe.hover_thrust)
    z0 = float(v.reported.pos_ned_m[2])
    dz = vz = 0.0
    for _ in range(int(round(seconds * 30))):  # LOCAL_POSITION_NED's 30 Hz
        v.step(1 / 30)
        r = v.reported
        dz = max(dz, abs(float(r.pos_ned_m[2]) - z0))
        vz = max(vz, abs(float(r.vel_ned_m_s[2])))
    return dz, vz


def test_sih_estimate_drifts_on_the_ground_as_ekf2_did_in_the_real_takeoffs():
    # GIVEN sih_quadx standing armed on the ground for the real logs' ground phases (1.3-2.9 s;
    # 2.2 s here), 40 seeds
    res = np.array([_ground_drift(seed, 2.2) for seed in range(1, 41)])
    med_dz, med_vz = np.median(res, axis=0)
    # THEN the typical flight reads what EKF2 read in the four real take-offs (largest height
    # change 0.044-0.163 m, largest |climb rate| 0.095-0.177 m/s): the median of 40 seeds inside
    # that range (the spread of 40 draws, not one flight, is what the fit is about)
    assert 0.044 <= med_dz <= 0.163, med_dz
    assert 0.095 <= med_vz <= 0.177, med_vz
    # ... and without the ground drift (the plant before it: in-flight terms only) the same 40
    # flights read less than any of the real take-offs: the fitted term is what reproduces them
    from dataclasses import replace
    quiet = replace(load_airframe("sih_quadx").estimate, ground_vel_drift_std_m_s=(0.0, 0.0, 0.0))
    res_q = np.array([_ground_drift(seed, 2.2, estimate=quiet) for seed in range(1, 41)])
    q_dz, q_vz = np.median(res_q, axis=0)
    assert q_dz < 0.044 and q_vz < 0.095, (q_dz, q_vz)


@pytest.mark.parametrize("name", ["sih_quadx_ekf2", "sih_quadx"])
def test_inertial_estimate_holds_wander_and_bias_on_the_ground_the_white_noise_one_runs_them(name):
    # GIVEN a PX4 SIH estimate without its ground drift (so only the in-flight terms remain:
    # wander 0.25 m, velocity bias 0.03 m/s, white noise and on sih_quadx_ekf2 the inertial
    # error), armed on the ground with the rotors at 0.3 hover for 3 s (longer than any real
    # ground phase, 1.3-2.9 s)
    from dataclasses import replace
    quiet = replace(load_airframe(name).estimate, ground_vel_drift_std_m_s=(0.0, 0.0, 0.0))
    inertial = name == "sih_quadx_ekf2"
    for seed in (1, 2, 3):
        v = SimVehicle(name, disturbance="none", seed=seed, estimate=quiet)
        est = v.estimator
        v.arm()
        v.set_attitude_target([1.0, 0.0, 0.0, 0.0], 0.3 * v.airframe.hover_thrust)
        p0 = v.reported.pos_ned_m.copy()
        w0, b0 = est._wander.copy(), est._bias.copy()
        move = 0.0
        for _ in range(90):
            v.step(1 / 30)
            move = max(move, float(np.linalg.norm(v.reported.pos_ned_m - p0)))
        if inertial:
            # THEN the inertial estimate's wander and bias hold their values to the bit, the
            # inertial error stays at zero, and the estimate stands still but for its white
            # noise (0.4 mm per axis: 1-3 mm largest move over 20 seeds, 5 mm allowed); wander
            # and bias moved it 8-31 cm in 3 s when they ran on the ground (a take-off then left
            # from an estimate up to 0.27 m off)
            assert np.array_equal(est._wander, w0) and np.array_equal(est._bias, b0), seed
            assert not est._inertial.state.any(), seed
            assert move < 0.005, (seed, move)
        else:
            # THEN the white-noise estimate (the family's reference, whose figures the results
            # report) runs them on the ground as in the air
            assert est._inertial is None
            assert not np.array_equal(est._wander, w0) and not np.array_equal(est._bias, b0), seed
            w0, b0 = est._wander.copy(), est._bias.copy()
        # WHEN the same vehicle is placed in the air THEN they run
        v._x[2] = -100.0
        v._ground = False
        v._cache = None
        for _ in range(60):
            v.step(1 / 30)
            _ = v.reported
        assert not np.array_equal(est._wander, w0) and not np.array_equal(est._bias, b0), seed
        if inertial:
            assert est._inertial.state.any(), seed


def test_ground_drift_needs_the_vehicle_armed_and_decays_after_lift_off():
    model = load_airframe("sih_quadx").estimate
    v = SimVehicle("sih_quadx", disturbance="none", seed=3)
    est = v.estimator
    assert isinstance(est, Estimator) and model.ground_vel_drift_std_m_s == (0.105, 0.105, 0.090)
    # GIVEN disarmed on the ground WHEN 3 s pass THEN no ground drift at all
    for _ in range(300):
        v.step(0.01)
        _ = v.reported
    assert np.all(est._gv == 0.0) and np.all(est._gp == 0.0)
    # WHEN armed on the ground THEN it drifts
    v.arm()
    v.set_attitude_target([1.0, 0.0, 0.0, 0.0], 0.2)
    for _ in range(200):
        v.step(0.01)
        _ = v.reported
    gv0 = np.linalg.norm(est._gv)
    assert gv0 > 0.0
    # WHEN off the ground (the same vehicle placed in the air, armed) THEN the drift decays with
    # ground_drift_release_tau_s per axis (horizontal 4.8 s, vertical 0.64 s): after 3 s the
    # vertical velocity error is e^-4.7 = 0.9 % of its start (2 % allowed), the horizontal
    # e^-0.625 = 54 % (45-60 % allowed: the fitted time constant, not the vertical one)
    gz0, gh0 = abs(est._gv[2]), np.abs(est._gv[:2])
    s = v.state
    v._x[2] = -100.0
    v._ground = False
    v._cache = None
    for _ in range(300):
        v.step(0.01)
        _ = v.reported
    assert abs(est._gv[2]) < 0.02 * gz0
    ratio = np.abs(est._gv[:2]) / gh0
    assert np.all((ratio > 0.45) & (ratio < 0.60)), ratio
    del s, gv0


@pytest.mark.parametrize("name", ["x500", "arducopter_quad"])
def test_x500_and_arducopter_estimates_have_no_ground_drift(name):
    # x500 reports the truth (no estimate section); ArduCopter's EKF3 stood still on the ground
    # in its real log (0.05 mm, 0.0005 m/s): neither has a ground drift term
    m = load_airframe(name).estimate
    assert m.ground_vel_drift_std_m_s == (0.0, 0.0, 0.0)


# ---------------------------------------------------------------------------------- on the link
def test_a_crash_goes_out_as_statustext_and_into_the_truth_log(tmp_path):
    """GIVEN the MAVLink server over real UDP on loopback with its truth log, PX4 commander in
    OFFBOARD, armed, streamed 35 deg of roll at half hover thrust
    WHEN the plant runs 4 s of plant time
    THEN the client receives PX4's "Critical failure detected: lockdown" (EMERGENCY), the truth
    log's ``crashed`` column turns 1 from the crash on, and ``events.csv`` holds the crash
    (tilt, tip angle, thrust) and the STATUSTEXTs sent."""
    import csv

    from pymavlink import mavutil

    from sitl_plant.server import MavlinkServer
    from sitl_plant.transport import UdpTransport
    from sitl_plant.truthlog import TruthLog

    client = mavutil.mavlink_connection("udpin:127.0.0.1:24101", source_system=255)
    c = Commander(SimVehicle("sih_quadx", disturbance="none"), ready_after_s=0.0)
    srv = MavlinkServer(c, UdpTransport(("127.0.0.1", 24100), ("127.0.0.1", 24101)),
                        truth_log=TruthLog(tmp_path))
    try:
        c.set_mode("OFFBOARD")
        c.on_attitude_target(7, _roll_q(35.0), (0, 0, 0), 0.5 * 0.4905)
        c.cmd_arm(True)
        texts = []
        for k in range(4000):
            if k % 20 == 0:
                c.on_attitude_target(7, _roll_q(35.0), (0, 0, 0), 0.5 * 0.4905)
                # read as a client does, so the socket's buffer never overflows
                while (m := client.recv_match(blocking=False)) is not None:
                    if m.get_type() == "STATUSTEXT":
                        texts.append((m.severity, m.text))
            srv._tick(1e-3)
    finally:
        srv.truth_log.close()
        srv.transport.close()
        client.close()
    assert (0, "Critical failure detected: lockdown") in texts  # MAV_SEVERITY_EMERGENCY
    rows = list(csv.DictReader(open(tmp_path / "truth.csv")))
    t_crash = c.vehicle.crash_t_s
    assert all(r["crashed"] == ("1" if float(r["t_s"]) >= t_crash + 0.01 else r["crashed"]) for r in rows)
    assert rows[0]["crashed"] == "0" and rows[-1]["crashed"] == "1"
    events = list(csv.DictReader(open(tmp_path / "events.csv")))
    crash = [e for e in events if e["severity"] == "-1"]
    assert len(crash) == 1 and "tipped over on the ground" in crash[0]["text"]
    assert float(crash[0]["t_s"]) == pytest.approx(t_crash, abs=1e-3)
    assert "Critical failure detected: lockdown" in [e["text"] for e in events]
