"""One study flight on the bundled plant, one object at a time: the reference path.

The vehicle (:class:`~offboard_fxt.study.grid.StudyVehicle`) is a ``sitl_plant`` family member
(PX4 SIH's quadx with the study's motor lag, attitude bandwidth and thrust-to-weight) reporting
through SIH's estimate model with the study's velocity noise and delay, flown by
``SimVehicle`` (1 kHz physics, PX4-like attitude and rate loops, mixer). The controller is a
:class:`~offboard_fxt.control.step.ControlStep` built for the vehicle with the study's tuning
rule (:mod:`offboard_fxt.study.tuning`).

The flight is the paper's scenario (control-law.md section 13) on a real vehicle: the vehicle
hovers at the paper's initial position (0.5, 0.5, 0.5) m, level, yaw 0, its rotors at hover
thrust, and tracks the spiral from ``t = 0`` (initial error (-0.5, 0.5, -0.5) m and 0.3 rad of
yaw). Every tick: the reported state -> ``ControlStep.update`` -> the setpoint reaches the
plant's attitude loop at once -> the plant advances one control period. The tracking error is
the true position's (the plant's truth) against the reference.
"""

from __future__ import annotations

import dataclasses
import functools
import math

import numpy as np

from offboard_fxt import frames
from offboard_fxt.control.step import ControlStep
from offboard_fxt.sim.scenario import PAPER_INITIAL_POS_ENU_M, PAPER_REFERENCE
from offboard_fxt.study.grid import Flight, StudyVehicle
from offboard_fxt.study.tuning import MAX_TILT_DEG, study_tuning
from offboard_fxt.types import VehicleState

LOG_KEYS = ("t_s", "err_enu_m", "thrust_norm", "thrust_n", "axis_enu", "tilt_rad", "saturated",
            "ground", "q_sp_wxyz")
"""Per-tick arrays a study flight records (:func:`offboard_fxt.study.metrics.flight_metrics`)."""


@functools.lru_cache(maxsize=256)
def study_airframe(vehicle: StudyVehicle):
    """The plant's airframe of a study vehicle.

    A ``family:`` member of sih_quadx (mass 1 kg) with the vehicle's motor lag, attitude
    bandwidth factor and thrust-to-weight; its estimate is SIH's white noise
    (:data:`sitl_plant.airframe.SIH_WHITE_NOISE`) scaled to the vehicle's velocity noise (the
    position and attitude noise and the ground drift in SIH's ratio) with the vehicle's delay.
    EKF2's slow position wander and velocity bias are left out: they move the estimate, not the
    tracking, and no position loop can see them, so with them in the true tracking error would
    be mostly theirs.
    """
    from sitl_plant.airframe import SIH_WHITE_NOISE, ReportingModel
    from sitl_plant.family import family_airframe

    af = family_airframe(lag_s=vehicle.lag_s, thrust_to_weight=vehicle.tw, mass_kg=1.0, att=vehicle.att)
    white = SIH_WHITE_NOISE.vel_noise_std_m_s[0]
    est = SIH_WHITE_NOISE.scaled_by(vehicle.noise_m_s / white) if vehicle.noise_m_s > 0 else ReportingModel()
    est = dataclasses.replace(est, delay_s=vehicle.delay_s)
    return dataclasses.replace(af, estimate=est)


def study_step(flight: Flight, airframe) -> ControlStep:
    """The flight's control step, built for the airframe with the study's tuning rule."""
    tn = study_tuning(flight.controller, flight.vehicle)
    return ControlStep.for_vehicle(
        tn.registry, mass_kg=airframe.mass_kg, hover_thrust=airframe.hover_thrust,
        max_tilt_deg=MAX_TILT_DEG, g_m_s2=airframe.g_m_s2,
        thrust_max_n=airframe.n_rotors * airframe.rotor_max_thrust_n,
        gains=tn.gains, observer=tn.observer, loop=tn.loop)


def study_plant(flight: Flight):
    """The flight's plant: a ``SimVehicle`` of :func:`study_airframe` with the flight's
    disturbance and seed (its disturbance realised for the flight's length only, which is the
    same input over the flight: case 1 is a function of time and case 2's and the wind's random
    parts are causal filters of draws made in time order), in hover at the paper's initial
    position (:func:`hover_start`)."""
    from sitl_plant.vehicle import Environment, SimVehicle

    af = study_airframe(flight.vehicle)
    veh = SimVehicle(af, seed=flight.seed)
    veh.env = Environment(flight.vehicle.disturbance_text, flight.seed, duration_s=flight.duration_s + 2.0)
    hover_start(veh, PAPER_INITIAL_POS_ENU_M)
    return veh


def hover_start(vehicle, pos_enu_m) -> None:
    """Put a ``SimVehicle`` in hover at ``pos_enu_m`` [m]: level, yaw 0 (ENU, facing east), at
    rest, each rotor at its share of the weight, armed."""
    from sitl_plant.physics import PlantState

    af = vehicle.airframe
    yaw_ned = frames.yaw_enu_to_ned(0.0)
    st = PlantState(
        t_s=0.0, pos_ned_m=frames.enu_to_ned(np.asarray(pos_enu_m, dtype=float)),
        vel_ned_m_s=np.zeros(3), q_wxyz=np.array([math.cos(yaw_ned / 2), 0.0, 0.0, math.sin(yaw_ned / 2)]),
        omega_frd_rad_s=np.zeros(3),
        rotor_thrust_n=np.full(af.n_rotors, af.mass_kg * af.g_m_s2 / af.n_rotors),
        on_ground=False, accel_ned_m_s2=np.zeros(3))
    vehicle.state = st
    vehicle.arm()


def fly_single(flight: Flight) -> dict:
    """Fly one study flight on ``SimVehicle`` through ``ControlStep``.

    Parameters
    ----------
    flight : Flight

    Returns
    -------
    dict
        Per-tick arrays (:data:`LOG_KEYS`): ``t_s`` (N,) [s], ``err_enu_m`` (N, 3) [m],
        ``thrust_norm`` (N,), ``thrust_n`` (N,) [N], ``axis_enu`` (N, 3), ``tilt_rad`` (N,)
        [rad], ``saturated`` (N,), ``ground`` (N,), ``q_sp_wxyz`` (N, 4) the attitude sent (NED/FRD);
        and ``mass_kg``, ``g_m_s2``, ``hover_thrust``.
    """
    veh = study_plant(flight)
    af = veh.airframe
    step = study_step(flight, af)
    dt = 1.0 / flight.rate_hz
    n = int(round(flight.duration_s * flight.rate_hz))
    log = {k: [] for k in LOG_KEYS}
    for _ in range(n):
        s = veh.reported
        state = VehicleState(
            t_s=s.t_s, pos_enu_m=frames.ned_to_enu(s.pos_ned_m), vel_enu_m_s=frames.ned_to_enu(s.vel_ned_m_s),
            q_wxyz=frames.q_ned_frd_to_enu_flu(s.q_wxyz), omega_flu_rad_s=frames.frd_to_flu(s.omega_frd_rad_s))
        ref = PAPER_REFERENCE(s.t_s)
        out = step.update(state, ref)
        q_ned = frames.q_enu_flu_to_ned_frd(out.q_wxyz)
        if out.valid:
            veh.set_attitude_target(q_ned, out.thrust_norm)
        truth = veh.state
        log["t_s"].append(s.t_s)
        log["err_enu_m"].append(frames.ned_to_enu(truth.pos_ned_m) - ref.pos_enu_m)
        log["thrust_norm"].append(out.thrust_norm)
        log["thrust_n"].append(out.thrust_n)
        log["axis_enu"].append(out.thrust_axis_enu())
        log["tilt_rad"].append(out.tilt_rad())
        log["saturated"].append(out.saturated)
        log["ground"].append(truth.on_ground)
        log["q_sp_wxyz"].append(q_ned)
        veh.step(dt)
    res = {k: np.asarray(v, dtype=bool if k in ("saturated", "ground") else float) for k, v in log.items()}
    res.update(mass_kg=af.mass_kg, g_m_s2=af.g_m_s2, hover_thrust=af.hover_thrust)
    return res
