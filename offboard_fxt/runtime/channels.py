"""The channels of a flight as messages: one table shared by the MCAP log and the live view.

Every column of ``flight.csv`` belongs to exactly one time-series channel (a JSON message whose
fields are named like the columns, so a value reads the same in both files); the vehicle, the
reference and the commanded thrust vector are also published with Foxglove's well-known schemas
(``foxglove.PoseInFrame``, ``foxglove.SceneUpdate``) in the ``enu`` frame: ENU world axes, origin at
the arming position, as the log's positions. Messages are plain JSON (``json`` message encoding,
``jsonschema`` schemas), which Foxglove and PlotJuggler read, and which a test can decode.

Timestamps are the vehicle's: a message's log time is the row's ``t_s`` in nanoseconds.
"""

from __future__ import annotations

import json
import math

import numpy as np

from offboard_fxt import frames
from offboard_fxt.runtime.flightlog import COLUMNS

FRAME_ID = "enu"
"""Frame of every pose and scene message: ENU world axes, origin at the arming position."""

TIME_SERIES: tuple[tuple[str, str, tuple[str, ...]], ...] = (
    ("/flight/phase", "offboard_fxt.Phase", ("t_s", "t_wall_s", "phase", "segment")),
    ("/vehicle/state", "offboard_fxt.VehicleState",
     ("x_m", "y_m", "z_m", "vx_m_s", "vy_m_s", "vz_m_s", "roll_rad", "pitch_rad", "yaw_rad")),
    ("/reference/state", "offboard_fxt.Reference",
     ("xd_m", "yd_m", "zd_m", "vxd_m_s", "vyd_m_s", "vzd_m_s", "yawd_rad")),
    ("/tracking/error", "offboard_fxt.TrackingError", ("ex_m", "ey_m", "ez_m")),
    ("/observer/estimate", "offboard_fxt.ObserverEstimate",
     ("dhat_x_m_s2", "dhat_y_m_s2", "dhat_z_m_s2", "khat_x", "khat_y", "khat_z")),
    ("/controller/surface", "offboard_fxt.Surface",
     ("s_x", "s_y", "s_z", "ux_m_s2", "uy_m_s2", "uz_m_s2")),
    ("/command/thrust", "offboard_fxt.ThrustCommand",
     ("thrust_cmd_n", "thrust_sent_n", "thrust_norm", "saturated")),
    ("/command/attitude", "offboard_fxt.AttitudeCommand", ("roll_cmd_rad", "pitch_cmd_rad", "yaw_cmd_rad")),
    ("/link/timing", "offboard_fxt.LinkTiming", ("state_age_ms", "compute_ms", "rtt_ms")),
)
"""Time-series channels: topic, schema name, the ``flight.csv`` columns it carries."""

_GROUPED = {c for _, _, cols in TIME_SERIES for c in cols}
OTHER_TOPIC = "/flight/other"
"""Channel of any log column no group above names (none today), so no column is ever left out."""
OTHER_COLUMNS = tuple(c for c in COLUMNS if c not in _GROUPED)

DERIVED = {
    "/flight/phase": ("mode",),
    "/tracking/error": ("norm_m",),
    "/command/attitude": ("tilt_cmd_deg",),
}
"""Fields a channel carries beyond the log's columns: the autopilot's mode name, the error norm
[m] and the commanded total tilt [deg]."""

POSE_TOPICS = ("/vehicle/pose", "/reference/pose")
SCENE_VEHICLE = "/scene/vehicle"
SCENE_PATH = "/scene/reference_path"


# --------------------------------------------------------------------------- schemas
def _obj(title: str | None = None, **props) -> dict:
    d = {"type": "object", "properties": props}
    if title:
        d["title"] = title
    return d


_NUM, _INT, _STR, _BOOL = ({"type": "number"}, {"type": "integer"}, {"type": "string"},
                           {"type": "boolean"})
_TIME = _obj("time", sec=_INT, nsec=_INT)
_VEC3 = _obj("foxglove.Vector3", x=_NUM, y=_NUM, z=_NUM)
_QUAT = _obj("foxglove.Quaternion", x=_NUM, y=_NUM, z=_NUM, w=_NUM)
_POSE = _obj("foxglove.Pose", position=_VEC3, orientation=_QUAT)
_COLOR = _obj("foxglove.Color", r=_NUM, g=_NUM, b=_NUM, a=_NUM)


def _arr(items: dict) -> dict:
    return {"type": "array", "items": items}


_ARROW = _obj("foxglove.ArrowPrimitive", pose=_POSE, shaft_length=_NUM, shaft_diameter=_NUM,
              head_length=_NUM, head_diameter=_NUM, color=_COLOR)
_CUBE = _obj("foxglove.CubePrimitive", pose=_POSE, size=_VEC3, color=_COLOR)
_LINE = _obj("foxglove.LinePrimitive", type=_INT, pose=_POSE, thickness=_NUM, scale_invariant=_BOOL,
             points=_arr(_VEC3), color=_COLOR, colors=_arr(_COLOR), indices=_arr(_INT))
_ENTITY = _obj("foxglove.SceneEntity", timestamp=_TIME, frame_id=_STR, id=_STR,
               lifetime=_obj("duration", sec=_INT, nsec=_INT), frame_locked=_BOOL,
               metadata=_arr(_obj("foxglove.KeyValuePair", key=_STR, value=_STR)),
               arrows=_arr(_ARROW), cubes=_arr(_CUBE), spheres=_arr(_CUBE), cylinders=_arr(_obj()),
               lines=_arr(_LINE), triangles=_arr(_obj()), texts=_arr(_obj()), models=_arr(_obj()))
WELL_KNOWN_SCHEMAS = {
    "foxglove.PoseInFrame": _obj("foxglove.PoseInFrame", timestamp=_TIME, frame_id=_STR, pose=_POSE),
    "foxglove.SceneUpdate": _obj("foxglove.SceneUpdate",
                                 deletions=_arr(_obj("foxglove.SceneEntityDeletion", timestamp=_TIME,
                                                     type=_INT, id=_STR)),
                                 entities=_arr(_ENTITY)),
}
"""JSON Schemas of the Foxglove well-known types used (the fields this project fills)."""


def _series_schema(name: str, columns: tuple[str, ...]) -> dict:
    props = {}
    for c in columns:
        props[c] = _STR if c in ("phase", "segment", "mode") else {"type": ["number", "null"]}
    return _obj(name, **props)


def channel_table() -> list[tuple[str, str, bytes]]:
    """Every channel of a flight: ``(topic, schema name, JSON Schema bytes)``, in a fixed order."""
    out = [(topic, name, json.dumps(_series_schema(name, cols + DERIVED.get(topic, ()))).encode())
           for topic, name, cols in TIME_SERIES]
    if OTHER_COLUMNS:
        out.append((OTHER_TOPIC, "offboard_fxt.Other",
                    json.dumps(_series_schema("offboard_fxt.Other", OTHER_COLUMNS)).encode()))
    pose = json.dumps(WELL_KNOWN_SCHEMAS["foxglove.PoseInFrame"]).encode()
    scene = json.dumps(WELL_KNOWN_SCHEMAS["foxglove.SceneUpdate"]).encode()
    out += [(POSE_TOPICS[0], "foxglove.PoseInFrame", pose), (POSE_TOPICS[1], "foxglove.PoseInFrame", pose),
            (SCENE_VEHICLE, "foxglove.SceneUpdate", scene), (SCENE_PATH, "foxglove.SceneUpdate", scene)]
    return out


# --------------------------------------------------------------------------- messages
def log_time_ns(t_s) -> int:
    """Vehicle time [s] as an MCAP/Foxglove timestamp [ns] (0 for a missing or negative time)."""
    try:
        t = float(t_s)
    except (TypeError, ValueError):
        return 0
    return int(round(t * 1e9)) if math.isfinite(t) and t > 0 else 0


def _value(v):
    """A log value as JSON: NaN -> null, bool -> 0/1 (as ``flight.csv`` writes it)."""
    if isinstance(v, bool | np.bool_):
        return int(v)
    if isinstance(v, float | np.floating):
        return float(v) if math.isfinite(v) else None
    if isinstance(v, np.generic):
        return v.item()
    if v == "":
        return None
    return v


def _f(row: dict, key: str) -> float:
    v = row.get(key)
    try:
        return float(v)
    except (TypeError, ValueError):
        return math.nan


def _stamp(ns: int) -> dict:
    return {"sec": ns // 1_000_000_000, "nsec": ns % 1_000_000_000}


def _pose(x, y, z, q_wxyz) -> dict:
    return {"position": {"x": x, "y": y, "z": z},
            "orientation": {"x": float(q_wxyz[1]), "y": float(q_wxyz[2]), "z": float(q_wxyz[3]),
                            "w": float(q_wxyz[0])}}


def _entity(ns: int, ident: str, **prims) -> dict:
    e = {"timestamp": _stamp(ns), "frame_id": FRAME_ID, "id": ident, "lifetime": {"sec": 0, "nsec": 0},
         "frame_locked": False, "metadata": [], "arrows": [], "cubes": [], "spheres": [],
         "cylinders": [], "lines": [], "triangles": [], "texts": [], "models": []}
    e.update(prims)
    return e


# an arrow points along its pose's +x; this turn takes +x onto the body's +z (the thrust axis)
_X_TO_Z = np.array([math.cos(-math.pi / 4), 0.0, math.sin(-math.pi / 4), 0.0])


def row_messages(row: dict) -> list[tuple[str, dict]]:
    """The messages of one log row, ``[(topic, message), ...]``.

    Parameters
    ----------
    row : dict
        One tick as handed to :meth:`~offboard_fxt.runtime.flightlog.FlightLog.row` (columns of
        :data:`~offboard_fxt.runtime.flightlog.COLUMNS`, plus ``mode`` when the runtime knows it).

    Returns
    -------
    list of (str, dict)
        Every time-series channel (a missing value is ``null``); the vehicle's pose and the
        vehicle scene (body and commanded thrust vector) when the attitude is known; the
        reference pose while a reference is flown.
    """
    series = {topic: {c: _value(row.get(c, "")) for c in cols} for topic, _, cols in TIME_SERIES}
    if OTHER_COLUMNS:
        series[OTHER_TOPIC] = {c: _value(row.get(c, "")) for c in OTHER_COLUMNS}
    out: list[tuple[str, dict]] = list(series.items())
    phase, err, att = series["/flight/phase"], series["/tracking/error"], series["/command/attitude"]
    phase["mode"] = str(row.get("mode", ""))
    e = [_f(row, k) for k in ("ex_m", "ey_m", "ez_m")]
    err["norm_m"] = _value(math.sqrt(sum(v * v for v in e)))
    rc, pc = _f(row, "roll_cmd_rad"), _f(row, "pitch_cmd_rad")
    att["tilt_cmd_deg"] = _value(math.degrees(math.acos(max(-1.0, min(1.0, math.cos(rc) * math.cos(pc))))))

    ns = log_time_ns(row.get("t_s"))
    x, y, z = _f(row, "x_m"), _f(row, "y_m"), _f(row, "z_m")
    r, p, yaw = _f(row, "roll_rad"), _f(row, "pitch_rad"), _f(row, "yaw_rad")
    if all(math.isfinite(v) for v in (x, y, z, r, p, yaw)):
        q = frames.euler_zyx_to_quat(r, p, yaw)
        pose = _pose(x, y, z, q)
        out.append((POSE_TOPICS[0], {"timestamp": _stamp(ns), "frame_id": FRAME_ID, "pose": pose}))
        body = {"pose": pose, "size": {"x": 0.5, "y": 0.5, "z": 0.1},
                "color": {"r": 0.2, "g": 0.4, "b": 0.9, "a": 0.9}}
        arrows = []
        yc, thrust = _f(row, "yaw_cmd_rad"), _f(row, "thrust_norm")
        if all(math.isfinite(v) for v in (rc, pc, yc, thrust)):
            qa = frames.quat_mul(frames.euler_zyx_to_quat(rc, pc, yc), _X_TO_Z)
            # shaft length: the normalized thrust in metres (1 m = full thrust)
            arrows.append({"pose": _pose(x, y, z, qa), "shaft_length": max(thrust, 1e-3),
                           "shaft_diameter": 0.03, "head_length": 0.1, "head_diameter": 0.08,
                           "color": {"r": 0.9, "g": 0.3, "b": 0.1, "a": 1.0}})
        out.append((SCENE_VEHICLE, {"deletions": [], "entities": [
            _entity(ns, "vehicle", cubes=[body], arrows=arrows)]}))
    xd, yd, zd, yawd = _f(row, "xd_m"), _f(row, "yd_m"), _f(row, "zd_m"), _f(row, "yawd_rad")
    if all(math.isfinite(v) for v in (xd, yd, zd, yawd)):
        out.append((POSE_TOPICS[1], {"timestamp": _stamp(ns), "frame_id": FRAME_ID,
                                     "pose": _pose(xd, yd, zd, frames.euler_zyx_to_quat(0.0, 0.0, yawd))}))
    return out


def path_message(points_enu_m, t_s: float = 0.0) -> dict:
    """``foxglove.SceneUpdate`` drawing a reference path as one line strip.

    Parameters
    ----------
    points_enu_m : array (N, 3)
        Path points [m], ENU, relative to the arming position.
    t_s : float
        Vehicle time of the message [s].
    """
    pts = [{"x": float(p[0]), "y": float(p[1]), "z": float(p[2])}
           for p in np.asarray(points_enu_m, dtype=float).reshape(-1, 3) if np.all(np.isfinite(p))]
    line = {"type": 0, "pose": _pose(0.0, 0.0, 0.0, (1.0, 0.0, 0.0, 0.0)), "thickness": 0.02,
            "scale_invariant": False, "points": pts, "color": {"r": 0.1, "g": 0.7, "b": 0.2, "a": 1.0},
            "colors": [], "indices": []}
    return {"deletions": [], "entities": [_entity(log_time_ns(t_s), "reference_path", lines=[line])]}


def sample_path(trajectory, dt_s: float = 0.1) -> np.ndarray:
    """Positions of a mission trajectory every ``dt_s`` [s]: array (N, 3) [m], ENU, relative to
    the arming position (as the log's references)."""
    n = max(2, int(math.ceil(trajectory.duration_s / dt_s)) + 1)
    return np.array([np.asarray(trajectory.sample(t).pos_enu_m, dtype=float)
                     for t in np.linspace(0.0, trajectory.duration_s, n)])
