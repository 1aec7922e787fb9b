"""Bundled airframes and the reporting model: values as cited, validation, what is reported."""

from __future__ import annotations

import math

import numpy as np
import pytest
import yaml

from offboard_fxt.errors import ConfigError, UserError
from sitl_plant.airframe import TRUTH, load_airframe, parse_airframe
from sitl_plant.analysis import hf_noise_std
from sitl_plant.cli import reporting_model
from sitl_plant.commander import Commander
from sitl_plant.vehicle import SimVehicle

SIH = load_airframe("sih_quadx")
EKF2 = load_airframe("sih_quadx_ekf2")


def _sih_in_the_air_at_hover_thrust() -> SimVehicle:
    """sih_quadx 5 m up (NED z = -5 m), level, at rest, each rotor giving 9.81/4 N, armed and
    commanded its hover thrust (IMU noise on, truth estimate)."""
    v = SimVehicle("sih_quadx", estimate=TRUTH)
    s = v.state
    v.state = type(s)(0.0, np.array([0.0, 0.0, -5.0]), np.zeros(3), s.q_wxyz, np.zeros(3),
                      np.full(4, 9.81 / 4), False, np.zeros(3))
    v.arm()
    v.set_attitude_target([1.0, 0.0, 0.0, 0.0], SIH.hover_thrust)
    return v


def _x500_data() -> dict:
    from importlib import resources

    return yaml.safe_load((resources.files("sitl_plant") / "airframes" / "x500.yaml").read_text())


def test_sih_quadx_has_px4_sih_published_parameters():
    # GIVEN the bundled sih_quadx file WHEN loaded THEN PX4 v1.16 SIH's defaults are there:
    # 1 kg, I = diag(0.025, 0.025, 0.030), 4 x 5 N linear, tau 50 ms both ways, KDV 1, KDW 0.025,
    # arms 0.2 m, yaw moment Q_MAX / T_MAX = 0.02 m, and hover 9.81 / 20.
    a = SIH
    assert a.mass_kg == 1.0 and a.g_m_s2 == 9.81
    assert a.inertia_kg_m2 == (0.025, 0.025, 0.030)
    assert a.rotor_max_thrust_n == pytest.approx(5.0, rel=1e-12)
    assert a.thrust_model_factor == 0.0
    assert a.motor_tau_up_s == a.motor_tau_down_s == 0.05
    assert a.drag_lin_n_s_m == (1.0, 1.0, 1.0)
    assert a.drag_ang_n_m_s == (0.025, 0.025, 0.025)
    assert a.yaw_moment_m == pytest.approx(0.1 / 5.0)
    assert {(abs(r.x_m), abs(r.y_m)) for r in a.rotors} == {(0.2, 0.2)}
    assert a.hover_thrust == pytest.approx(9.81 / 20.0)
    imu = a.imu_noise
    assert imu.gyro_std_rad_s == (0.14, 0.07, 0.03)
    assert imu.accel_std_m_s2 == (0.5, 1.7, 1.4)
    assert imu.gyro_std_idle_rad_s == (0.01, 0.01, 0.01)
    assert imu.accel_std_idle_m_s2 == (0.1, 0.1, 0.1)
    assert imu.gyro_cutoff_hz == 40.0


def test_sih_quadx_flies_px4_attitude_defaults_and_its_hover_thrust():
    # GIVEN a vehicle of sih_quadx WHEN built THEN the parameter table holds PX4's MC_* defaults
    # (MC_ROLL_P 6.5 as booted on PX4 v1.16) and MPC_THR_HOVER is the airframe's 0.4905.
    v = SimVehicle("sih_quadx")
    assert v.params["MC_ROLL_P"] == 6.5
    assert v.params["MC_ROLLRATE_P"] == 0.15
    assert v.params["MPC_THR_HOVER"] == pytest.approx(0.4905)


def test_sih_quadx_hovers_at_its_hover_thrust_with_the_imu_noise_on():
    # GIVEN sih_quadx in the air, level, commanded its hover thrust, IMU noise on
    v = _sih_in_the_air_at_hover_thrust()
    # WHEN 3 s pass
    v.step(3.0)
    # THEN the height holds (the gyro noise only shakes the attitude: < 5 cm, < 3 deg) and the
    # rate loop saw a noisy gyro (its measured rate differs from the true one)
    assert v.state.pos_ned_m[2] == pytest.approx(-5.0, abs=0.05)
    tilt = math.degrees(2 * math.asin(min(1.0, math.hypot(v.state.q_wxyz[1], v.state.q_wxyz[2]))))
    assert tilt < 3.0
    assert np.any(v.measured_rate_frd_rad_s != v.state.omega_frd_rad_s)


@pytest.mark.parametrize(
    ("patch", "field", "text"),
    [
        ({"estimate": {"vel_noise_std_m_s": [0.02, -0.1, 0.02]}}, "estimate.vel_noise_std_m_s[1]", ">= 0.0"),
        ({"estimate": {"delay_ms": 20}}, "estimate.delay_ms", "unknown field"),
        ({"estimate": {"delay_s": 0.9}}, "estimate.delay_s", "<= 0.5"),
        ({"estimate": "lots"}, "estimate", "expected a mapping"),
        ({"imu_noise": {"gyro_std_rad_s": [0.1, 0.1]}}, "imu_noise.gyro_std_rad_s", "list of 3"),
        ({"imu_noise": {"sample_hz": 0}}, "imu_noise.sample_hz", "> 0.0"),
        ({"arming": {"delay_s": float("nan")}}, "arming.delay_s", "finite"),
        ({"autopilot_params": {"MC_ROLL_PP": 6.5}}, "autopilot_params.MC_ROLL_PP", "unknown parameter"),
        ({"autopilot_params": {"MC_ROLL_P": "fast"}}, "autopilot_params.MC_ROLL_P", "finite number"),
        ({"rotor_max_thrust_n": 5.0}, "rotor_max_thrust_n", "disagrees with hover_thrust"),
        ({"drag_lin_n_s_m": [1.0, -1.0, 1.0]}, "drag_lin_n_s_m[1]", ">= 0.0"),
        ({"drag_ang_n_m_s": [0.1]}, "drag_ang_n_m_s", "list of 3"),
    ],
)
def test_new_airframe_sections_are_validated_naming_file_field_and_value(patch, field, text):
    # GIVEN the x500 data with one bad field WHEN parsed THEN one ConfigError names the file,
    # the field and says what is wrong
    data = {**_x500_data(), **patch}
    with pytest.raises(ConfigError) as exc:
        parse_airframe(data, "bad.yaml")
    msg = str(exc.value)
    assert "bad.yaml" in msg and field in msg and text in msg, msg


def test_x500_reports_the_truth_unchanged():
    # GIVEN x500 (no reporting model, no IMU noise) WHEN flown a moment THEN what the plant
    # reports is the true state object itself: today's clean plant stays as it was
    v = SimVehicle("x500")
    assert v.estimator is None
    v.arm()
    v.set_attitude_target([1.0, 0.0, 0.0, 0.0], 0.7)
    v.step(0.5)
    assert v.reported is v.state


def _hold_flight(airframe, duration_s=40.0, estimate=None, seed=1, rate_hz=30.0):
    """Take off with the plant's own PX4-like position controller (a smooth flight, as the
    issue's pid reference was) and sample what is reported, and the truth, at ``rate_hz``."""
    c = Commander(SimVehicle(airframe, estimate=estimate, seed=seed), ready_after_s=0.0)
    assert c.cmd_arm(True) == 0
    assert c.cmd_takeoff(math.nan) == 0
    rows = []
    for _ in range(int(duration_s * rate_hz)):
        c.step(1 / rate_hz)
        r, s = c.vehicle.reported, c.vehicle.state
        rows.append([r.t_s, *r.pos_ned_m, *r.vel_ned_m_s, *s.pos_ned_m, *s.vel_ned_m_s])
    return np.array(rows)


def _estimate_error(a: np.ndarray, delay_s: float) -> tuple[np.ndarray, np.ndarray]:
    """Reported minus the truth ``delay_s`` earlier: position and velocity errors (n, 3) NED."""
    t = a[:, 0]
    truth = np.column_stack([np.interp(t - delay_s, t, a[:, 7 + i]) for i in range(6)])
    return a[:, 1:4] - truth[:, :3], a[:, 4:7] - truth[:, 3:]


@pytest.fixture(scope="module")
def sih_hold():
    """One smooth sih_quadx flight of 60 s at 30 Hz, shared by the estimate's tests."""
    return _hold_flight("sih_quadx", duration_s=60.0)


@pytest.fixture(scope="module")
def ekf2_hold():
    """The same flight on sih_quadx_ekf2 (EKF2's fitted estimate error)."""
    return _hold_flight("sih_quadx_ekf2", duration_s=60.0)


def test_sih_quadx_ekf2_is_sih_quadx_but_for_its_estimate_and_ground():
    # GIVEN the two bundled PX4 SIH files THEN the body, motors, IMU and autopilot are the same
    # (one vehicle), the reporting models differ (white noise against EKF2's fitted error) and
    # so does the ground: sih_quadx stands on legs, sih_quadx_ekf2 on SIH's own ground (the same
    # feet listed, unused)
    import dataclasses

    same = {f.name for f in dataclasses.fields(SIH)} - {"name", "source", "estimate", "landing_gear"}
    for name in sorted(same):
        assert getattr(EKF2, name) == getattr(SIH, name), name
    assert (SIH.gear.model, EKF2.gear.model) == ("legs", "sih")
    assert dataclasses.replace(EKF2.gear, model="legs") == SIH.gear
    assert EKF2.name == "sih_quadx_ekf2"
    assert any(EKF2.estimate.inertial_noise_std_m_s2) and not any(SIH.estimate.inertial_noise_std_m_s2)
    # ... and both keep EKF2's measured ground drift and delay
    for f in ("delay_s", "rate_hz", "ground_vel_drift_std_m_s", "ground_vel_drift_tau_s",
              "ground_pos_tau_s", "ground_drift_release_tau_s", "att_noise_std_rad"):
        assert getattr(EKF2.estimate, f) == getattr(SIH.estimate, f), f


def test_reported_velocity_noise_is_the_stated_value_measured_like_px4s(sih_hold):
    # GIVEN sih_quadx in a smooth flight (take-off and hold by the plant's own position loop)
    a = sih_hold
    m = a[:, 0] > 8.0  # after the take-off to 2.5 m
    # WHEN the reported velocity's high-frequency noise is measured as on the PX4 SIH log
    # (residual after a 1 s local order-2 polynomial fit on the 30 Hz samples)
    stated = SIH.estimate.vel_noise_std_m_s
    for axis in (0, 2):  # x and z: the axes measured on PX4 SIH (0.021-0.022 m/s)
        got = hf_noise_std(a[m, 0], a[m, 4 + axis])
        # THEN within 30 % of the stated value (white noise held per 4 ms refresh, sampled at
        # 30 Hz: the fit removes ~5 % of it; the flight's own motion adds little)
        assert got == pytest.approx(stated[axis], rel=0.30), (axis, got)
    # ... and the truth of the same flight is far smoother: the noise is the estimate's
    assert hf_noise_std(a[m, 0], a[m, 12]) < 0.3 * stated[2]


@pytest.mark.parametrize("name", ["sih_quadx", "sih_quadx_ekf2"])
def test_reported_noise_figures_are_what_a_local_fit_measures_on_the_flight(name, sih_hold, ekf2_hold):
    # GIVEN either PX4 SIH estimate in a smooth flight (take-off and hold by the plant's own
    # position loop)
    a, af = (sih_hold, SIH) if name == "sih_quadx" else (ekf2_hold, EKF2)
    m = a[:, 0] > 8.0  # after the take-off to 2.5 m
    # WHEN the estimate's error (reported minus the truth 16 ms before: the 14 ms delay plus half
    # the 4 ms refresh) is measured as on the PX4 SIH logs (residual std after a 1 s local
    # order-2 fit on the 30 Hz samples)
    err_p, err_v = _estimate_error(a, af.estimate.delay_s + 0.5 / af.estimate.rate_hz)
    vel, pos = af.estimate.noise_figures()
    for axis in range(3):
        got_v = hf_noise_std(a[m, 0], err_v[m, axis])
        got_p = hf_noise_std(a[m, 0], err_p[m, axis])
        # THEN it is the figure the model computes, per axis, within 12 % (52 s of samples: the
        # residual std's own scatter is a few %; the computation ignores the 4 ms hold and takes
        # the body axes as NED, which the hover's few degrees of tilt hardly change)
        assert got_v == pytest.approx(vel[axis], rel=0.12), (axis, got_v, vel)
        assert got_p == pytest.approx(pos[axis], rel=0.12), (axis, got_p, pos)
    # ... and the velocity figure is the one a vehicle file states for PX4 SIH (0.021 m/s; on
    # sih_quadx_ekf2 its largest axis, east-west with the nose north, where SIH's accelerometer
    # is noisiest)
    assert af.estimate.velocity_noise_m_s == pytest.approx(0.021, rel=0.15)


# EKF2 against SIH's truth, real PX4 v1.16 SIH (shared real-sitl data, px4-v1.16-sih_takeoff_*:
# 4 flights, 5 s each from 0.8 s after lift-off, 50 Hz; truth 10 ms earlier, the best alignment),
# and the reported velocity against the reported position's rate in the held-out flight
# (px4-v1.16-sih_heldout_auto_fxt, 44 s of tracking and landing, 30 Hz): band std [m/s], [m]
# of Welch spectra in 0.5-1.5 Hz and 1.5-5 Hz, per ENU axis (x east, y north, z up)
REAL_VEL_ERR_BANDS = ((0.0205, 0.0176), (0.0091, 0.0064), (0.0188, 0.0128))
REAL_POS_ERR_BANDS = ((0.0070, 0.0024), (0.0052, 0.0020), (0.0083, 0.0022))
REAL_VEL_MINUS_RATE_BANDS = ((0.0253, 0.0158), (0.0277, 0.0184), (0.0336, 0.0247))
_BANDS_HZ = ((0.5, 1.5), (1.5, 5.0))


def _band_std(x: np.ndarray, fs: float, nperseg: int) -> list[float]:
    from scipy import signal

    f, p = signal.welch(x, fs=fs, nperseg=nperseg, detrend="linear")
    out = []
    for lo, hi in _BANDS_HZ:
        s = (f >= lo) & (f < hi)
        out.append(float(np.sqrt(np.trapezoid(p[s], f[s]))))
    return out


def test_reported_estimate_error_has_px4_sihs_spectrum_at_the_loops_frequencies(ekf2_hold):
    # GIVEN sih_quadx_ekf2 in a smooth flight (30 Hz samples: the bands below 5 Hz are the same as
    # at the real take-off logs' 50 Hz, little of the error lies above 15 Hz to fold into them)
    a = ekf2_hold
    m = a[:, 0] > 8.0
    err_p, err_v = _estimate_error(a, EKF2.estimate.delay_s + 0.5 / EKF2.estimate.rate_hz)
    enu = (1, 0, 2)  # NED columns of ENU x, y, z
    t = a[m, 0]
    for i, j in enumerate(enu):
        got = {
            "velocity error": (_band_std(err_v[m, j], 30.0, 77), REAL_VEL_ERR_BANDS[i]),
            "position error": (_band_std(err_p[m, j], 30.0, 77), REAL_POS_ERR_BANDS[i]),
            "velocity minus position rate": (
                _band_std(a[m, 4 + j] - np.gradient(a[m, 1 + j], t), 30.0, 256),
                REAL_VEL_MINUS_RATE_BANDS[i]),
        }
        # THEN in 0.5-1.5 Hz (the loop's ~1 Hz hold activity) and 1.5-5 Hz each is within a
        # factor 1.7 of PX4 SIH's: the real bands come from 20 s of take-offs (about 20 degrees
        # of freedom per band, +-16 % each) with their transients, the plant's from a 52 s hover;
        # sih_quadx's white-noise model (0.021 m/s, 2-3 mm) is 2-5x below in 0.5-1.5 Hz
        for name, (plant, real) in got.items():
            for lo_hi, p, r in zip(_BANDS_HZ, plant, real, strict=True):
                assert r / 1.7 <= p <= 1.7 * r, (name, "xyz"[i], lo_hi, p, r)
    # ... and the velocity error is largest east-west (body y with the nose north), as on PX4 SIH:
    # the loop's roll works harder than its pitch there
    ex = _band_std(err_v[m, 1], 30.0, 77)[0]
    ey = _band_std(err_v[m, 0], 30.0, 77)[0]
    assert ex > 2.0 * ey, (ex, ey)


def test_reported_position_wanders_and_velocity_disagrees_with_the_positions_rate(sih_hold):
    # GIVEN the same smooth flight
    a = sih_hold
    m = a[:, 0] > 8.0
    t = a[m, 0]
    # WHEN the reported position is compared with the truth (the delay's share removed by
    # smoothing over 1 s) and the reported velocity with the reported position's rate
    err = a[m, 1:4] - a[m, 7:10]
    rate = np.gradient(a[m, 1:4], t, axis=0)
    k = np.ones(30) / 30  # 1 s moving mean: the slow parts only
    slow = np.array([np.convolve(a[m, 4 + i] - rate[:, i], k, mode="valid") for i in range(3)])
    # THEN the position is off by centimetres to decimetres (stationary std 0.25 m stated) and
    # the two estimates disagree slowly (the wander's rate and the 0.03 m/s bias), as PX4's do
    assert 0.02 < float(np.max(np.abs(err))) < 1.5
    assert float(np.max(np.abs(slow))) > 0.01


def test_reported_state_is_the_truth_delayed_by_the_stated_delay():
    # GIVEN sih_quadx's model without noise, 14 ms delay, in a climb (velocity changing)
    model = SIH.estimate.scaled(noise=0.0)
    assert model.delay_s == 0.014
    v = SimVehicle("sih_quadx", estimate=model)
    v.arm()
    v.set_attitude_target([1.0, 0.0, 0.0, 0.0], 0.9)
    hist = {}
    for _ in range(1500):
        v.advance(1)
        hist[round(v.t_s * 1000)] = v.state.vel_ned_m_s.copy()
    # WHEN the reported velocity is read THEN it equals the truth 14 ms before the current
    # refresh (refreshes every 4 ms; the physics step is 1 ms)
    r = v.reported
    t_tick_ms = math.floor(v.t_s * 250 + 1e-6) * 4
    np.testing.assert_allclose(r.vel_ned_m_s, hist[t_tick_ms - 14], atol=1e-12)
    assert not np.allclose(r.vel_ned_m_s, v.state.vel_ned_m_s, atol=1e-3)


def test_estimate_overrides_scale_noise_and_set_delay():
    # GIVEN sih_quadx WHEN --estimate-noise twice its velocity noise figure THEN that is the
    # figure and every noise term doubles; 0 turns the noise off; --estimate-delay-ms sets the
    # delay; x500 + a noise value gets sih's shape with that figure
    base = SIH.estimate
    m = reporting_model(SIH, 2.0 * base.velocity_noise_m_s, None)
    assert m.velocity_noise_m_s == pytest.approx(2.0 * base.velocity_noise_m_s)
    for name in ("vel_noise_std_m_s", "pos_noise_std_m", "pos_wander_std_m", "vel_bias_std_m_s",
                 "att_noise_std_rad", "inertial_noise_std_m_s2"):
        assert getattr(m, name) == pytest.approx(tuple(2.0 * v for v in getattr(base, name))), name
    assert (m.pos_wander_tau_s, m.pos_wander_smooth_s, m.inertial_fusion_hz) == (
        base.pos_wander_tau_s, base.pos_wander_smooth_s, base.inertial_fusion_hz)
    assert m.delay_s == SIH.estimate.delay_s
    assert reporting_model(SIH, 0.0, 0.0).is_truth
    assert reporting_model(SIH, None, 30.0).delay_s == pytest.approx(0.030)
    x5 = load_airframe("x500")
    assert reporting_model(x5, None, None).is_truth
    assert reporting_model(x5, 0.021, None).velocity_noise_m_s == pytest.approx(0.021)
    with pytest.raises(UserError, match="at most 500 ms"):
        reporting_model(SIH, None, 600.0)


def test_arducopter_ignores_thrust_for_the_arming_delay_and_spool_up_then_follows():
    # GIVEN the ArduCopter-like quad commanded full thrust from the moment it is armed
    v = SimVehicle("arducopter_quad")
    am = v.airframe.arming
    assert (am.delay_s, am.spool_up_s) == (2.0, 0.5)  # ArduCopter: arming delay, MOT_SPOOL_TIME
    v.arm()
    v.set_attitude_target([1.0, 0.0, 0.0, 0.0], 1.0)
    # WHEN 2.49 s pass THEN the motors gave no thrust at all and the vehicle has not moved
    for _ in range(2490):
        v.advance(1)
        assert v.state.rotor_thrust_n.sum() == 0.0
    assert v.thrust_ceiling() == 0.0
    # (1e-12 m: the legs' spring balance in floating point; a motor's push would be millimetres)
    np.testing.assert_allclose(v.state.pos_ned_m, [0.0, 0.0, 0.0], atol=1e-12)
    # ... and once the 2.5 s are over the thrust follows the command: within 0.1 s the rotors
    # give more than the weight (10 ms motors) and the vehicle leaves the ground
    v.step(0.02)
    assert v.thrust_ceiling() == 1.0
    v.step(0.1)
    assert v.state.rotor_thrust_n.sum() > v.airframe.mass_kg * v.airframe.g_m_s2
    assert not v.state.on_ground and v.state.pos_ned_m[2] < 0.0


@pytest.mark.parametrize("name", ["x500", "sih_quadx"])
def test_px4_airframes_follow_thrust_at_once_after_arming(name):
    # GIVEN a PX4 airframe (no arming delay in offboard: the PX4 SIH log shows thrust answered
    # within 0.1 s of arming) WHEN armed with thrust 0.9 THEN the rotors push after 10 ms
    v = SimVehicle(name)
    v.arm()
    v.set_attitude_target([1.0, 0.0, 0.0, 0.0], 0.9)
    v.step(0.01)
    assert v.thrust_ceiling() == 1.0
    assert v.state.rotor_thrust_n.sum() > 0.0


def test_sih_gyro_noise_reaches_the_rate_loop_through_px4s_40_hz_filter():
    # GIVEN sih_quadx hovering in the air (rotors giving thrust: the larger SIH noise)
    from scipy.signal import butter, lfilter

    v = _sih_in_the_air_at_hover_thrust()
    v.step(0.5)
    diff = []
    for _ in range(2000):  # 4 s of 2 ms rate-loop ticks
        v.advance(2)
        diff.append(v.measured_rate_frd_rad_s - v.state.omega_frd_rad_s)
    got = np.std(np.array(diff), axis=0)
    # WHEN compared with white noise of SIH's std at 250 Hz (same density at the 500 Hz rate
    # loop: x sqrt(2)) through a 2nd-order 40 Hz Butterworth (IMU_GYRO_CUTOFF)
    b, a = butter(2, 40.0, fs=500.0)
    gain = float(np.sqrt(np.sum(lfilter(b, a, np.r_[1.0, np.zeros(999)]) ** 2)))
    expected = np.array(SIH.imu_noise.gyro_std_rad_s) * math.sqrt(2.0) * gain
    # THEN the rate loop's gyro error has that std per axis (within 15 %: 2000 correlated
    # samples, and the true rate's own filtered-minus-true share is small at hover)
    np.testing.assert_allclose(got, expected, rtol=0.15)
