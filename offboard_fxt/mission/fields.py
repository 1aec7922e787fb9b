"""Mission file fields: every section, field, unit, range and default in one declarative table.

The validator (``validate.py``) checks files against the JSON Schema generated from these tables
(``schema.py``, shipped as ``mission.schema.json``), the dataclasses of a loaded mission
(``model.py``) take their defaults from them, and so do the runtime's safety limits. The
observer section and the controller's own loop fields are the control core's specs
(``control/config.py``), not written again here.
"""

from __future__ import annotations

import dataclasses
import math

from offboard_fxt.control import vehicle as _V
from offboard_fxt.control.config import ObserverParams
from offboard_fxt.control.vehicle import LOOP_FIELDS, vehicle_spec
from offboard_fxt.fieldspec import REQUIRED, FieldSpec, field_specs
from offboard_fxt.trajectory import segments as seg

__all__ = ["CONTROLLER", "FRAME", "GEOFENCE_BOX", "GEOFENCE_CYLINDER", "LOOP", "MAX_YAW_RATE_DEG_S",
           "REQUIRED", "SAFETY", "SEGMENTS", "TOP_LEVEL", "VEHICLE", "FieldSpec", "observer_fields"]


def _seg(cls, name: str):
    """Default of a segment dataclass field: the trajectory's defaults are the file's."""
    return next(f.default for f in dataclasses.fields(cls) if f.name == name)


def _num(name, unit, default=REQUIRED, description="", **kw) -> FieldSpec:
    return FieldSpec(name, "number", unit, default, description=description, **kw)


def _angle(base: str, default, description: str, rate: bool = False, **kw) -> list[FieldSpec]:
    """The ``_deg`` / ``_rad`` pair of an angle (or ``_deg_s`` / ``_rad_s`` of a rate)."""
    sfx = "_s" if rate else ""
    unit = "/s" if rate else ""
    # bounded so every derived number stays finite (100 turns, or 100 turns per second)
    deg = dict(minimum=-36_000.0, maximum=36_000.0)
    rad = dict(minimum=-200 * math.pi, maximum=200 * math.pi)
    return [
        FieldSpec(
            f"{base}_deg{sfx}",
            "number",
            "deg" + unit,
            default,
            group=base,
            description=description,
            **deg,
            **kw,
        ),
        FieldSpec(
            f"{base}_rad{sfx}",
            "number",
            "rad" + unit,
            default,
            group=base,
            description=description,
            **rad,
            **kw,
        ),
    ]


# Bounds that keep every derived number (durations, accelerations) finite: local flights only.
_SPEED = dict(minimum=0.01, maximum=100.0)
_DUR = dict(exclusive_minimum=0.0, maximum=3600.0)
_LEN = dict(exclusive_minimum=0.0, maximum=10_000.0)
COORD_MAX_M = 10_000.0
"""Largest coordinate of a point, a geofence corner or a height about the arming position [m]:
local flights only (an imported plan is refused beyond it, its geofence margin included)."""
_COORD = dict(minimum=-COORD_MAX_M, maximum=COORD_MAX_M)

# the vehicle's ranges are the control core's (control/vehicle.py), named here for the importers
MASS_MIN_KG, MASS_MAX_KG, THRUST_MAX_N = _V.MASS_MIN_KG, _V.MASS_MAX_KG, _V.THRUST_MAX_N
TELEMETRY_TIMEOUT_MAX_S = 3.0
"""Largest telemetry timeout [s]: the runtime ends a flight after 3 s without any message
(``RuntimeConfig.link_lost_s``), so a longer timeout would never act."""

TOP_LEVEL: tuple[FieldSpec, ...] = (
    FieldSpec("name", "string", default=None, description="Short name of the mission."),
    FieldSpec("description", "string", default=None, description="Free text."),
    FieldSpec("vehicle", "mapping", default=None, description="The airframe."),
    FieldSpec("controller", "mapping", default=None, description="Position controller and gains."),
    FieldSpec("observer", "mapping", default=None,
              description="Disturbance observer parameters, or auto: the observer of "
              "offboard_fxt.control.tuning.flight_gains for the vehicle's velocity noise."),
    FieldSpec("loop", "mapping", default=None,
              description="How the position loop meets a real vehicle: thrust lag, delay "
              "compensation, setpoint rate limits, velocity source, take-off gate (default: the "
              "paper's ideal loop)."),
    FieldSpec(
        "frame", "mapping", default=None, description="Coordinate convention and yaw policy."
    ),
    FieldSpec("safety", "mapping", default=None, description="Geofence and limits."),
    FieldSpec("segments", "mapping", default=REQUIRED, description="What to fly, in order."),
)

def _mission_vehicle(name: str, default=None, description: str | None = None) -> FieldSpec:
    """A vehicle field of the control core's vocabulary, with the mission file's default."""
    spec = vehicle_spec(name)
    return dataclasses.replace(spec, default=default if default is not None else spec.default,
                               description=description or spec.description)


# the vehicle's data and the loop are the control core's vocabulary (control/vehicle.py): a
# vehicle file, a mission file and ControlStep.for_vehicle take the same names; a mission adds
# where the data comes from (airframe or file) and its defaults for a vehicle that names neither
VEHICLE: tuple[FieldSpec, ...] = (
    FieldSpec(
        "airframe",
        "string",
        default=None,
        description="A bundled vehicle (x500, sih_quadx, sih_quadx_ekf2, arducopter_quad: "
        "offboard_fxt/examples/vehicles/NAME.yaml) or a plant airframe YAML file (path relative "
        "to the mission file); its mass_kg, g_m_s2, hover_thrust, thrust_max_n, max_tilt_deg, "
        "thrust lag, attitude_tau_s and velocity noise are used unless given here.",
    ),
    FieldSpec(
        "file",
        "string",
        default=None,
        description="A vehicle file (the vehicle.yaml that offboard-fxt identify writes, path "
        "relative to the mission file): its vehicle section's values are used unless given here.",
    ),
    _mission_vehicle("mass_kg", 2.0),
    _mission_vehicle("g_m_s2", 9.8),
    _mission_vehicle("hover_thrust", 0.5, "Normalised thrust that holds hover (0..1)."),
    *(vehicle_spec(n) for n in ("thrust_max_n", "thrust_min_n", "max_tilt_deg")),
    dataclasses.replace(vehicle_spec("thrust_lag_s"), default=None),
    *(vehicle_spec(n) for n in ("attitude_tau_s", "velocity_noise_m_s", "position_noise_m")),
)

LOOP: tuple[FieldSpec, ...] = LOOP_FIELDS

CONTROLLER: tuple[FieldSpec, ...] = (
    FieldSpec("name", "enum", default="fxt", enum=(), description="Position controller."),
    FieldSpec(
        "gains",
        "mapping",
        default=None,
        description="Gains overriding the controller's defaults (control-law.md section 13), or "
        "auto: the FxT flight gains of offboard_fxt.control.tuning.flight_gains for the vehicle "
        "section's thrust_lag_s, attitude_tau_s, velocity_noise_m_s and position_noise_m.",
    ),
)

MAX_YAW_RATE_DEG_S = 60.0
"""Peak yaw rate of yaw blends when the frame section does not set one [deg/s]."""

FRAME: tuple[FieldSpec, ...] = (
    FieldSpec(
        "convention",
        "enum",
        default="enu",
        enum=("enu", "ned"),
        description="Axes of positions in this file: enu (x east, y north, z up) or ned "
        "(x north, y east, z down); both about the arming position.",
    ),
    FieldSpec(
        "yaw",
        "enum",
        default="fixed",
        enum=("fixed", "follow", "keep"),
        description="Default yaw policy of segments.",
    ),
    *_angle(
        "yaw",
        None,
        "Yaw of the fixed policy (enu: from east, counter-clockwise; ned: "
        "heading from north, clockwise); unset = the yaw at arming.",
    ),
    *_angle(
        "max_yaw_rate",
        None,
        f"Peak yaw rate of yaw blends (default {MAX_YAW_RATE_DEG_S:g} deg/s).",
        rate=True,
        exclusive_minimum=0.0,
    ),
)

SAFETY: tuple[FieldSpec, ...] = (
    FieldSpec(
        "geofence",
        "geofence",
        default=None,
        description="Box (min_m, max_m) or cylinder (centre_m, radius_m, min_z_m, max_z_m).",
    ),
    _num(
        "max_tilt_deg",
        "deg",
        35.0,
        "Largest tilt the path may need.",
        exclusive_minimum=0.0,
        exclusive_maximum=90.0,
    ),
    _num("max_speed_m_s", "m/s", 3.0, "Largest speed the path may need.", **_SPEED),
    _num("max_position_error_m", "m", 2.0, "Abort when the tracking error exceeds this.",
         exclusive_minimum=0.0, maximum=100.0),
    _num("telemetry_timeout_s", "s", 0.5, "Abort when telemetry is older than this (at most "
         f"{TELEMETRY_TIMEOUT_MAX_S:g} s: after that long without a message the flight ends as "
         "link lost anyway).", exclusive_minimum=0.0, maximum=TELEMETRY_TIMEOUT_MAX_S),
    FieldSpec(
        "fault_action",
        "enum",
        default="land",
        enum=("hold", "land"),
        description="What the vehicle is told to do on a fault.",
    ),
)

GEOFENCE_BOX: tuple[FieldSpec, ...] = (
    FieldSpec("type", "enum", default=REQUIRED, enum=("box",)),
    FieldSpec("min_m", "vec3", "m", REQUIRED, **_COORD, description="Lower corner [x, y, z]."),
    FieldSpec("max_m", "vec3", "m", REQUIRED, **_COORD, description="Upper corner [x, y, z]."),
)
GEOFENCE_CYLINDER: tuple[FieldSpec, ...] = (
    FieldSpec("type", "enum", default=REQUIRED, enum=("cylinder",)),
    FieldSpec("centre_m", "vec2", "m", (0.0, 0.0), **_COORD, description="Axis position [x, y]."),
    _num("radius_m", "m", REQUIRED, "Radius.", **_LEN),
    _num("min_z_m", "m", REQUIRED, "Lowest height.", **_COORD),
    _num("max_z_m", "m", REQUIRED, "Highest height.", **_COORD),
)

_YAW_SEG = (
    FieldSpec("type", "enum", default=REQUIRED, enum=(), description="Segment kind."),
    FieldSpec(
        "yaw",
        "enum",
        default=None,
        enum=("fixed", "follow", "keep", "csv"),
        description="Yaw policy of this segment (default: frame.yaw).",
    ),
    *_angle("yaw", None, "Yaw for the fixed policy (implies yaw: fixed)."),
)
def _speed_or_duration(speed_m_s: float) -> tuple[FieldSpec, ...]:
    """A peak speed (default ``speed_m_s`` when no duration is given) or a duration."""
    return (
        _num("speed_m_s", "m/s", speed_m_s, f"Peak speed (default {speed_m_s:g} m/s unless "
             "duration_s is given).", group="timing", **_SPEED),
        _num("duration_s", "s", None, "Duration.", group="timing", **_DUR),
    )
_CURVE_COMMON = (
    _num("duration_s", "s", REQUIRED, "Duration, both ramps included.", **_DUR),
    _num("ramp_s", "s", _seg(seg.Helix, "ramp_s"), "Length of each phase-rate ramp (in and out).",
         **_DUR),
    _num("entry_speed_m_s", "m/s", _seg(seg.Helix, "entry_speed_m_s"),
         "Peak speed of the line to the start point.", **_SPEED),
    *_angle("start_angle", 0.0, "Phase at the start."),
    *_angle(
        "angular_rate",
        REQUIRED,
        "Phase rate (positive = counter-clockwise in enu).",
        rate=True,
        nonzero=True,
    ),
)

SEGMENTS: dict[str, tuple[FieldSpec, ...]] = {
    "takeoff": (
        *_YAW_SEG,
        _num(
            "height_m",
            "m",
            REQUIRED,
            "Height above the arming position.",
            exclusive_minimum=0.0,
            maximum=10_000.0,
        ),
        _num("speed_m_s", "m/s", _seg(seg.Takeoff, "speed_m_s"), "Peak climb speed.", **_SPEED),
    ),
    "hold": (*_YAW_SEG, _num("duration_s", "s", REQUIRED, "How long to hold.", **_DUR)),
    "goto": (
        *_YAW_SEG,
        FieldSpec(
            "point_m", "vec3", "m", REQUIRED, **_COORD, description="Target point [x, y, z]."
        ),
        *_speed_or_duration(0.5),
    ),
    "waypoints": (
        *_YAW_SEG,
        FieldSpec(
            "points_m", "points", "m", REQUIRED, **_COORD, description="Points passed through."
        ),
        *_speed_or_duration(1.0),
        FieldSpec(
            "path",
            "enum",
            default=_seg(seg.Waypoints, "path"),
            enum=("smooth", "stop"),
            description="smooth: one spline through the points, kept within max_deviation_m of "
            "the straight lines between them; stop: straight minimum-jerk lines, stopping at "
            "every point (no deviation).",
        ),
        _num(
            "max_deviation_m",
            "m",
            _seg(seg.Waypoints, "max_deviation_m"),
            "Largest distance of a smooth path from the straight lines between its points.",
            minimum=0.05,
            maximum=100.0,
        ),
    ),
    "helix": (
        *_YAW_SEG,
        FieldSpec(
            "centre_m",
            "vec3",
            "m",
            REQUIRED,
            **_COORD,
            description="Axis [x, y] and start height z.",
        ),
        _num("radius_m", "m", REQUIRED, "Radius.", **_LEN),
        _num("climb_rate_m_s", "m/s", _seg(seg.Helix, "climb_rate_m_s"),
             "Vertical speed along the spiral.", minimum=-_SPEED["maximum"],
             maximum=_SPEED["maximum"]),
        *_CURVE_COMMON,
    ),
    "circle": (
        *_YAW_SEG,
        FieldSpec("centre_m", "vec3", "m", REQUIRED, **_COORD, description="Centre [x, y, z]."),
        _num("radius_m", "m", REQUIRED, "Radius.", **_LEN),
        *_CURVE_COMMON,
    ),
    "figure8": (
        *_YAW_SEG,
        FieldSpec(
            "centre_m", "vec3", "m", REQUIRED, **_COORD, description="Centre (crossing point)."
        ),
        FieldSpec(
            "half_width_m",
            "vec2",
            "m",
            REQUIRED,
            **_LEN,
            description="Half-widths [along, across] the long axis.",
        ),
        *_angle("rotation", 0.0, "Direction of the long axis."),
        *_CURVE_COMMON,
    ),
    "csv": (
        *_YAW_SEG,
        FieldSpec(
            "file",
            "string",
            default=REQUIRED,
            description="CSV with header t_s,x_m,y_m,z_m[,yaw_rad|yaw_deg] (path relative "
            "to the mission file).",
        ),
        _num(
            "entry_speed_m_s", "m/s", _seg(seg.CsvPath, "entry_speed_m_s"),
            "Peak speed of the line to the first sample.", **_SPEED
        ),
    ),
    "land": (
        *_YAW_SEG,
        _num("speed_m_s", "m/s", _seg(seg.Land, "speed_m_s"),
             "Descent speed, held through the final height until the ground stops the vehicle.",
             **_SPEED),
        _num("height_m", "m", _seg(seg.Land, "height_m"), "Final height (0 = the arming height).",
             **_COORD),
        _num("ground_search_m", "m", _seg(seg.Land, "ground_search_m"),
             "How far below the final height the descent goes on when the ground has not stopped "
             "the vehicle (the height estimate's error; 0: stop at the final height). Only for "
             "the mission's last segment: a land followed by others stops at its height.",
             minimum=0.0, maximum=5.0),
    ),
}


def observer_fields() -> tuple[FieldSpec, ...]:
    """Observer section fields: the control core's :class:`ObserverParams` specs."""
    return field_specs(ObserverParams)


PLAN_SPEED: FieldSpec = next(s for s in SEGMENTS["waypoints"] if s.name == "speed_m_s")
"""Range of an imported plan's horizontal speed (its ``hoverSpeed``, a ``DO_CHANGE_SPEED``, or
``--speed``): the waypoint segments' own speed range, as the plan becomes those segments."""
