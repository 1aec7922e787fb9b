"""The identification mission: take off, hover, hold still through the excitation, land.

Generated as mission YAML text (the shipped mission format, validated by the same loader), so the
flight is checked, logged and supervised like any mission.
"""

from __future__ import annotations

import math

import numpy as np
import yaml

from offboard_fxt.fieldspec import FieldSpec
from offboard_fxt.identify.excite import ExcitationConfig
from offboard_fxt.trajectory.pieces import DescentPiece
from offboard_fxt.trajectory.segments import Land

SETTLE_S = 4.0
"""Hover before the excitation starts [s] (the conservative controller's integrator settles)."""
TAKEOFF_SPEED_M_S = 0.5
LAND_SPEED_M_S = 0.5
MAX_FLIGHT_S = 60.0
"""Longest identification flight in our controller's hands [s]."""

HEIGHT = FieldSpec("height_m", "number", "m", 1.5, minimum=0.5, maximum=5.0,
                   description="Hover height of the identification flight above the arming point "
                   "(out of ground effect, low enough to land from at once).")
"""Range of the identification hover height [m] (``identify --height``)."""

CONSERVATIVE_CONTROLLER = "pid"
"""PX4's cascaded position controller (``control/baselines/pid.py``) with its stock gains: no
observer to wind up on an unknown vehicle, an integrator that finds the hover thrust."""


def mission_duration_s(height_m: float, excitation: ExcitationConfig) -> float:
    """Longest time under our controller [s]: take-off, settle, excitation, 1 s hold, and the
    landing's descent to the end of its ground search (the touchdown ends it sooner)."""
    climb = _ramp_time(height_m, TAKEOFF_SPEED_M_S)
    descent = DescentPiece(np.array([0.0, 0.0, height_m]), -Land().ground_search_m, LAND_SPEED_M_S)
    return climb + SETTLE_S + excitation.duration_s + 1.0 + descent.duration_s


def _ramp_time(dist_m: float, peak_speed_m_s: float) -> float:
    # minimum-jerk segments reach their peak speed at mid-way: duration = 1.875 d / v_peak
    return 1.875 * dist_m / peak_speed_m_s


def identification_mission(vehicle: dict, *, height_m: float = 1.5,
                           excitation: ExcitationConfig | None = None,
                           controller: str = CONSERVATIVE_CONTROLLER, gains: dict | None = None) -> str:
    """Mission YAML of an identification flight.

    Parameters
    ----------
    vehicle : dict
        The mission ``vehicle:`` section to fly with (an airframe name, or mass and a hover guess).
    height_m : float
        Hover height above the arming point [m] (0.5-5).
    excitation : ExcitationConfig, optional
        Its duration sets the hold segment's.
    controller : str
        Position controller of the flight.
    gains : dict, optional
        Its gains (None = the controller's defaults).

    Returns
    -------
    str
        YAML text.

    Raises
    ------
    ValueError
        Height out of range, or a flight longer than :data:`MAX_FLIGHT_S`.
    """
    if not (math.isfinite(height_m) and HEIGHT.in_range(height_m)):
        raise ValueError(f"height must be {HEIGHT.range_text()}, got {height_m!r}")
    excitation = excitation or ExcitationConfig()
    total = mission_duration_s(height_m, excitation)
    if total > MAX_FLIGHT_S:
        raise ValueError(f"identification flight would take {total:.1f} s, more than {MAX_FLIGHT_S:g} s: "
                         "shorten the excitation windows")
    ctrl: dict = {"name": controller}
    if gains:
        ctrl["gains"] = dict(gains)
    doc = {
        "name": "identify",
        "description": "Identification: take off, hover, small thrust and attitude steps, land.",
        "vehicle": dict(vehicle),
        "controller": ctrl,
        "frame": {"convention": "enu", "yaw": "fixed"},
        "safety": {
            "geofence": {"type": "cylinder", "centre_m": [0.0, 0.0], "radius_m": 3.0,
                         "min_z_m": -0.5, "max_z_m": height_m + 2.0},
            "max_tilt_deg": 25.0,
            "max_speed_m_s": 2.0,
            "max_position_error_m": 1.0,
            "telemetry_timeout_s": 0.5,
            "fault_action": "land",
        },
        "segments": [
            {"type": "takeoff", "height_m": float(height_m), "speed_m_s": TAKEOFF_SPEED_M_S},
            {"type": "hold", "duration_s": round(SETTLE_S + excitation.duration_s + 1.0, 3)},
            {"type": "land", "speed_m_s": LAND_SPEED_M_S},
        ],
    }
    return yaml.safe_dump(doc, sort_keys=False)
