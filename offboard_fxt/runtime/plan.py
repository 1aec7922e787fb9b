"""Mission file -> FlightPlan: controller, trajectory, thrust model and safety limits.

The one place where the mission's sections become the runtime's objects, so the log header can
echo exactly what was flown.
"""

from __future__ import annotations

import dataclasses
import math

from offboard_fxt.control.config import THR_MIN_NORM
from offboard_fxt.control.step import (
    ControlStep,
    LiftOffGate,
    StartupBlend,
    StepConfig,
    flight_controller,
    flight_limits,
)
from offboard_fxt.link.thrust import ThrustModel
from offboard_fxt.runtime.config import RuntimeConfig, SafetyLimits
from offboard_fxt.runtime.flight import FlightPlan


def _plain(obj):
    if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        return {f.name: _plain(getattr(obj, f.name)) for f in dataclasses.fields(obj)}
    if isinstance(obj, tuple | list):
        return [_plain(v) for v in obj]
    if isinstance(obj, float) and not math.isfinite(obj):
        return str(obj)
    return obj


def step_config(mission) -> StepConfig:
    """The control step's options for ``mission`` (lift-off gate, transport delay): the one
    place mission data becomes :class:`StepConfig`.

    From the mission's ``loop`` section: ``takeoff_gate`` -> a :class:`LiftOffGate` with the
    ground thrust ramp and the vehicle's motor lag for the lift-off decision, and the start-up
    blend (:class:`StartupBlend`); ``setpoint_delay_s`` -> the transport delay for the prediction. The
    prediction, thrust lag and rate limits of the loop section are the controller's
    (:class:`~offboard_fxt.control.config.LoopOptions`, the one implementation of each).
    Without a loop section: today's step.
    """
    loop_cfg = getattr(mission, "loop", None)
    if loop_cfg is None:
        return StepConfig()
    gate = None
    if loop_cfg.takeoff_gate:
        lag = mission.vehicle.thrust_lag_s if mission.vehicle.thrust_lag_s is not None else 0.0
        gate = LiftOffGate(thrust_ramp_s=loop_cfg.takeoff_ramp_s, thrust_lag_s=float(lag))
    # the first seconds: on the ground the gate's ramp, then the reference starts at the state
    # the vehicle lifts off in (or, started in the air, the one it is found in)
    return StepConfig(liftoff=gate, transport_delay_s=loop_cfg.setpoint_delay_s,
                      startup=StartupBlend() if loop_cfg.takeoff_gate else None)


def plan_from_mission(mission, runtime: RuntimeConfig | None = None, *, hover_thrust: float | None = None) -> FlightPlan:
    """Build the FlightPlan of a loaded mission.

    Parameters
    ----------
    mission : offboard_fxt.mission.model.Mission
        A validated mission.
    runtime : RuntimeConfig, optional
        Rates and timeouts (defaults when None).
    hover_thrust : float, optional
        Override of the airframe's hover thrust (normalized).

    Returns
    -------
    FlightPlan
    """
    runtime = runtime or RuntimeConfig()
    v = mission.vehicle
    hover = float(hover_thrust if hover_thrust is not None else v.hover_thrust)
    weight_n = v.mass_kg * v.g_m_s2
    # the airframe's thrust ceiling in normalized units (linear model), never above 1
    thr_max = min(1.0, v.thrust_max_n / weight_n * hover) if v.thrust_max_n else 1.0
    thrust = ThrustModel(mass_kg=v.mass_kg, g_m_s2=v.g_m_s2, hover_thrust=hover,
                         thr_min=THR_MIN_NORM, thr_max=thr_max)
    tilt_rad = math.radians(mission.max_tilt_deg)
    s = mission.safety
    safety = SafetyLimits(
        telemetry_timeout_s=s.telemetry_timeout_s,
        max_tilt_rad=tilt_rad,
        max_pos_error_m=s.max_position_error_m,
        geofence=s.geofence,
        fault_action=s.fault_action,
    )
    # the controller's guards are the flight's limits: total tilt (vertical thrust kept) and
    # exactly the thrust range the link can send, so the observer's idea of the applied thrust
    # is what was applied (no windup against the link's clamp)
    limits = flight_limits(tilt_rad, thrust)
    ctrl = mission.controller
    loop_cfg = getattr(mission, "loop", None)
    loop = None
    if loop_cfg is not None and not loop_cfg.ideal:
        from offboard_fxt.control.tuning import DEFAULT_ATTITUDE_TAU_S

        att = v.attitude_tau_s if v.attitude_tau_s is not None else DEFAULT_ATTITUDE_TAU_S
        loop = dataclasses.replace(
            loop_cfg.options, thrust_lag_s=v.thrust_lag_s if loop_cfg.thrust_lag else 0.0,
            attitude_tau_s=att if (loop_cfg.options.predict or loop_cfg.options.feedforward_lead)
            else 0.0)

    def make_controller():
        return flight_controller(ctrl.name, mass_kg=v.mass_kg, g_m_s2=v.g_m_s2, gains=ctrl.gains,
                                 observer=mission.observer, max_tilt_rad=tilt_rad, thrust=thrust,
                                 loop=loop)
    # fail (and compile the kernels) now, at load, rather than at arming
    stepcfg = step_config(mission)
    ControlStep(make_controller(), thrust, stepcfg)
    config = {
        "mission_file": mission.source_path,
        "vehicle": _plain(v),
        "controller": {"name": ctrl.name, "gains": _plain(ctrl.gains),
                       "derived": _plain(ctrl.derived) if ctrl.derived is not None else None},
        "observer": _plain(mission.observer),
        "loop": _plain(loop_cfg) if loop_cfg is not None else None,
        "frame": _plain(mission.frame),
        "controller_limits": limits,
        "control_step": _plain(stepcfg),
        "segments": [type(sg).__name__ for sg in mission.segments],
    }
    return FlightPlan(
        name=mission.name or "mission",
        make_controller=make_controller,
        make_trajectory=mission.trajectory,
        thrust=thrust,
        safety=safety,
        runtime=runtime,
        config=config,
        step=stepcfg,
    )
