"""rotorpy as a plant: the recommended loop, built from a rotorpy vehicle's parameters, flies
rotorpy's cmd_ctatt interface in wind and beats rotorpy's own SE(3) controller beside it."""

import importlib.util
import math
import sys

import numpy as np
import pytest

from offboard_fxt.integrations import rotorpy as R
from offboard_fxt.sim.scenario import PAPER_REFERENCE

NEEDS = 'rotorpy is not installed (pip install "offboard-fxt[rotorpy]")'


def test_without_rotorpy_the_error_says_how_to_install_it(monkeypatch):
    monkeypatch.setitem(sys.modules, "rotorpy", None)
    with pytest.raises(ImportError, match=r'pip install "offboard-fxt\[rotorpy\]"'):
        R.require_rotorpy()


def test_the_attitude_time_constant_is_the_63_percent_rise_of_the_ctatt_loop():
    """A critically damped loop (kp = w^2, kd = 2 w) with instant motors rises to 63 % at
    w t = 2.146 (1 - (1 + w t) e^(-w t) = 1 - 1/e); 1 ms motors move it by under 1 ms."""
    w = 20.0
    tau = R.attitude_tau_s({"kp_att": w * w, "kd_att": 2 * w, "tau_m": 1e-4})
    assert tau == pytest.approx(2.1462 / w, abs=2e-4)
    assert R.attitude_tau_s({"kp_att": w * w, "kd_att": 2 * w, "tau_m": 1e-3}) - tau < 1e-3


def test_vehicle_data_reads_thrust_limits_lag_and_attitude_loop_from_the_parameters():
    p = R.vehicle_params("x500")
    d = R.vehicle_data(p)
    assert d["mass_kg"] == 2.0 and d["thrust_lag_s"] == 0.01875
    assert d["thrust_max_n"] == pytest.approx(4 * 8.54858e-6 * 1000.0**2)
    assert d["thrust_min_n"] == pytest.approx(0.2 * 2.0 * 9.81)  # rotors reach 0 rad/s: the default floor
    assert d["attitude_tau_s"] == pytest.approx(R.attitude_tau_s(p))
    with pytest.raises(ValueError, match="^vehicle:"):
        R.vehicle_params("x5000")


needs_rotorpy = pytest.mark.skipif(importlib.util.find_spec("rotorpy") is None, reason=NEEDS)


def _winds(dt):
    from rotorpy.wind.default_winds import ConstantWind

    return {
        "constant (3, 2, 0.5) m/s": lambda: ConstantWind(3.0, 2.0, 0.5),
        "Dryden mean (3, 1, 0) sigma (1, 1, 0.5) m/s": lambda: R.dryden_wind(
            (3.0, 1.0, 0.0), (1.0, 1.0, 0.5), dt_s=dt),
    }


@needs_rotorpy
@pytest.mark.parametrize("vehicle", ["x500", "sih_quadx"])
# the Dryden gusts on both vehicles are the longer cases: run with -m slow (scripts/fly_rotorpy.py
# flies all five wind cases)
@pytest.mark.parametrize("wind", ["constant (3, 2, 0.5) m/s",
                                  pytest.param("Dryden mean (3, 1, 0) sigma (1, 1, 0.5) m/s",
                                               marks=pytest.mark.slow)])
def test_recommended_loop_tracks_the_spiral_in_wind_within_2_mm_and_a_third_of_se3(vehicle, wind):
    """GIVEN rotorpy's vehicle (x500-like, or rotorpy's PX4 SIH 1 kg set) on cmd_ctatt at 100 Hz
    and a wind WHEN FxtController (everything derived from the parameters) and rotorpy's SE(3)
    controller each fly 12 s of the paper's spiral, the same gusts for both THEN neither diverges
    and FxT's RMSE after 5 s is at most 2 mm and at most a third of SE(3)'s (measured: 0.09-0.44 mm
    against 8-21 mm)."""
    dt = 0.01
    p = R.vehicle_params(vehicle)
    rmse = {}
    for name in ("fxt", "se3"):
        np.random.seed(11)  # noqa: NPY002 (rotorpy's Dryden model draws from the global generator)
        ctrl = (R.FxtController(p, t_step=dt, reference=PAPER_REFERENCE) if name == "fxt"
                else R.se3_controller(p))
        rec = R.fly(p, ctrl, PAPER_REFERENCE, wind=_winds(dt)[wind](), duration_s=12.0, t_step=dt)
        assert not rec.diverged, name
        rmse[name] = rec.rmse_after_m(5.0)
    assert rmse["fxt"] <= 2e-3, rmse
    assert rmse["fxt"] <= rmse["se3"] / 3.0, rmse


@needs_rotorpy
def test_fxt_controller_is_a_rotorpy_controller_in_rotorpys_own_simulate():
    """rotorpy's simulate() with its world, IMU, mocap and estimator objects: the controller reads
    only the flat outputs it is handed (extrapolated to when the command acts) and holds the
    spiral within 2 mm after 4 s."""
    from rotorpy.estimators.nullestimator import NullEstimator
    from rotorpy.sensors.external_mocap import MotionCapture
    from rotorpy.sensors.imu import Imu
    from rotorpy.simulate import simulate
    from rotorpy.vehicles.multirotor import Multirotor
    from rotorpy.wind.default_winds import ConstantWind
    from rotorpy.world import World

    dt = 0.01
    p = R.vehicle_params("sih_quadx")
    r0 = PAPER_REFERENCE(0.0)
    s0 = R.hover_state(p, r0.pos_enu_m, r0.vel_enu_m_s, r0.yaw_rad)
    quiet = {k: np.zeros(3) for k in ("pos_noise_density", "vel_noise_density",
                                      "att_noise_density", "rate_noise_density")}
    quiet.update(vel_artifact_max=0, vel_artifact_prob=0, rate_artifact_max=0, rate_artifact_prob=0)
    out = simulate(World.empty([-10, 10, -10, 10, -10, 10]), s0,
                   Multirotor(p, s0, control_abstraction="cmd_ctatt"), R.FxtController(p, t_step=dt),
                   R.ReferenceTrajectory(PAPER_REFERENCE), ConstantWind(3.0, 2.0, 0.0), Imu(),
                   MotionCapture(sampling_rate=100, mocap_params=quiet), NullEstimator(), 7.0, dt,
                   0.25, use_mocap=False, terminate=False)
    t, state, flat = out[0], out[1], out[3]
    e = np.linalg.norm(state["x"] - flat["x"], axis=1)[t >= 4.0]
    assert out[8].name == "TIMEOUT"
    assert math.sqrt(np.mean(e**2)) <= 2e-3


@needs_rotorpy
def test_fxt_controller_flies_in_rotorpys_environment_runner_with_the_hover_motor_speeds():
    """rotorpy's Environment.run (its usual runner, which plots every control key, even with
    plot=False) with the controller: it runs (before: KeyError 'cmd_motor_speeds'), holds the
    hover within 2 mm after 3 s, and reports the equal rotor speeds of its thrust, at hover the
    vehicle's own hover speed sqrt(m g / (4 k_eta)) within 0.1 %."""
    from rotorpy.environments import Environment
    from rotorpy.trajectories.hover_traj import HoverTraj
    from rotorpy.vehicles.multirotor import Multirotor

    p = R.vehicle_params("x500")
    goal = np.array([0.3, 0.0, 1.0])
    s0 = R.hover_state(p, goal, np.zeros(3), 0.0)
    env = Environment(vehicle=Multirotor(p, s0, control_abstraction="cmd_ctatt"),
                      controller=R.FxtController(p, t_step=0.01), trajectory=HoverTraj(x0=goal),
                      sim_rate=100)
    res = env.run(t_final=3.0, plot=False, animate_bool=False, verbose=False)
    assert np.max(np.abs(res["state"]["x"][-1] - goal)) <= 2e-3
    hover = math.sqrt(p["mass"] * 9.81 / (p["num_rotors"] * p["k_eta"]))
    assert res["control"]["cmd_motor_speeds"][-1] == pytest.approx(np.full(4, hover), rel=1e-3)
