"""Mission file schema: every section, field, unit, range and default in one declarative table.

The loader (``loader.py``) validates against these tables and the shipped JSON Schema
(``mission.schema.json``) is generated from them (:func:`json_schema`), so the two cannot drift;
a test regenerates the JSON and compares it with the shipped file.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

from offboard_fxt.control.config import LoopOptions, ObserverParams
from offboard_fxt.trajectory.segments import SegmentBase

REQUIRED = object()
"""Marker default: the field must be given."""


@dataclass(frozen=True)
class FieldSpec:
    """One field of a mission file.

    Attributes
    ----------
    name : str
        Key as written in the file.
    kind : str
        ``number``, ``boolean``, ``string``, ``enum``, ``vec2``, ``vec3``, ``points`` (list of vec3),
        ``mapping`` (free mapping validated elsewhere), ``geofence``.
    unit : str
        Unit named in messages and docs ("" when dimensionless).
    default : object
        Default value, :data:`REQUIRED`, or None (optional, unset).
    minimum, maximum : float or None
        Inclusive bounds; ``exclusive_minimum``/``exclusive_maximum`` strict bounds.
    enum : tuple of str or None
        Allowed strings for ``enum`` fields.
    group : str or None
        Fields of one group are alternatives (an angle in ``_deg`` or ``_rad``; a speed or a
        duration): at most one may be given.
    description : str
        One sentence for users.
    """

    name: str
    kind: str
    unit: str = ""
    default: Any = None
    minimum: float | None = None
    maximum: float | None = None
    exclusive_minimum: float | None = None
    exclusive_maximum: float | None = None
    enum: tuple[str, ...] | None = None
    group: str | None = None
    nonzero: bool = False
    description: str = ""

    def expected(self) -> str:
        """Human-readable description of an admissible value, e.g. ``a number > 0 [m/s]``."""
        if self.kind == "enum":
            return "one of " + ", ".join(self.enum or ())
        base = {
            "number": "a number",
            "boolean": "true or false",
            "string": "a string",
            "vec2": "a list of 2 numbers",
            "vec3": "a list of 3 numbers [x, y, z]",
            "points": "a list of points [x, y, z]",
            "mapping": "a mapping",
            "geofence": "a mapping",
        }[self.kind]
        conds = []
        if self.exclusive_minimum is not None:
            conds.append(f"> {self.exclusive_minimum:g}")
        if self.minimum is not None:
            conds.append(f">= {self.minimum:g}")
        if self.exclusive_maximum is not None:
            conds.append(f"< {self.exclusive_maximum:g}")
        if self.maximum is not None:
            conds.append(f"<= {self.maximum:g}")
        if self.nonzero:
            conds.append("!= 0")
        text = base + (" " + " and ".join(conds) if conds else "")
        return text + (f" [{self.unit}]" if self.unit else "")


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
        "High-frequency noise of the autopilot's velocity estimate (std); observer.eps_o "
        "below it draws a warning (PX4 SIH: about 0.02 m/s).",
        minimum=0.0,
        maximum=10.0,
    ),
)

LOOP: tuple[FieldSpec, ...] = (
    FieldSpec("thrust_lag", "boolean", "", False,
              description="The observer integrates the thrust through the vehicle's lag "
              "(vehicle.thrust_lag_s), not the command as if motors were instant."),
    FieldSpec("predict", "boolean", "", False,
              description="Predict the state forward by its age plus the setpoint transport "
              "delay before the control law (delay compensation)."),
    _num("setpoint_delay_s", "s", None,
         "Setpoint transport delay used by the prediction; default: half the measured "
         "TIMESYNC round trip.", minimum=0.0, maximum=1.0),
    _num("thrust_rate_max", "1/s", None,
         "Largest rate of the thrust command in hover thrusts per second (unset = unlimited).",
         exclusive_minimum=0.0),
    _num("tilt_rate_max_deg_s", "deg/s", None,
         "Largest rate of the commanded tilt (unset = unlimited).", exclusive_minimum=0.0),
    FieldSpec("velocity", "enum", "", "raw", enum=("raw", "filtered", "fused"),
              description="Velocity the loop uses: the autopilot's estimate as is, low-passed "
              "(filtered), or with the bias against its own position's rate removed (fused)."),
    _num("velocity_cutoff_hz", "Hz", 8.0, "Cut-off of the velocity low-pass (filtered).",
         exclusive_minimum=0.0),
    _num("velocity_fuse_tau_s", "s", 0.5, "Time constant of the velocity-bias estimate "
         "against the position's rate (fused).", exclusive_minimum=0.0, maximum=30.0),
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
        "section's thrust_lag_s, attitude_tau_s and velocity_noise_m_s.",
    ),
)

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
        "Peak yaw rate of yaw blends (default 60 deg/s).",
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
_SPEED_OR_DURATION = (
    _num("speed_m_s", "m/s", None, "Peak speed.", group="timing", **_SPEED),
    _num("duration_s", "s", None, "Duration.", group="timing", **_DUR),
)
_CURVE_COMMON = (
    _num("duration_s", "s", REQUIRED, "Duration, both ramps included.", **_DUR),
    _num("ramp_s", "s", 2.0, "Length of each phase-rate ramp (in and out).", **_DUR),
    _num("entry_speed_m_s", "m/s", 0.5, "Peak speed of the line to the start point.", **_SPEED),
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
        _num("speed_m_s", "m/s", 0.5, "Peak climb speed.", **_SPEED),
    ),
    "hold": (*_YAW_SEG, _num("duration_s", "s", REQUIRED, "How long to hold.", **_DUR)),
    "goto": (
        *_YAW_SEG,
        FieldSpec(
            "point_m", "vec3", "m", REQUIRED, **_COORD, description="Target point [x, y, z]."
        ),
        *_SPEED_OR_DURATION,
    ),
    "waypoints": (
        *_YAW_SEG,
        FieldSpec(
            "points_m", "points", "m", REQUIRED, **_COORD, description="Points passed through."
        ),
        *_SPEED_OR_DURATION,
        FieldSpec(
            "path",
            "enum",
            default="smooth",
            enum=("smooth", "stop"),
            description="smooth: one spline through the points, kept within max_deviation_m of "
            "the straight lines between them; stop: straight minimum-jerk lines, stopping at "
            "every point (no deviation).",
        ),
        _num(
            "max_deviation_m",
            "m",
            0.5,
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
        _num("climb_rate_m_s", "m/s", 0.0, "Vertical speed along the spiral."),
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
            "entry_speed_m_s", "m/s", 0.5, "Peak speed of the line to the first sample.", **_SPEED
        ),
    ),
    "land": (
        *_YAW_SEG,
        _num("speed_m_s", "m/s", 0.3, "Peak descent speed.", **_SPEED),
        _num("height_m", "m", 0.0, "Final height (0 = the arming height).", **_COORD),
    ),
}


def observer_fields() -> tuple[FieldSpec, ...]:
    """Observer section fields, read from the control core's :class:`ObserverParams` schema."""
    import dataclasses

    out = []
    for f in dataclasses.fields(ObserverParams):
        spec = f.metadata.get("spec")
        kw: dict[str, Any] = {}
        if spec is not None and spec.min is not None:
            kw["minimum" if spec.min_inclusive else "exclusive_minimum"] = spec.min
        if spec is not None and spec.max is not None:
            kw["maximum" if spec.max_inclusive else "exclusive_maximum"] = spec.max
        unit = spec.unit if spec is not None else ""
        desc = spec.description if spec is not None else ""
        if unit == "bool":
            out.append(FieldSpec(f.name, "boolean", "", f.default, description=desc))
            continue
        out.append(FieldSpec(f.name, "number", unit, f.default, description=desc, **kw))
    return tuple(out)


# --------------------------------------------------------------------------- loaded mission


@dataclass(frozen=True)
class VehicleConfig:
    """The airframe as the runtime needs it.

    Attributes
    ----------
    mass_kg : float
        Take-off mass [kg].
    g_m_s2 : float
        Gravity [m/s^2].
    hover_thrust : float
        Normalised thrust that holds hover, 0..1 (PX4 ``MPC_THR_HOVER``).
    thrust_max_n : float
        Largest total thrust [N].
    max_tilt_deg : float
        Largest tilt of the airframe [deg].
    airframe_path : str or None
        Airframe file the values were read from (resolved path), if any.
    thrust_lag_s : float
        First-order time constant of the thrust behind the command [s].
    attitude_tau_s : float or None
        Time constant of the autopilot's attitude loop [s] (None = not stated).
    velocity_noise_m_s : float or None
        Noise (std) of the velocity estimate [m/s] (None = not stated).
    """

    mass_kg: float = 2.0
    g_m_s2: float = 9.8
    hover_thrust: float = 0.5
    thrust_max_n: float = 39.2
    max_tilt_deg: float = 35.0
    airframe_path: str | None = None
    thrust_lag_s: float = 0.0
    attitude_tau_s: float | None = None
    velocity_noise_m_s: float | None = None


@dataclass(frozen=True)
class LoopConfig:
    """The ``loop`` section: how the position loop meets a real vehicle.

    Attributes
    ----------
    options : LoopOptions
        What the controller does (thrust lag, prediction, rate limits, velocity source); the
        plan fills in ``thrust_lag_s`` from the vehicle when ``thrust_lag`` is set.
    thrust_lag : bool
        Use the vehicle's thrust lag in the observer.
    setpoint_delay_s : float or None
        Transport delay for the prediction [s] (None = half the measured RTT).
    takeoff_gate : bool
        Start the reference and the observer at lift-off.
    takeoff_ramp_s : float
        Ground thrust ramp time [s].
    """

    options: LoopOptions = field(default_factory=LoopOptions)
    thrust_lag: bool = False
    setpoint_delay_s: float | None = None
    takeoff_gate: bool = False
    takeoff_ramp_s: float = 2.0

    @property
    def ideal(self) -> bool:
        """True when nothing of the section is on (the paper's loop, today's runtime)."""
        return self.options.ideal and not self.thrust_lag and not self.takeoff_gate


@dataclass(frozen=True)
class DerivedGains:
    """What ``gains: auto`` / ``observer: auto`` were resolved from (the gain rule's inputs) and
    what it gave.

    Attributes
    ----------
    gains_auto, observer_auto : bool
        Which of the two sections the rule filled.
    thrust_lag_s, attitude_tau_s, delay_s, velocity_noise_m_s : float
        Inputs of :func:`offboard_fxt.control.tuning.flight_gains` [s, s, s, m/s].
    omega_rad_s : float
        Placed double pole [1/s].
    tau_eff_s : float
        Effective inner lag [s].
    theorem6_bound_s : float
        Ideal Theorem-6 bound of the gains and observer in use [s].
    """

    gains_auto: bool
    observer_auto: bool
    thrust_lag_s: float
    attitude_tau_s: float
    delay_s: float
    velocity_noise_m_s: float
    omega_rad_s: float
    tau_eff_s: float
    theorem6_bound_s: float

    def describe(self) -> str:
        """One line for ``mission check``."""
        what = " and ".join(n for n, on in (("gains", self.gains_auto),
                                            ("observer", self.observer_auto)) if on)
        return (f"{what} from the vehicle (flight_gains: thrust lag {self.thrust_lag_s * 1e3:.1f} ms, "
                f"attitude tau {self.attitude_tau_s * 1e3:.0f} ms, delay {self.delay_s * 1e3:.0f} ms, "
                f"velocity noise {self.velocity_noise_m_s:g} m/s): double pole "
                f"{self.omega_rad_s:.3f} 1/s for tau_eff {self.tau_eff_s * 1e3:.1f} ms")


@dataclass(frozen=True)
class ControllerConfig:
    """Position controller choice.

    Attributes
    ----------
    name : str
        One of ``offboard_fxt.control.config.CONTROLLER_NAMES``.
    gains : object
        The controller's gain dataclass (defaults overridden by the file, or from the rule).
    derived : DerivedGains or None
        Set when ``gains: auto`` or ``observer: auto`` was resolved.
    """

    name: str
    gains: Any
    derived: DerivedGains | None = None


@dataclass(frozen=True)
class FrameConfig:
    """Coordinate convention of the file and yaw policy.

    Attributes
    ----------
    convention : {"enu", "ned"}
        Axes the file was written in (everything loaded is ENU).
    yaw_policy : {"fixed", "follow", "keep"}
        Default yaw policy.
    yaw_rad : float or None
        Fixed yaw [rad, ENU]; None = the yaw at arming.
    max_yaw_rate_rad_s : float
        Peak yaw rate of yaw blends [rad/s].
    """

    convention: str = "enu"
    yaw_policy: str = "fixed"
    yaw_rad: float | None = None
    max_yaw_rate_rad_s: float = math.radians(60.0)


@dataclass(frozen=True)
class GeofenceBox:
    """Axis-aligned box in local ENU [m] (inclusive)."""

    min_enu_m: tuple[float, float, float]
    max_enu_m: tuple[float, float, float]

    def contains(self, p) -> bool:
        """True when point ``p`` [m] is inside."""
        return all(self.min_enu_m[i] - 1e-9 <= p[i] <= self.max_enu_m[i] + 1e-9 for i in range(3))

    def describe(self) -> str:
        """Short text for messages."""
        return f"box {list(self.min_enu_m)}..{list(self.max_enu_m)} m"


@dataclass(frozen=True)
class GeofenceCylinder:
    """Vertical cylinder in local ENU [m] (inclusive)."""

    centre_enu_m: tuple[float, float]
    radius_m: float
    min_z_m: float
    max_z_m: float

    def contains(self, p) -> bool:
        """True when point ``p`` [m] is inside."""
        r = math.hypot(p[0] - self.centre_enu_m[0], p[1] - self.centre_enu_m[1])
        return r <= self.radius_m + 1e-9 and self.min_z_m - 1e-9 <= p[2] <= self.max_z_m + 1e-9

    def describe(self) -> str:
        """Short text for messages."""
        return (
            f"cylinder r={self.radius_m:g} m about {list(self.centre_enu_m)}, "
            f"z {self.min_z_m:g}..{self.max_z_m:g} m"
        )


@dataclass(frozen=True)
class SafetyConfig:
    """Limits the path is checked against and the runtime enforces.

    Attributes
    ----------
    geofence : GeofenceBox or GeofenceCylinder or None
        Allowed volume (None = no fence).
    max_tilt_deg : float
        Largest tilt the path may need [deg].
    max_speed_m_s : float
        Largest speed the path may need [m/s].
    max_position_error_m : float
        Tracking error that aborts the flight [m].
    telemetry_timeout_s : float
        Telemetry age that aborts the flight [s].
    fault_action : {"hold", "land"}
        Command sent to the autopilot on a fault.
    """

    geofence: GeofenceBox | GeofenceCylinder | None = None
    max_tilt_deg: float = 35.0
    max_speed_m_s: float = 3.0
    max_position_error_m: float = 2.0
    telemetry_timeout_s: float = 0.5
    fault_action: str = "land"


@dataclass(frozen=True)
class Mission:
    """A validated mission.

    Attributes
    ----------
    vehicle, controller, observer, frame, safety
        The sections (``observer`` is ``offboard_fxt.control.config.ObserverParams``).
    segments : tuple of SegmentBase
        What to fly, in ENU about the arming position.
    source_path : str
        File it was loaded from.
    name : str
        Mission name (the file stem when not given).
    segment_where : tuple of str
        Location of each segment in its source (``"line 12"`` or a JSON path), for messages.
    """

    vehicle: VehicleConfig
    controller: ControllerConfig
    observer: ObserverParams
    frame: FrameConfig
    safety: SafetyConfig
    segments: tuple[SegmentBase, ...]
    source_path: str
    name: str = ""
    description: str = ""
    segment_where: tuple[str, ...] = field(default=())
    loop: LoopConfig = field(default_factory=LoopConfig)

    def trajectory(self, start_yaw_rad: float = 0.0):
        """The smooth reference of this mission, starting at the arming position (origin).

        Parameters
        ----------
        start_yaw_rad : float
            Yaw at arming [rad, ENU]; the fixed yaw policy without a yaw value keeps it.

        Returns
        -------
        offboard_fxt.trajectory.Trajectory
        """
        from offboard_fxt.trajectory import build_trajectory

        return build_trajectory(
            self.segments,
            start_pos_enu_m=(0.0, 0.0, 0.0),
            start_yaw_rad=start_yaw_rad,
            yaw_policy=self.frame.yaw_policy,
            yaw_rad=self.frame.yaw_rad,
            max_yaw_rate_rad_s=self.frame.max_yaw_rate_rad_s,
        )

    @property
    def max_tilt_deg(self) -> float:
        """The tighter of the airframe's and the safety section's tilt limits [deg]."""
        return min(self.vehicle.max_tilt_deg, self.safety.max_tilt_deg)


# --------------------------------------------------------------------------- JSON Schema


def _field_json(spec: FieldSpec) -> dict:
    num: dict[str, Any] = {"type": "number"}
    for key, attr in (
        ("minimum", "minimum"),
        ("maximum", "maximum"),
        ("exclusiveMinimum", "exclusive_minimum"),
        ("exclusiveMaximum", "exclusive_maximum"),
    ):
        if getattr(spec, attr) is not None:
            num[key] = getattr(spec, attr)
    if spec.kind == "number":
        out = dict(num)
        if spec.nonzero:
            out["not"] = {"const": 0}
    elif spec.kind == "boolean":
        out = {"type": "boolean"}
    elif spec.kind == "string":
        out = {"type": "string"}
    elif spec.kind == "enum":
        out = {"type": "string", "enum": list(spec.enum or ())}
    elif spec.kind in ("vec2", "vec3"):
        n = 2 if spec.kind == "vec2" else 3
        out = {"type": "array", "items": num, "minItems": n, "maxItems": n}
    elif spec.kind == "points":
        out = {
            "type": "array",
            "minItems": 1,
            "items": {"type": "array", "items": {"type": "number"}, "minItems": 3, "maxItems": 3},
        }
    else:
        out = {"type": "object"}
    if spec.description:
        out["description"] = spec.description + (f" [{spec.unit}]" if spec.unit else "")
    return out


def _object(specs, extra: dict | None = None) -> dict:
    props = {s.name: _field_json(s) for s in specs}
    out = {"type": "object", "additionalProperties": False, "properties": props}
    req = [s.name for s in specs if s.default is REQUIRED and not s.group]
    if req:
        out["required"] = req
    groups: dict[str, list[FieldSpec]] = {}
    for s in specs:
        if s.group:
            groups.setdefault(s.group, []).append(s)
    rules = []
    for members in groups.values():
        names = [m.name for m in members]
        if any(m.default is REQUIRED for m in members):  # exactly one of the alternatives
            rules.append({"oneOf": [{"required": [n]} for n in names]})
        elif len(names) > 1:  # at most one
            rules.append({"not": {"required": names}})
    if rules:
        out["allOf"] = rules
    if extra:
        out.update(extra)
    return out


def json_schema(controller_names: tuple[str, ...]) -> dict:
    """The JSON Schema (draft 2020-12) of a mission file, generated from the tables above.

    Parameters
    ----------
    controller_names : tuple of str
        Allowed ``controller.name`` values.

    Returns
    -------
    dict
    """
    ctrl = list(CONTROLLER)
    ctrl[0] = FieldSpec(
        "name",
        "enum",
        default="fxt",
        enum=tuple(controller_names),
        description="Position controller.",
    )
    segs = []
    for kind, specs in SEGMENTS.items():
        specs = list(specs)
        specs[0] = FieldSpec(
            "type", "enum", default=REQUIRED, enum=(kind,), description="Segment kind."
        )
        segs.append(_object(specs))
    gains = {
        "type": "object",
        "additionalProperties": {"type": "number"},
        "description": "Gains of the chosen controller; names and ranges: "
        "offboard_fxt.control.config.gain_schema(name).",
    }
    top = _object(TOP_LEVEL)
    top["properties"].update(
        vehicle=_object(VEHICLE),
        controller=_object(ctrl),
        observer=_object(observer_fields()),
        loop=_object(LOOP),
        frame=_object(FRAME),
        safety=_object(SAFETY),
        segments={"type": "array", "minItems": 1, "items": {"oneOf": segs}},
    )
    auto = {"const": "auto", "description": "From the vehicle: offboard_fxt.control.tuning.flight_gains."}
    top["properties"]["controller"]["properties"]["gains"] = {"oneOf": [gains, auto]}
    top["properties"]["observer"] = {"oneOf": [top["properties"]["observer"], auto]}
    top["properties"]["safety"]["properties"]["geofence"] = {
        "oneOf": [_object(GEOFENCE_BOX), _object(GEOFENCE_CYLINDER)]
    }
    return {
        "$schema": "https://json-schema.org/draft/2020-12/schema",
        "$id": "https://offboard-fxt/mission.schema.json",
        "title": "offboard-fxt mission file",
        **top,
    }


SCHEMA_FILE = "mission.schema.json"
"""Name of the shipped JSON Schema, next to this module."""


def write_json_schema(path: str | None = None) -> str:
    """Regenerate the shipped JSON Schema file; returns its path.

    Run ``python -m offboard_fxt.mission.schema`` after changing the tables above.
    """
    import json
    import os

    from offboard_fxt.control.config import CONTROLLER_NAMES

    path = path or os.path.join(os.path.dirname(__file__), SCHEMA_FILE)
    with open(path, "w", encoding="utf-8") as fh:
        json.dump(json_schema(CONTROLLER_NAMES), fh, indent=2)
        fh.write("\n")
    return path


if __name__ == "__main__":
    print(write_json_schema())
