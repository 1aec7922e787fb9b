"""Import QGroundControl missions: ``.plan`` (JSON) and ``QGC WPL 110`` text.

Supported mission items (MAV_CMD):

* ``NAV_TAKEOFF`` (22): vertical climb to ``param7`` at the current position (its lat/lon are not
  used: the vehicle climbs where it armed, as multicopters do);
* ``NAV_WAYPOINT`` (16): lat/lon/alt; ``param1`` hold time [s]. Consecutive waypoints without
  hold time become one ``waypoints`` segment (a minimum-jerk spline through them);
* ``NAV_LOITER_TIME`` (19): fly to lat/lon/alt and hold ``param1`` seconds (the loiter radius
  ``param3`` is not flown; the vehicle holds the point);
* ``NAV_LAND`` (21): fly to lat/lon at the current height when given, then descend to the home
  height;
* ``DO_CHANGE_SPEED`` (178): ``param2`` speed [m/s]; types 0/1 (air/ground) set the horizontal
  speed of the following items, 2 the climb speed, 3 the descent speed; ``-1`` = no change.

Ignored with a warning (they do not move the vehicle): camera, gimbal, servo/relay and ROI
commands (listed in :data:`IGNORED_COMMANDS`). Refused (error): every other command, among them
``NAV_RETURN_TO_LAUNCH`` (its path depends on autopilot parameters such as ``RTL_RETURN_ALT`` that
a plan does not contain: put a waypoint above home and a NAV_LAND instead), ``DO_JUMP`` (loops),
``NAV_LOITER_UNLIM`` (never ends), terrain-relative frames, and QGC complex items (survey,
corridor scan: flatten them in QGroundControl first).

Coordinates: lat/lon are converted to local ENU about the plan's planned home position with
``pymap3d.geodetic2enu`` (WGS-84); heights are the items' relative altitudes (frames 3 and 6), or
AMSL altitude minus the home altitude (frames 0 and 5). The vehicle must arm at the planned home.
"""

from __future__ import annotations

import dataclasses
import json
import math
import os
from typing import Any

import pymap3d
import yaml
from pymavlink.dialects.v20 import ardupilotmega as mavlink

from offboard_fxt.errors import ConfigError
from offboard_fxt.fieldspec import default_of
from offboard_fxt.mission.fields import COORD_MAX_M, PLAN_SPEED, SAFETY, SEGMENTS
from offboard_fxt.mission.vehicles import named_vehicle

NAV_WAYPOINT = mavlink.MAV_CMD_NAV_WAYPOINT
NAV_LOITER_TIME = mavlink.MAV_CMD_NAV_LOITER_TIME
NAV_LAND = mavlink.MAV_CMD_NAV_LAND
NAV_TAKEOFF = mavlink.MAV_CMD_NAV_TAKEOFF
DO_CHANGE_SPEED = mavlink.MAV_CMD_DO_CHANGE_SPEED

IGNORED_COMMANDS: dict[int, str] = {
    getattr(mavlink, f"MAV_CMD_{name}"): name
    for name in (
        "NAV_ROI", "CONDITION_DELAY", "DO_SET_RELAY", "DO_REPEAT_RELAY", "DO_SET_SERVO",
        "DO_REPEAT_SERVO", "DO_SET_ROI_LOCATION", "DO_SET_ROI_NONE", "DO_SET_ROI",
        "DO_DIGICAM_CONFIGURE", "DO_DIGICAM_CONTROL", "DO_MOUNT_CONFIGURE", "DO_MOUNT_CONTROL",
        "DO_SET_CAM_TRIGG_DIST", "DO_SET_CAM_TRIGG_INTERVAL", "SET_CAMERA_MODE", "SET_CAMERA_ZOOM",
        "SET_CAMERA_FOCUS", "DO_GIMBAL_MANAGER_PITCHYAW", "DO_GIMBAL_MANAGER_CONFIGURE",
        "IMAGE_START_CAPTURE", "IMAGE_STOP_CAPTURE", "VIDEO_START_CAPTURE", "VIDEO_STOP_CAPTURE",
    )
}
"""Commands that do not move the vehicle: skipped with a warning."""

REFUSAL_HINTS: dict[int, str] = {
    mavlink.MAV_CMD_NAV_RETURN_TO_LAUNCH: "NAV_RETURN_TO_LAUNCH depends on autopilot parameters (RTL_RETURN_ALT, ...) the plan does "
    "not contain; put a waypoint above home and a NAV_LAND instead",
    mavlink.MAV_CMD_DO_JUMP: "DO_JUMP repeats items; unroll the loop in QGroundControl",
    mavlink.MAV_CMD_NAV_LOITER_UNLIM: "NAV_LOITER_UNLIM never ends; use NAV_LOITER_TIME",
    mavlink.MAV_CMD_NAV_LOITER_TURNS: "NAV_LOITER_TURNS is not supported; use a circle segment in a YAML mission",
}

IMPORT_FENCE_MARGIN_M = 5.0
"""Margin of an imported plan's geofence around every point the plan flies through (home
included), horizontally and above the highest point [m]."""

_REACH_M = COORD_MAX_M - IMPORT_FENCE_MARGIN_M
# every point within this of home keeps the geofence generated around it (its margin included)
# within the mission's coordinate range, so no error can name a field the plan does not have

IMPORT_FENCE_BELOW_M = 0.5
"""How far below the take-off ground the imported geofence reaches [m] (landing transients)."""

IMPORT_MAX_DEVIATION_M = 0.5
"""Largest distance of an imported waypoint path from the straight lines between its points [m]."""

DEFAULT_AIRFRAME = "x500"
"""Vehicle an imported plan names when none is given: the bundled x500-class airframe."""

_FLIGHT_GAINS_SOURCE = os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))),
                                    "examples", "missions", "paper_helix.yaml")


def vehicle_defaults(airframe: str = DEFAULT_AIRFRAME, base_dir: str = ".") -> dict:
    """The ``vehicle``, ``controller``, ``observer`` and ``loop`` sections an imported plan flies with.

    The vehicle is the one named (a bundled vehicle, ``offboard_fxt/examples/vehicles/NAME.yaml``;
    a vehicle file that ``offboard-fxt identify`` wrote; or a plant airframe YAML); the gains and
    the observer are ``auto`` (the rule of ``offboard_fxt.control.tuning.flight_gains`` for that
    vehicle, resolved at load); the loop section is the shipped missions' robust loop
    (``offboard_fxt/examples/missions/paper_helix.yaml``).

    Parameters
    ----------
    airframe : str
        Bundled vehicle name (``x500``), a vehicle file or a plant airframe YAML.
    base_dir : str
        Directory a relative path is resolved against.

    Returns
    -------
    dict
        ``{"vehicle": ..., "controller": ..., "observer": ..., "loop": ...}`` mission sections.

    Raises
    ------
    ConfigError
        If the vehicle cannot be found.
    """
    with open(_FLIGHT_GAINS_SOURCE, encoding="utf-8") as fh:
        shipped = yaml.safe_load(fh)
    key, value = named_vehicle(airframe, base_dir)
    vehicle = {key: value, "max_tilt_deg": shipped["vehicle"]["max_tilt_deg"]}
    return {
        "vehicle": vehicle,
        "controller": {"name": "fxt", "gains": "auto"},
        "observer": "auto",
        "loop": dict(shipped["loop"]),
    }


_REL_FRAMES = (mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT, mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT)
_AMSL_FRAMES = (mavlink.MAV_FRAME_GLOBAL, mavlink.MAV_FRAME_GLOBAL_INT)
_TERRAIN_FRAMES = (mavlink.MAV_FRAME_GLOBAL_TERRAIN_ALT, mavlink.MAV_FRAME_GLOBAL_TERRAIN_ALT_INT)


def command_name(cmd: int) -> str:
    """MAV_CMD name of ``cmd`` (pymavlink's table) without the ``MAV_CMD_`` prefix."""
    try:
        return mavlink.enums["MAV_CMD"][cmd].name.removeprefix("MAV_CMD_")
    except KeyError:
        return f"command {cmd}"


_WPL_COLUMNS = ("p1", "p2", "p3", "p4", "x (latitude)", "y (longitude)", "z (altitude)")


@dataclasses.dataclass
class _Item:
    where: str
    command: int
    frame: int
    params: list[float]  # 7 values, NaN for null
    wpl: bool = False

    def at(self, field: str | int) -> str:
        """Location of a field: JSON path in a .plan, line and column name in a WPL file."""
        if self.wpl:
            name = _WPL_COLUMNS[field] if isinstance(field, int) else field
            return f"{self.where}: {name}"
        return (
            f"{self.where}.params[{field}]" if isinstance(field, int) else f"{self.where}.{field}"
        )


@dataclasses.dataclass
class Conversion:
    """Result of a QGC import.

    Attributes
    ----------
    document : dict
        Mission file content (the YAML mapping).
    segment_where : list of str
        Source location (JSON path or line) of each produced segment.
    warnings : list of str
        One line per ignored item.
    home : tuple of 3 floats
        Planned home (lat [deg], lon [deg], alt [m AMSL]).
    """

    document: dict
    segment_where: list[str]
    warnings: list[str]
    home: tuple[float, float, float]


def sniff(path: str, text: str) -> bool:
    """True when ``path``/``text`` is a QGC plan or WPL file rather than a YAML mission."""
    ext = os.path.splitext(path)[1].lower()
    if ext in (".plan", ".waypoints", ".wpl"):
        return True
    head = text.lstrip()[:200]
    return head.startswith("QGC WPL") or ('"fileType"' in head and '"Plan"' in head)


def _num(x: Any) -> float:
    if x is None:
        return math.nan
    if isinstance(x, bool) or not isinstance(x, int | float):
        raise TypeError
    try:
        return float(x)
    except OverflowError:  # an integer beyond the float range
        return math.inf


def _parse_plan(path: str, text: str) -> tuple[tuple[float, float, float], list[_Item], dict]:
    try:
        doc = json.loads(text)
    except json.JSONDecodeError as exc:
        raise ConfigError(path, f"line {exc.lineno}", f"invalid JSON: {exc.msg}") from None
    except RecursionError:
        raise ConfigError(path, "", "invalid JSON: nested too deeply") from None
    if not isinstance(doc, dict) or doc.get("fileType") != "Plan":
        raise ConfigError(
            path,
            "fileType",
            f'expected a QGroundControl plan ("fileType": "Plan"), '
            f"found {_short(doc.get('fileType') if isinstance(doc, dict) else doc)}",
        )
    mission = doc.get("mission")
    if not isinstance(mission, dict):
        raise ConfigError(path, "mission", f"expected an object, found {_short(mission)}")
    home = mission.get("plannedHomePosition")
    try:
        if not isinstance(home, list) or len(home) != 3:
            raise TypeError
        h = tuple(_num(x) for x in home)
        if not all(math.isfinite(x) for x in h) or not (-90 <= h[0] <= 90 and -180 <= h[1] <= 180):
            raise TypeError
    except TypeError:
        raise ConfigError(
            path,
            "mission.plannedHomePosition",
            f"expected [lat deg, lon deg, alt m] with finite values, found {_short(home)}",
        ) from None
    items_raw = mission.get("items")
    if not isinstance(items_raw, list):
        raise ConfigError(path, "mission.items", f"expected a list, found {_short(items_raw)}")
    items = []
    for i, it in enumerate(items_raw):
        where = f"mission.items[{i}]"
        if not isinstance(it, dict):
            raise ConfigError(path, where, f"expected an object, found {_short(it)}")
        if it.get("type") != "SimpleItem":
            raise ConfigError(
                path,
                f"{where}.type",
                "expected SimpleItem (complex items such as "
                "surveys must be flattened in QGroundControl first), found "
                f"{_short(it.get('type'))}",
            )
        cmd, frame, params = it.get("command"), it.get("frame"), it.get("params")
        if isinstance(cmd, bool) or not isinstance(cmd, int):
            raise ConfigError(
                path, f"{where}.command", f"expected an integer MAV_CMD, found {_short(cmd)}"
            )
        if isinstance(frame, bool) or not isinstance(frame, int):
            raise ConfigError(
                path, f"{where}.frame", f"expected an integer MAV_FRAME, found {_short(frame)}"
            )
        try:
            if not isinstance(params, list) or len(params) != 7:
                raise TypeError
            p = [_num(x) for x in params]
        except TypeError:
            raise ConfigError(
                path,
                f"{where}.params",
                f"expected a list of 7 numbers or nulls, found {_short(params)}",
            ) from None
        if any(math.isinf(x) for x in p):
            raise ConfigError(
                path, f"{where}.params", f"expected finite numbers, found {_short(params)}"
            )
        items.append(_Item(where, cmd, frame, p))
    return h, items, mission


def _parse_wpl(path: str, text: str) -> tuple[tuple[float, float, float], list[_Item]]:
    lines = text.splitlines()
    if not lines or not lines[0].strip().startswith("QGC WPL 110"):
        raise ConfigError(
            path,
            "line 1",
            f"expected the header 'QGC WPL 110', found {_short(lines[0] if lines else '')}",
        )
    rows = []
    for n, line in enumerate(lines[1:], start=2):
        if not line.strip():
            continue
        f = line.split()
        if len(f) != 12:
            raise ConfigError(
                path,
                f"line {n}",
                f"expected 12 fields (seq current frame command p1..p4 "
                f"lat lon alt autocontinue), found {len(f)}",
            )
        try:
            ints = [int(f[i]) for i in (0, 1, 2, 3, 11)]
            nums = [float(x) for x in f[4:11]]
        except ValueError:
            raise ConfigError(
                path, f"line {n}", f"expected numbers, found {_short(line)}"
            ) from None
        if any(math.isinf(x) for x in nums):
            raise ConfigError(path, f"line {n}", f"expected finite numbers, found {_short(line)}")
        rows.append((n, ints, nums))
    if not rows:
        raise ConfigError(path, "line 2", "expected the home item (seq 0), found nothing")
    n0, ints0, nums0 = rows[0]
    home = (nums0[4], nums0[5], nums0[6])
    if (
        ints0[0] != 0
        or not all(math.isfinite(x) for x in home)
        or not (-90 <= home[0] <= 90 and -180 <= home[1] <= 180)
    ):
        raise ConfigError(
            path,
            f"line {n0}",
            "expected the home item first (seq 0 with finite lat, "
            f"lon, alt), found {_short(lines[n0 - 1])}",
        )
    items = [_Item(f"line {n}", ints[3], ints[2], nums, wpl=True) for n, ints, nums in rows[1:]]
    return home, items


def _default(kind: str, name: str) -> float:
    return default_of(SEGMENTS[kind], name)


def _short(x: Any) -> str:
    t = repr(x)
    return t if len(t) <= 40 else t[:37] + "..."


def convert(path: str, text: str, *, speed_m_s: float | None = None,
            sections: dict | None = None) -> Conversion:
    """Convert a QGC ``.plan`` or WPL file into a mission document: a pure function of the text.

    The document is the mission mapping (plain data, as a YAML mission would read) and
    :attr:`Conversion.segment_where` names the plan item of each segment, so the loader validates
    the document directly and its messages point at the items
    (:func:`offboard_fxt.mission.loader.mission_from_text`).

    Parameters
    ----------
    path : str
        File name (messages).
    text : str
        File content.
    speed_m_s : float, optional
        Horizontal speed [m/s] overriding the plan's ``hoverSpeed`` (default: hoverSpeed, else 1).
    sections : dict, optional
        The ``vehicle``, ``controller``, ``observer`` and ``loop`` sections the mission flies
        with (:func:`vehicle_defaults`); default none (the mission's defaults).

    Returns
    -------
    Conversion

    Raises
    ------
    ConfigError
        Malformed file or a command that cannot be flown safely.
    """
    plan_speed = None
    if text.lstrip().startswith("QGC WPL"):
        home, items = _parse_wpl(path, text)
    else:
        home, items, mission = _parse_plan(path, text)
        hs = mission.get("hoverSpeed")
        want = f"expected a speed {PLAN_SPEED.range_text()}"
        try:
            hs_v = _num(hs)
        except TypeError:
            raise ConfigError(path, "mission.hoverSpeed", f"{want}, found {_short(hs)}") from None
        # absent: the mission's default speed; given (and not overridden): it must be a speed
        if hs is not None and speed_m_s is None:
            if not (math.isfinite(hs_v) and PLAN_SPEED.in_range(hs_v)):
                raise ConfigError(path, "mission.hoverSpeed", f"{want}, found {_short(hs)} "
                                  "(or give --speed)")
            plan_speed = hs_v
    # the mission defaults: waypoint speed, take-off climb and landing descent speeds
    speed = speed_m_s or plan_speed or _default("waypoints", "speed_m_s")
    climb, descent = _default("takeoff", "speed_m_s"), _default("land", "speed_m_s")
    segs: list[dict] = []
    where: list[str] = []
    warnings: list[str] = []
    pos = [0.0, 0.0, 0.0]
    group: list[list[float]] = []
    group_where: list[str] = []
    airborne = False

    def flush():
        nonlocal group, group_where
        if not group:
            return
        if len(group) == 1:
            segs.append({"type": "goto", "point_m": group[0], "speed_m_s": speed})
        else:
            segs.append({"type": "waypoints", "points_m": group, "speed_m_s": speed,
                         "path": "smooth", "max_deviation_m": IMPORT_MAX_DEVIATION_M})
        where.append(
            group_where[0] if len(group_where) == 1 else f"{group_where[0]}..{group_where[-1]}"
        )
        group, group_where = [], []

    def local(it: _Item, need_latlon: bool = True) -> list[float]:
        lat, lon, alt = it.params[4], it.params[5], it.params[6]
        if it.frame in _TERRAIN_FRAMES:
            raise ConfigError(
                path,
                it.at("frame"),
                "expected a global frame with relative or "
                "AMSL altitude (0, 3, 5, 6), found a terrain frame "
                f"({it.frame}); terrain following is not supported",
            )
        if it.frame not in _REL_FRAMES + _AMSL_FRAMES:
            raise ConfigError(
                path,
                it.at("frame"),
                f"expected a global frame (0, 3, 5 or 6), found {it.frame}",
            )
        if not math.isfinite(alt):
            raise ConfigError(path, it.at(6), "expected an altitude [m], found null")
        z = alt if it.frame in _REL_FRAMES else alt - home[2]
        if not abs(z) <= _REACH_M:
            raise ConfigError(
                path, it.at(6), f"expected an altitude within {_REACH_M:g} m of home, found "
                f"{alt:g} m"
            )
        if not need_latlon:
            return [pos[0], pos[1], z]
        if not (math.isfinite(lat) and math.isfinite(lon)) or not (
            -90 <= lat <= 90 and -180 <= lon <= 180
        ):
            raise ConfigError(
                path,
                it.at(4),
                f"expected latitude and longitude [deg], found {_short(lat)}, {_short(lon)}",
            )
        e, n, _ = pymap3d.geodetic2enu(lat, lon, home[2], home[0], home[1], home[2])
        if not max(abs(e), abs(n)) <= _REACH_M:
            raise ConfigError(
                path,
                it.at(4),
                f"expected a point within {_REACH_M:g} m of home east and north, found "
                f"{lat:g}, {lon:g} ({e:.0f} m east, {n:.0f} m north)",
            )
        return [round(float(e), 3), round(float(n), 3), round(float(z), 3)]

    visited: list[list[float]] = [[0.0, 0.0, 0.0]]  # every point flown through, home included
    for it in items:
        visited.append(list(pos))
        name = command_name(it.command)
        if it.command == NAV_TAKEOFF:
            flush()
            h = local(it, need_latlon=False)[2]
            if not h > 0:
                raise ConfigError(
                    path,
                    it.at(6),
                    f"expected a takeoff altitude > 0 m above home, found {h:g}",
                )
            segs.append({"type": "takeoff", "height_m": round(h, 3), "speed_m_s": climb})
            where.append(it.where)
            pos[2] = h
            airborne = True
        elif it.command in (NAV_WAYPOINT, NAV_LOITER_TIME):
            if not airborne:
                raise ConfigError(
                    path,
                    it.where,
                    f"expected NAV_TAKEOFF before {name}, found {name} "
                    "first (a multicopter must take off before flying to a waypoint)",
                )
            p = local(it)
            if group and math.dist(p, group[-1]) < 1e-3 or (not group and math.dist(p, pos) < 1e-3):
                warnings.append(f"{path}: {it.where}: {name} repeats the previous point; merged")
            else:
                group.append(p)
                group_where.append(it.where)
            pos[:] = p
            hold = it.params[0] if math.isfinite(it.params[0]) else 0.0
            if not 0 <= hold <= 3600:
                raise ConfigError(
                    path, it.at(0), f"expected a hold time of 0 to 3600 s, found {hold:g}"
                )
            if it.command == NAV_LOITER_TIME or hold > 0:
                flush()
                if hold > 0:
                    segs.append({"type": "hold", "duration_s": hold})
                    where.append(it.where)
        elif it.command == NAV_LAND:
            flush()
            lat, lon = it.params[4], it.params[5]
            if math.isfinite(lat) and math.isfinite(lon) and (lat != 0 or lon != 0):
                if not (-90 <= lat <= 90 and -180 <= lon <= 180):
                    raise ConfigError(
                        path,
                        it.at(4),
                        f"expected latitude and longitude [deg], found {lat:g}, {lon:g}",
                    )
                e, n, _ = pymap3d.geodetic2enu(lat, lon, home[2], home[0], home[1], home[2])
                p = [round(float(e), 3), round(float(n), 3), pos[2]]
                if math.dist(p, pos) >= 1e-3:
                    segs.append({"type": "goto", "point_m": p, "speed_m_s": speed})
                    where.append(it.where)
                    pos[:] = p
            segs.append({"type": "land", "speed_m_s": descent})
            where.append(it.where)
            pos[2] = 0.0
            airborne = False
        elif it.command == DO_CHANGE_SPEED:
            kind, value = it.params[0], it.params[1]
            if not math.isfinite(value) or value == -1:
                continue
            if not PLAN_SPEED.in_range(value):
                raise ConfigError(
                    path,
                    it.at(1),
                    f"expected a speed {PLAN_SPEED.range_text()} (or -1 = no change), found "
                    f"{value:g}",
                )
            if kind in (0, 1) or not math.isfinite(kind):
                flush()
                speed = value
            elif kind == 2:
                climb = value
            elif kind == 3:
                descent = value
            else:
                raise ConfigError(path, it.at(0), f"expected a speed type 0..3, found {kind:g}")
        elif it.command in IGNORED_COMMANDS:
            warnings.append(f"{path}: {it.where}: {name} ignored (it does not move the vehicle)")
        else:
            hint = REFUSAL_HINTS.get(
                it.command, "it moves the vehicle in a way this importer cannot reproduce"
            )
            raise ConfigError(
                path,
                it.at("command"),
                f"expected one of NAV_TAKEOFF, NAV_WAYPOINT, "
                f"NAV_LOITER_TIME, NAV_LAND, DO_CHANGE_SPEED or a camera/gimbal command, "
                f"found {name} ({it.command}): {hint}",
            )
    flush()
    visited.append(list(pos))
    if not segs:
        raise ConfigError(
            path,
            "mission.items" if not text.lstrip().startswith("QGC") else "line 2",
            "expected at least one flyable item, found none",
        )
    doc = {
        "name": os.path.splitext(os.path.basename(path))[0],
        "description": f"Imported from {os.path.basename(path)}; home lat {home[0]:.7f}, "
        f"lon {home[1]:.7f}, alt {home[2]:.2f} m AMSL (the vehicle must arm there).",
        **(sections or {}),
        "frame": {"convention": "enu", "yaw": "fixed"},
        "safety": {"max_speed_m_s": default_of(SAFETY, "max_speed_m_s"),
                   "fault_action": default_of(SAFETY, "fault_action"),
                   "geofence": _fence_around(visited)},
        "segments": segs,
    }
    return Conversion(doc, where, warnings, home)


def _fence_around(points: list[list[float]]) -> dict:
    """Box geofence around ``points`` with :data:`IMPORT_FENCE_MARGIN_M` (and
    :data:`IMPORT_FENCE_BELOW_M` below the ground)."""
    lo = [min(p[k] for p in points) for k in range(3)]
    hi = [max(p[k] for p in points) for k in range(3)]
    m = IMPORT_FENCE_MARGIN_M
    return {
        "type": "box",
        "min_m": [round(lo[0] - m, 3), round(lo[1] - m, 3), -IMPORT_FENCE_BELOW_M],
        "max_m": [round(hi[0] + m, 3), round(hi[1] + m, 3), round(hi[2] + m, 3)],
    }


def to_yaml(conv: Conversion) -> str:
    """Mission YAML text of a conversion (with a header comment)."""
    head = (
        f"# {conv.document['description']}\n"
        "# vehicle: the one named at conversion (--airframe, default the bundled x500); gains: auto\n"
        "# derives the gains from it (`offboard-fxt mission check` prints them); for another vehicle\n"
        "# see the README, 'Flying your own vehicle' (offboard-fxt identify writes a vehicle file).\n"
    )
    return head + yaml.safe_dump(conv.document, sort_keys=False, default_flow_style=None, width=100)
