"""A loaded mission's control step: thrust model, controller and step options, built once here
for ``fly``/``demo`` (:func:`offboard_fxt.runtime.plan.plan_from_mission`) and for
:meth:`offboard_fxt.control.step.ControlStep.from_vehicle`, so both fly the same step.
"""

from __future__ import annotations

import math
import os
from collections.abc import Callable
from dataclasses import dataclass

from offboard_fxt.control.base import PositionController
from offboard_fxt.control.step import ControlStep, StepConfig, flight_controller
from offboard_fxt.control.thrust import vehicle_thrust
from offboard_fxt.errors import ConfigError

__all__ = ["StepParts", "step_parts", "vehicle_step"]


@dataclass(frozen=True)
class StepParts:
    """What a mission's control step is made of.

    Attributes
    ----------
    make_controller : callable
        A fresh controller (one per flight).
    thrust : ThrustModel
        The vehicle's thrust model.
    step : StepConfig
        Lift-off gate and transport delay.
    tilt_rad : float
        Total tilt limit [rad].
    """

    make_controller: Callable[[], PositionController]
    thrust: object
    step: StepConfig
    tilt_rad: float

    def make_step(self) -> ControlStep:
        """A fresh :class:`ControlStep`."""
        return ControlStep(self.make_controller(), self.thrust, self.step)


def step_parts(mission, *, hover_thrust: float | None = None) -> StepParts:
    """The control step of a loaded mission.

    Parameters
    ----------
    mission : offboard_fxt.mission.model.Mission
        A validated mission.
    hover_thrust : float, optional
        Override of the vehicle's hover thrust (normalized).

    Returns
    -------
    StepParts
    """
    v = mission.vehicle
    hover = float(hover_thrust if hover_thrust is not None else v.hover_thrust)
    thrust = vehicle_thrust(mass_kg=v.mass_kg, g_m_s2=v.g_m_s2, hover_thrust=hover,
                            thrust_max_n=v.thrust_max_n, thrust_min_n=v.thrust_min_n)
    tilt_rad = math.radians(mission.max_tilt_deg)
    ctrl = mission.controller
    loop_cfg = mission.loop
    loop = loop_cfg.controller_options(v.thrust_lag_s, v.attitude_tau_s)

    def make_controller():
        return flight_controller(ctrl.name, mass_kg=v.mass_kg, g_m_s2=v.g_m_s2, gains=ctrl.gains,
                                 observer=mission.observer, max_tilt_rad=tilt_rad, thrust=thrust,
                                 loop=loop)

    return StepParts(make_controller, thrust,
                     loop_cfg.step_config(thrust_lag_s=v.thrust_lag_s or 0.0,
                                          velocity_noise_m_s=v.velocity_noise_m_s),
                     tilt_rad)


_HOLD = [{"type": "hold", "duration_s": 1.0}]


def vehicle_step(vehicle: str, *, mission: str | None = None,
                 hover_thrust: float | None = None) -> ControlStep:
    """The step ``fly --vehicle VEHICLE [--mission MISSION]`` flies (see
    :meth:`ControlStep.from_vehicle`)."""
    from offboard_fxt.mission.document import YamlLocations, read_yaml_document
    from offboard_fxt.mission.loader import load_mission, mission_from_document
    from offboard_fxt.mission.vehicles import bundled_vehicle, named_vehicle
    from offboard_fxt.safeyaml import read_text

    if mission is not None:
        m = load_mission(mission, vehicle=vehicle)
        return step_parts(m, hover_thrust=hover_thrust).make_step()
    key, value = named_vehicle(vehicle, flag="vehicle")
    path = bundled_vehicle(value) or value
    if key == "file" or bundled_vehicle(value):
        data, locs = read_yaml_document(read_text(path, "vehicle"), path)
    else:  # a plant airframe file: data only, the default controller
        data, locs = {}, YamlLocations(path)
    # a vehicle file's own sections (controller, observer, loop) are the set-up it is flown with
    doc = {k: data[k] for k in ("controller", "observer", "loop") if k in (data or {})}
    doc["vehicle"] = {key: value}
    doc["segments"] = _HOLD
    m = mission_from_document(doc, locs, path, base_dir=os.path.dirname(os.path.abspath(path)))
    try:
        return step_parts(m, hover_thrust=hover_thrust).make_step()
    except ValueError as exc:
        raise ConfigError(path, "", str(exc)) from None
