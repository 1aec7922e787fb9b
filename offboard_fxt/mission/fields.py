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

from offboard_fxt.control.config import VELOCITY_SOURCES, LoopOptions, ObserverParams
from offboard_fxt.fieldspec import REQUIRED, FieldSpec, field_spec, field_specs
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


_POS = dict(exclusive_minimum=0.0)
# Bounds that keep every derived number (durations, accelerations) finite: local flights only.
_SPEED = dict(minimum=0.01, maximum=100.0)
_DUR = dict(exclusive_minimum=0.0, maximum=3600.0)
_LEN = dict(exclusive_minimum=0.0, maximum=10_000.0)
_COORD = dict(minimum=-10_000.0, maximum=10_000.0)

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

VEHICLE: tuple[FieldSpec, ...] = (
    FieldSpec(
        "airframe",
        "string",
        default=None,
        description="A bundled vehicle (x500, sih_quadx, arducopter_quad: "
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
    _num("mass_kg", "kg", 2.0, "Take-off mass.", **_POS),
    _num("g_m_s2", "m/s^2", 9.8, "Gravity.", **_POS),
    _num(
        "hover_thrust",
        "",
        0.5,
        "Normalised thrust that holds hover (0..1).",
        exclusive_minimum=0.0,
        maximum=1.0,
    ),
    _num(
        "thrust_max_n",
        "N",
        None,
        "Largest total thrust; default mass_kg * g_m_s2 / hover_thrust (linear thrust model).",
        **_POS,
    ),
    _num(
        "max_tilt_deg",
        "deg",
        35.0,
        "Largest tilt the airframe may fly.",
        exclusive_minimum=0.0,
        exclusive_maximum=90.0,
    ),
    _num(
        "thrust_lag_s",
        "s",
        None,
        "First-order time constant of the thrust behind the command (the motors); default: "
        "the airframe file's motor_tau_up_s/motor_tau_down_s mean, else 0.",
        minimum=0.0,
        maximum=1.0,
    ),
    _num(
        "attitude_tau_s",
        "s",
        None,
        "Time constant of the autopilot's attitude loop (tilt response to a tilt setpoint); "
        "used by the gain rule and the local-gain check (PX4 default loop: about 0.1 s).",
        exclusive_minimum=0.0,
        maximum=2.0,
    ),
    _num(
        "velocity_noise_m_s",
        "m/s",
        None,
        "Noise of the autopilot's velocity estimate: residual std after a 1 s local fit (as "
        "offboard-fxt identify measures it); sizes the observer, the outer pole and the "
        "velocity path of the gain rule (PX4 SIH: 0.023 m/s).",
        minimum=0.0,
        maximum=10.0,
    ),
    _num(
        "position_noise_m",
        "m",
        None,
        "Noise of the autopilot's position estimate, measured the same way; chooses the velocity "
        "path of the gain rule (velocity: auto) (PX4 SIH: 0.003 m).",
        minimum=0.0,
        maximum=10.0,
    ),
)

LOOP: tuple[FieldSpec, ...] = (
    FieldSpec("thrust_lag", "boolean", "", False,
              description="The observer integrates the thrust through the vehicle's lag "
              "(vehicle.thrust_lag_s), not the command as if motors were instant."),
    # what the controller itself does: the core's fields (control/config.py LoopOptions)
    field_spec(LoopOptions, "predict"),
    _num("setpoint_delay_s", "s", None,
         "Setpoint transport delay used by the prediction; default: half the measured "
         "TIMESYNC round trip.", minimum=0.0, maximum=1.0),
    field_spec(LoopOptions, "thrust_rate_max"),
    _num("tilt_rate_max_deg_s", "deg/s", None,
         "Largest rate of the commanded tilt (unset = unlimited).", exclusive_minimum=0.0),
    dataclasses.replace(
        field_spec(LoopOptions, "velocity"), enum=VELOCITY_SOURCES + ("auto",),
        description=field_spec(LoopOptions, "velocity").description[:-1] + "; auto: the gain "
        "rule's choice for the vehicle's velocity_noise_m_s and position_noise_m "
        "(offboard_fxt.control.tuning.velocity_path), with its velocity_fuse_tau_s."),
    field_spec(LoopOptions, "velocity_cutoff_hz"),
    field_spec(LoopOptions, "velocity_fuse_tau_s"),
    field_spec(LoopOptions, "feedforward_lead"),
    FieldSpec("takeoff_gate", "boolean", "", False,
              description="Ramp the thrust on the ground and start the reference and the "
              "observer at detected lift-off (the autopilot's landed state or the vehicle "
              "rising), not at arming."),
    _num("takeoff_ramp_s", "s", 2.0,
         "Time of the ground thrust ramp from idle to 1.3 x hover.", exclusive_minimum=0.0,
         maximum=30.0),
)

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
    _num("max_position_error_m", "m", 2.0, "Abort when the tracking error exceeds this.", **_POS),
    _num("telemetry_timeout_s", "s", 0.5, "Abort when telemetry is older than this.", **_POS),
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
    _num("min_z_m", "m", REQUIRED, "Lowest height."),
    _num("max_z_m", "m", REQUIRED, "Highest height."),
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
             "Vertical speed along the spiral."),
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
            exclusive_minimum=0.0,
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
        _num("speed_m_s", "m/s", _seg(seg.Land, "speed_m_s"), "Peak descent speed.", **_SPEED),
        _num("height_m", "m", _seg(seg.Land, "height_m"), "Final height (0 = the arming height).",
             **_COORD),
    ),
}


def observer_fields() -> tuple[FieldSpec, ...]:
    """Observer section fields: the control core's :class:`ObserverParams` specs."""
    return field_specs(ObserverParams)
