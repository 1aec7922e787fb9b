"""Mission file -> FlightPlan: controller, trajectory, thrust model and safety limits.

The one place where the mission's sections become the runtime's objects, so the log header can
echo exactly what was flown.
"""

from __future__ import annotations

import dataclasses
import math

from offboard_fxt.control.factory import make_position_controller
from offboard_fxt.link.thrust import ThrustModel
from offboard_fxt.runtime.config import RuntimeConfig, SafetyLimits
from offboard_fxt.runtime.flight import FlightPlan
from offboard_fxt.types import Reference, VehicleState

PX4_THR_MIN = 0.12
"""Lowest normalized thrust sent in flight (PX4 ``MPC_THR_MIN`` default)."""


def _plain(obj):
    if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        return {f.name: _plain(getattr(obj, f.name)) for f in dataclasses.fields(obj)}
    if isinstance(obj, tuple | list):
        return [_plain(v) for v in obj]
    if isinstance(obj, float) and not math.isfinite(obj):
        return str(obj)
    return obj


def _warm_up(controller) -> None:
    """Run a few updates so any just-in-time compilation happens before the link is open.

    The first numba-compiled update takes about a second; inside the loop that would stall the
    setpoint stream and trip the telemetry-age limit.
    """
    state = VehicleState(t_s=0.0, pos_enu_m=(0.0, 0.0, 1.0), vel_enu_m_s=(0.0, 0.0, 0.0))
    ref = Reference(t_s=0.0, pos_enu_m=(0.1, -0.1, 1.2))
    controller.reset(state, ref)
    for k in range(1, 4):
        controller.update(0.01 * k, state, ref)


def plan_from_mission(mission, runtime: RuntimeConfig | None = None, *, hover_thrust: float | None = None) -> FlightPlan:
    """Build the FlightPlan of a loaded mission.

    Parameters
    ----------
    mission : offboard_fxt.mission.schema.Mission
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
                         thr_min=PX4_THR_MIN, thr_max=thr_max)
    tilt_rad = math.radians(mission.max_tilt_deg)
    s = mission.safety
    safety = SafetyLimits(
        telemetry_timeout_s=s.telemetry_timeout_s,
        max_tilt_rad=tilt_rad,
        max_pos_error_m=s.max_position_error_m,
        geofence=s.geofence,
        fault_action=s.fault_action,
    )
    # the controller clips to exactly what the link can send, so the observer's idea of the
    # applied thrust is the thrust that was really applied (no windup against the link's clamp)
    limits = {"max_tilt_rad": tilt_rad, "thrust_min_n": thrust.to_newton(thrust.thr_min),
              "thrust_max_n": thrust.to_newton(thr_max)}
    ctrl = mission.controller
    loop_cfg = getattr(mission, "loop", None)
    loop = None
    if loop_cfg is not None and not loop_cfg.ideal:
        loop = dataclasses.replace(
            loop_cfg.options, thrust_lag_s=v.thrust_lag_s if loop_cfg.thrust_lag else 0.0)

    def make_controller():
        return make_position_controller(
            ctrl.name, mass_kg=v.mass_kg, g_m_s2=v.g_m_s2, gains=ctrl.gains,
            observer=mission.observer, limits=limits, loop=loop,
        )

    _warm_up(make_controller())  # fail (and compile) now, at load, rather than at arming
    config = {
        "mission_file": mission.source_path,
        "vehicle": _plain(v),
        "controller": {"name": ctrl.name, "gains": _plain(ctrl.gains)},
        "observer": _plain(mission.observer),
        "loop": _plain(loop_cfg) if loop_cfg is not None else None,
        "frame": _plain(mission.frame),
        "controller_limits": limits,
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
    )
