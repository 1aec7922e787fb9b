"""A Fleet of plants advances and reports exactly as the SimVehicles it was built from.

GIVEN pairs of identical vehicles (SIH-like family members with IMU noise and an estimate with
noise and delay, under case 1, case 2, wind and no disturbance), one of each pair flown as a
``SimVehicle`` and the other inside a :class:`sitl_plant.batch.Fleet`, WHEN both receive the same
attitude setpoints every 10 ms for 3 s (a setpoint that depends on what each reports, so any
difference would feed back), THEN what they report and their true states are equal to the last
bit: the fleet runs the same kernels on the same records with the same random draws.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from sitl_plant.airframe import SIH_WHITE_NOISE, ReportingModel
from sitl_plant.batch import Fleet
from sitl_plant.family import family_airframe
from sitl_plant.physics import PlantState
from sitl_plant.vehicle import SimVehicle

CASES = [("case1", 0.05, 1.0, 0.021, 0.014), ("case2", 0.1, 0.5, 0.05, 0.04),
         ("wind:3,0,0,1", 0.02, 2.0, 0.0, 0.0), ("none", 0.05, 1.0, 0.021, 0.0)]


def _vehicle(dist: str, lag: float, att: float, noise: float, delay: float, seed: int) -> SimVehicle:
    af = family_airframe(lag_s=lag, att=att)
    est = SIH_WHITE_NOISE.scaled_by(noise / 0.021) if noise > 0 else ReportingModel()
    est = dataclasses.replace(est, delay_s=delay)
    v = SimVehicle(dataclasses.replace(af, estimate=est), disturbance=dist, seed=seed)
    v.state = PlantState(t_s=0.0, pos_ned_m=np.array([0.5, 0.5, -0.5]), vel_ned_m_s=np.zeros(3),
                         q_wxyz=np.array([1.0, 0.0, 0.0, 0.0]), omega_frd_rad_s=np.zeros(3),
                         rotor_thrust_n=np.full(4, af.mass_kg * af.g_m_s2 / 4), on_ground=False,
                         accel_ned_m_s2=np.zeros(3))
    v.arm()
    return v


def _row(s) -> np.ndarray:
    """A reported state as the row ``Fleet.sample`` gives for its vehicle (13,)."""
    return np.concatenate([s.pos_ned_m, s.vel_ned_m_s, s.q_wxyz, s.omega_frd_rad_s])


def test_fleet_reproduces_its_vehicles_bit_for_bit():
    singles = [_vehicle(*c, seed=3 + i) for i, c in enumerate(CASES)]
    fleet = Fleet([_vehicle(*c, seed=3 + i) for i, c in enumerate(CASES)], n_ticks=300, duration_s=3.0)
    n = len(CASES)
    for k in range(300):
        rep = fleet.sample()
        q = np.zeros((n, 4))
        thr = np.zeros(n)
        for i, v in enumerate(singles):
            s = v.reported
            assert np.array_equal(_row(s), rep[i]), (k, CASES[i][0])
            ang = 0.1 * math.sin(0.05 * k + i)
            q[i] = (math.cos(ang / 2), 0.6 * math.sin(ang / 2), 0.8 * math.sin(ang / 2), 0.0)
            thr[i] = v.airframe.hover_thrust * (1.0 + 0.5 * (0.5 + s.pos_ned_m[2]) - 0.3 * s.vel_ned_m_s[2])
            v.set_attitude_target(q[i], thr[i])
            v.step(0.01)
        fleet.set_attitude_targets(q, thr, np.ones(n, dtype=bool))
        fleet.advance(10)
        for i, v in enumerate(singles):
            assert np.array_equal(v._x, fleet.truth[i]), (k, CASES[i][0])
            assert v.state.on_ground == fleet.ground[i]
    assert np.array_equal(fleet.t_s, [v.t_s for v in singles])


def test_fleet_refuses_what_it_does_not_model():
    v = SimVehicle("sih_quadx")  # its estimate wanders and has a velocity bias
    v.arm()
    with pytest.raises(ValueError, match="wander"):
        Fleet([v], n_ticks=10, duration_s=1.0)
    w = _vehicle("none", 0.05, 1.0, 0.0, 0.0, 1)
    w.disarm()
    with pytest.raises(ValueError, match="armed"):
        Fleet([w], n_ticks=10, duration_s=1.0)


def _thrust_on_the_ground_schedule(i: int, t: float, hover: float) -> tuple[np.ndarray, float]:
    """Setpoints of the ground cases at plant time ``t`` [s]: 0 stands armed at idle (the
    estimate drifts), lifts off at 1.5 s and sets down again from 3 s; 1 tips itself over with
    a 70 deg roll setpoint at take-off thrust (crash, then PX4's lockdown and disarm); 2 lifts
    off at once and comes back down hard."""
    level = np.array([1.0, 0.0, 0.0, 0.0])
    if i == 0:
        thr = 0.05 if t < 1.5 else (1.25 * hover if t < 3.0 else 0.6 * hover)
        return level, thr
    if i == 1:
        ang = math.radians(70.0) if t > 0.3 else 0.0
        return np.array([math.cos(ang / 2), math.sin(ang / 2), 0.0, 0.0]), 0.6
    return level, (1.4 * hover if t < 1.0 else 0.3 * hover)


def _ground_vehicle(seed: int, **est_changes) -> SimVehicle:
    """An armed SIH-like family member standing on the ground with its estimate's ground drift
    and without the terms the Fleet does not batch (wander, bias, inertial error);
    ``gear_model`` in ``est_changes`` picks its ground, the rest replace estimate fields."""
    af = family_airframe(lag_s=0.05)
    gear = dataclasses.replace(af.gear, model=est_changes.pop("gear_model", af.gear.model))
    est = dataclasses.replace(af.estimate, pos_wander_std_m=(0.0,) * 3, vel_bias_std_m_s=(0.0,) * 3,
                              inertial_noise_std_m_s2=(0.0,) * 3, **est_changes)
    assert any(est.ground_vel_drift_std_m_s)
    v = SimVehicle(dataclasses.replace(af, estimate=est, landing_gear=gear), seed=seed)
    v.arm()
    return v


def _fly_ground_schedule_both_ways(build, seed0: int, n_ticks: int):
    """Three vehicles of ``build(seed)`` flown through :func:`_thrust_on_the_ground_schedule`
    as SimVehicles and inside a Fleet, asserting after every 10 ms tick that reports, truth,
    contact, the land detector, the crash latch and arming agree to the last bit. Yields
    ``(singles, fleet)`` after each tick."""
    n = 3
    singles = [build(seed0 + i) for i in range(n)]
    fleet = Fleet([build(seed0 + i) for i in range(n)], n_ticks=n_ticks, duration_s=n_ticks * 0.01)
    hover = singles[0].airframe.hover_thrust
    for k in range(n_ticks):
        rep = fleet.sample()
        q = np.zeros((n, 4))
        thr = np.zeros(n)
        for i, v in enumerate(singles):
            assert np.array_equal(_row(v.reported), rep[i]), (k, i)
            q[i], thr[i] = _thrust_on_the_ground_schedule(i, v.t_s, hover)
            v.set_attitude_target(q[i], thr[i])
            v.step(0.01)
        fleet.set_attitude_targets(q, thr, np.ones(n, dtype=bool))
        fleet.advance(10)
        for i, v in enumerate(singles):
            assert np.array_equal(v._x, fleet.truth[i]), (k, i)
            assert v.state.on_ground == fleet.ground[i], (k, i)
            assert v.landed == fleet.landed[i], (k, i)
            assert v.crashed == fleet.crashed[i] and v.armed == fleet.armed[i], (k, i)
        yield singles, fleet


def test_fleet_reproduces_take_off_touchdown_crash_and_ground_drift_bit_for_bit():
    """GIVEN vehicles standing on their feet (SIH's estimate with its ground drift, IMU noise),
    armed, WHEN one idles on the ground then lifts off and sets down, one tips itself over and
    one hops, each as a SimVehicle and inside a Fleet, THEN reports, truth, contact, the land
    detector, the crash latch and the disarm by lockdown agree to the last bit, and each of
    those events did happen (the test would see a path the Fleet does not run)."""
    n = 3
    seen = {"took_off": [False] * n, "landed_again": [False] * n, "drift": False}
    # 8 s: the lockdown disarms 5 s after it starts
    for singles, fleet in _fly_ground_schedule_both_ways(_ground_vehicle, 11, n_ticks=800):  # noqa: B007 (read after)
        seen["drift"] |= bool(singles[0].estimator._gp.any())  # drifting while it stands armed
        for i, v in enumerate(singles):
            seen["took_off"][i] |= not v.landed
            seen["landed_again"][i] |= seen["took_off"][i] and v.landed and v.armed
    assert seen["drift"]
    assert singles[1].crashed and not singles[1].armed  # tipped over, locked down, disarmed
    assert fleet.crash_t_s[1] == singles[1].crash_t_s
    assert all(seen["took_off"]) and seen["landed_again"][0] and seen["landed_again"][2]
    assert not singles[0].crashed and not singles[2].crashed


def test_fleet_reproduces_sih_ground_and_its_tilt_coupled_drift_bit_for_bit():
    """GIVEN vehicles on PX4 SIH's ground (position held, attitude free) with the estimate's
    ground drift and its tilt coupling (sih_quadx_ekf2's 0.33 m/s per unit sine), WHEN one
    idles then lifts off and sets down, one leans 70 deg on the ground at 0.6 thrust (on SIH's
    ground it stands there, nothing tips over) and one hops, each as a SimVehicle and inside a
    Fleet, THEN reports, truth, contact and the land detector agree to the last bit, the lean
    did drive the coupled error and nobody crashed."""

    def build(seed):
        return _ground_vehicle(seed, gear_model="sih", ground_tilt_vel_m_s=0.33)

    coupled = 0.0
    for singles, _ in _fly_ground_schedule_both_ways(build, 21, n_ticks=500):
        coupled = max(coupled, float(np.abs(singles[1].estimator._gt).max()))
    # leaning 70 deg (sine 0.94) the coupled error reached most of 0.33 * 0.94 = 0.31 m/s
    assert coupled > 0.25, coupled
    assert not any(v.crashed for v in singles)
