"""Mission file -> FlightPlan: controller, trajectory, thrust model and safety limits.

The one place where the mission's sections become the runtime's objects, so the log header can
echo exactly what was flown.
"""

from __future__ import annotations

import dataclasses
import math

from offboard_fxt.control.step import StepConfig, flight_limits
from offboard_fxt.mission.build import step_parts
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
    """The control step's options for ``mission`` (lift-off gate with the vehicle's motor lag,
    start-up blend, transport delay): :meth:`~offboard_fxt.control.vehicle.LoopConfig.step_config`
    of its loop section."""
    loop_cfg = getattr(mission, "loop", None)
    if loop_cfg is None:
        return StepConfig()
    return loop_cfg.step_config(thrust_lag_s=mission.vehicle.thrust_lag_s or 0.0,
                                velocity_noise_m_s=mission.vehicle.velocity_noise_m_s)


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
    parts = step_parts(mission, hover_thrust=hover_thrust)
    thrust, tilt_rad = parts.thrust, parts.tilt_rad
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
    make_controller = parts.make_controller
    # fail (and compile the kernels) now, at load, rather than at arming
    stepcfg = parts.step
    parts.make_step()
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
