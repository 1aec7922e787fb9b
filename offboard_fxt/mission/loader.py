"""Load and validate a mission file into a :class:`~offboard_fxt.mission.model.Mission`.

One entry point, :func:`load_mission`: it reads the file, sniffs the format (YAML, or a
QGroundControl ``.plan`` / ``QGC WPL 110`` file, converted by the pure
:func:`offboard_fxt.mission.qgc.convert`), validates the document against the shipped JSON
Schema (:mod:`offboard_fxt.mission.validate`) and builds the mission. Every error is a
:class:`~offboard_fxt.errors.ConfigError` whose ``where`` is a :class:`~offboard_fxt.errors.Location`
(file, line, field path): ``FILE: line N: path.to.field: expected ..., found ...``. After the
schema, the checks that relate fields (thrust above weight, a ramp within its curve, distinct
waypoints, a geofence's corners) and the files a mission names (vehicle, airframe, CSV) are done
here; with ``check_limits`` the path is then built and checked against the limits (speed, tilt,
thrust, geofence); see :mod:`offboard_fxt.mission.check`.
"""

from __future__ import annotations

import csv
import dataclasses
import difflib
import io
import logging
import math
import os
from typing import Any

from offboard_fxt.control.config import ObserverParams, controller_entry, gain_class, make_gains
from offboard_fxt.control.vehicle import CONTROLLER_LOOP_KEYS, loop_from_values
from offboard_fxt.errors import ConfigError
from offboard_fxt.fieldspec import REQUIRED
from offboard_fxt.frames import ned_to_enu, yaw_ned_to_enu
from offboard_fxt.mission import fields as F
from offboard_fxt.mission import model as M
from offboard_fxt.mission.document import (
    AnchorLocations,
    Locations,
    Path,
    read_yaml_document,
)
from offboard_fxt.mission.validate import validate_document
from offboard_fxt.mission.vehicles import (
    VEHICLE_CHOICES,
    VEHICLE_FILE_KEYS,
    VEHICLES_DIR,
    bundled_names,
    bundled_vehicle,
    read_airframe,
    read_vehicle_file,
    resolve_airframe,
    vehicle_kind,
)
from offboard_fxt.safeyaml import read_text
from offboard_fxt.trajectory import segments as seg

_log = logging.getLogger(__name__)

MAX_CSV_BYTES = 50_000_000
"""Largest CSV trajectory a mission may name [bytes] (about a million samples)."""

__all__ = ["VEHICLES_DIR", "bundled_vehicle", "load_mission", "mission_from_document",
           "mission_from_text", "parse_mission_text", "resolve_airframe"]


class _Ctx:
    """The document being built and where its values came from."""

    def __init__(self, source: str, locs: Locations) -> None:
        self.file, self.locs = source, locs

    def fail(self, path: Path, message: str, *, key: bool = False):
        raise ConfigError(self.file, self.locs.at(path, key=key), message)


def _plain(spec, v):
    """A validated value as the dataclasses hold it (floats, tuples)."""
    if v is None:
        return None
    if spec.kind == "number":
        return float(v)
    if spec.kind in ("vec2", "vec3"):
        return tuple(float(x) for x in v)
    if spec.kind == "points":
        return tuple(tuple(float(x) for x in p) for p in v)
    return v


def _values(specs, sec: dict | None) -> dict[str, Any]:
    """Every field of a (schema-valid) section: the given value or the table's default."""
    sec = sec if isinstance(sec, dict) else {}
    return {s.name: _plain(s, sec[s.name]) if s.name in sec
            else (None if s.default is REQUIRED else s.default) for s in specs}


def _angle(values: dict, base: str, rate: bool = False) -> float | None:
    sfx = "_s" if rate else ""
    deg, rad = values.get(f"{base}_deg{sfx}"), values.get(f"{base}_rad{sfx}")
    if rad is not None:
        return float(rad)
    if deg is not None:
        return math.radians(deg)
    return None


# --------------------------------------------------------------------------- sections


def _vehicle(ctx: _Ctx, sec: dict | None, base_dir: str, override: str | None) -> M.VehicleConfig:
    sec = dict(sec or {})
    if override is not None:
        # the vehicle named on the command line replaces the mission's (its tilt limit stays)
        sec = {k: v for k, v in sec.items() if k == "max_tilt_deg"}
        if bundled_vehicle(override) is None and os.path.isfile(override):
            # by its content: a mission or any other YAML is refused, naming what it lacks
            sec[vehicle_kind(override)[0]] = os.path.abspath(override)
        else:
            sec["airframe"] = override
    vals = _values(F.VEHICLE, sec)
    if vals["airframe"] and vals["file"]:
        ctx.fail(("vehicle", "file"), "expected airframe or file, found both")
    merged: dict[str, Any] = {}
    airframe_path = None
    if vals["file"]:
        airframe_path = os.path.normpath(os.path.join(base_dir, vals["file"]))
        _exists(ctx, "file", vals["file"], airframe_path, override)
        merged.update(read_vehicle_file(airframe_path))
    elif vals["airframe"]:
        airframe_path = bundled_vehicle(vals["airframe"])
        if airframe_path is not None:
            merged.update(read_vehicle_file(airframe_path))
        else:
            airframe_path = resolve_airframe(vals["airframe"], base_dir)
            _exists(ctx, "airframe", vals["airframe"], airframe_path, override)
            merged.update(read_airframe(airframe_path))
    for key in VEHICLE_FILE_KEYS:
        if key in sec or key not in merged:
            merged[key] = vals[key]
    if merged["thrust_lag_s"] is None:
        merged["thrust_lag_s"] = 0.0
    if merged["thrust_max_n"] is None:
        merged["thrust_max_n"] = merged["mass_kg"] * merged["g_m_s2"] / merged["hover_thrust"]
    weight = merged["mass_kg"] * merged["g_m_s2"]
    if merged["thrust_max_n"] <= weight:
        ctx.fail(("vehicle", "thrust_max_n"),
                 f"expected more than the weight mass_kg * g_m_s2 = {weight:.3g} N, "
                 f"found {merged['thrust_max_n']:.3g} N")
    if merged["thrust_min_n"] is not None and merged["thrust_min_n"] >= weight:
        ctx.fail(("vehicle", "thrust_min_n"),
                 f"expected less than the weight mass_kg * g_m_s2 = {weight:.3g} N (the vehicle "
                 f"must be able to descend), found {merged['thrust_min_n']:.3g} N")
    return M.VehicleConfig(airframe_path=airframe_path, **merged)


def _exists(ctx: _Ctx, key: str, value: str, resolved: str, override: str | None) -> None:
    """A named vehicle or airframe file that is not there: the mission's line (or the flag)."""
    if os.path.exists(resolved):
        return
    if override is not None:
        raise ConfigError(ctx.file, "vehicle", f"{VEHICLE_CHOICES}, found {value!r} (given on "
                          "the command line)")
    near = difflib.get_close_matches(value, bundled_names(), n=1)
    hint = f"; did you mean {near[0]}?" if near else ""
    ctx.fail(("vehicle", key), f"{VEHICLE_CHOICES}, found {value!r} (no file {resolved}{hint})")


def _resolve_auto(ctx: _Ctx, controller: M.ControllerConfig, observer, vehicle: M.VehicleConfig,
                  loop: M.LoopConfig, gains_auto: bool, observer_auto: bool):
    """Fill ``gains: auto`` / ``observer: auto`` from the vehicle by the gain rule."""
    from offboard_fxt.control.bounds import theorem6_bound
    from offboard_fxt.control.config import FxtGains
    from offboard_fxt.control.tuning import DEFAULT_ATTITUDE_TAU_S
    from offboard_fxt.control.vehicle import derived_gains

    if not (gains_auto or observer_auto):
        return controller, observer
    if gains_auto and controller.name != "fxt":
        ctx.fail(("controller", "gains"),
                 f"expected explicit gains for controller {controller.name} (auto is the FxT "
                 f"gain rule), found auto")
    # with prediction on, the loop compensates the delay; without it the stated setpoint delay
    # is what the rule must leave room for
    delay = loop.setpoint_delay_s or 0.0
    att = vehicle.attitude_tau_s if vehicle.attitude_tau_s is not None else DEFAULT_ATTITUDE_TAU_S
    noise = vehicle.velocity_noise_m_s or 0.0
    pos_noise = vehicle.position_noise_m or 0.0
    fg = derived_gains(vehicle.thrust_lag_s, att, noise, vehicle.g_m_s2, loop, delay,
                       position_noise_m=pos_noise)
    gains = fg.gains if gains_auto else controller.gains
    obs = fg.observer if observer_auto else observer
    bound = theorem6_bound(gains, obs) if isinstance(gains, FxtGains) else math.nan
    derived = M.DerivedGains(gains_auto, observer_auto, vehicle.thrust_lag_s, att,
                             0.0 if loop.options.predict else delay, noise,
                             fg.omega_rad_s, fg.tau_eff_s, bound, pos_noise, fg.alpha,
                             fg.activity_deg, fg.velocity.velocity, fg.velocity.fuse_tau_s)
    return dataclasses.replace(controller, gains=gains, derived=derived), obs


def _controller(ctx: _Ctx, sec: dict | None) -> M.ControllerConfig:
    sec = sec or {}
    name = sec.get("name", F.CONTROLLER[0].default)
    gains = sec.get("gains")
    if gains == "auto":
        # resolved from the vehicle once it is known (_resolve_auto); the defaults hold a place
        return M.ControllerConfig(name=name, gains=make_gains(name, {}))
    try:
        return M.ControllerConfig(name=name, gains=make_gains(name, gains or {}))
    except (ValueError, TypeError) as exc:
        field, _, rest = str(exc).partition(": ")
        aliases = getattr(gain_class(name), "ALIASES", {})
        for key in gains or {}:
            if aliases.get(key, key) == field:  # the key as written (a field name or its alias)
                ctx.fail(("controller", "gains", key), rest.replace(" got ", " found "))
        ctx.fail(("controller", "gains"), str(exc))


def _loop(ctx: _Ctx, sec: dict | None, controller: str) -> M.LoopConfig:
    loop = loop_from_values(_values(F.LOOP, sec))
    if not controller_entry(controller).uses_loop and not loop.controller_ideal:
        on = [k for k in CONTROLLER_LOOP_KEYS
              if k in (sec or {}) and sec[k] != next(s.default for s in F.LOOP if s.name == k)]
        ctx.fail(("loop", on[0]) if on else ("loop",),
                 f"controller {controller} cannot use it (only the sliding-mode laws implement "
                 "the controller's loop options; takeoff_gate and setpoint_delay_s apply to "
                 "every controller)")
    return loop


def _observer(ctx: _Ctx, sec: dict | None) -> ObserverParams:
    try:
        return ObserverParams(**_values(F.observer_fields(), sec))
    except ValueError as exc:  # a relation between fields (k0 above k_max)
        ctx.fail(("observer",), str(exc))


def _frame(sec: dict | None) -> M.FrameConfig:
    vals = _values(F.FRAME, sec)
    yaw = _angle(vals, "yaw")
    if yaw is not None and vals["convention"] == "ned":
        yaw = yaw_ned_to_enu(yaw)
    rate = _angle(vals, "max_yaw_rate", rate=True)
    return M.FrameConfig(
        convention=vals["convention"],
        yaw_policy=vals["yaw"],
        yaw_rad=yaw,
        max_yaw_rate_rad_s=rate if rate is not None else math.radians(F.MAX_YAW_RATE_DEG_S),
    )


def _geofence(ctx: _Ctx, sec: dict, ned: bool):
    path = ("safety", "geofence")
    if sec["type"] == "box":
        vals = _values(F.GEOFENCE_BOX, sec)
        a, b = vals["min_m"], vals["max_m"]
        if ned:
            a, b = tuple(ned_to_enu(a)), tuple(ned_to_enu(b))
        lo = tuple(float(min(x, y)) for x, y in zip(a, b, strict=True))
        hi = tuple(float(max(x, y)) for x, y in zip(a, b, strict=True))
        if not ned and any(x > y for x, y in zip(a, b, strict=True)):
            ctx.fail(path + ("max_m",),
                     f"expected every coordinate >= min_m {list(a)}, found {list(b)}")
        return M.GeofenceBox(lo, hi)
    vals = _values(F.GEOFENCE_CYLINDER, sec)
    c = vals["centre_m"]
    if ned:
        c = (c[1], c[0])
    if vals["max_z_m"] <= vals["min_z_m"]:
        ctx.fail(path + ("max_z_m",),
                 f"expected more than min_z_m = {vals['min_z_m']:g} m, found {vals['max_z_m']:g}")
    return M.GeofenceCylinder(tuple(c), vals["radius_m"], vals["min_z_m"], vals["max_z_m"])


def _safety(ctx: _Ctx, sec: dict | None, ned: bool) -> M.SafetyConfig:
    vals = _values(F.SAFETY, sec)
    fence = _geofence(ctx, sec["geofence"], ned) if vals["geofence"] is not None else None
    return M.SafetyConfig(
        geofence=fence,
        max_tilt_deg=vals["max_tilt_deg"],
        max_speed_m_s=vals["max_speed_m_s"],
        max_position_error_m=vals["max_position_error_m"],
        telemetry_timeout_s=vals["telemetry_timeout_s"],
        fault_action=vals["fault_action"],
    )


# --------------------------------------------------------------------------- segments


def _read_csv(path: str, ned: bool):
    text = read_text(path, "CSV", max_bytes=MAX_CSV_BYTES)
    try:
        rows = list(csv.reader(io.StringIO(text, newline="")))
    except csv.Error as exc:
        raise ConfigError(path, "", f"not a readable CSV text file ({exc})") from None
    if not rows:
        raise ConfigError(
            path,
            "line 1",
            "expected a header t_s,x_m,y_m,z_m[,yaw_rad|yaw_deg], found an empty file",
        )
    header = [h.strip() for h in rows[0]]
    allowed = (
        ["t_s", "x_m", "y_m", "z_m"],
        ["t_s", "x_m", "y_m", "z_m", "yaw_rad"],
        ["t_s", "x_m", "y_m", "z_m", "yaw_deg"],
    )
    if header not in allowed:
        raise ConfigError(
            path,
            "line 1",
            "expected the header t_s,x_m,y_m,z_m[,yaw_rad|yaw_deg], "
            f"found {','.join(header)[:60]!r}",
        )
    t, pts, yaw = [], [], []
    for n, row in enumerate(rows[1:], start=2):
        if not row or all(not c.strip() for c in row):
            continue
        if len(row) != len(header):
            raise ConfigError(
                path, f"line {n}", f"expected {len(header)} columns, found {len(row)}"
            )
        try:
            vals = [float(c) for c in row]
        except ValueError:
            raise ConfigError(
                path, f"line {n}", f"expected numbers, found {','.join(row)[:60]!r}"
            ) from None
        if not all(math.isfinite(v) for v in vals):
            raise ConfigError(
                path, f"line {n}", f"expected finite numbers, found {','.join(row)[:60]!r}"
            )
        if t and vals[0] <= t[-1]:
            raise ConfigError(
                path,
                f"line {n}",
                f"t_s: expected a time > {t[-1]:g} s (strictly increasing), found {vals[0]:g}",
            )
        t.append(vals[0])
        p = tuple(vals[1:4])
        pts.append(tuple(float(x) for x in (ned_to_enu(p) if ned else p)))
        if len(header) == 5:
            y = vals[4] if header[4] == "yaw_rad" else math.radians(vals[4])
            yaw.append(yaw_ned_to_enu(y) if ned else y)
    if len(t) < 2:
        raise ConfigError(path, "", f"expected at least 2 samples, found {len(t)}")
    if yaw:
        import numpy as np

        yaw = [float(v) for v in np.unwrap(yaw)]
    return tuple(t), tuple(pts), (tuple(yaw) if yaw else None)


def _segment(ctx: _Ctx, sec: dict, i: int, line: int, base_dir: str, ned: bool) -> seg.SegmentBase:
    path: Path = ("segments", i)
    kind = sec["type"]
    v = _values(F.SEGMENTS[kind], sec)

    def P(x):  # file position -> ENU
        return tuple(float(c) for c in (ned_to_enu(x) if ned else x))

    common: dict[str, Any] = {"line": line, "yaw": v["yaw"]}
    yaw = _angle(v, "yaw")
    if yaw is not None:
        common["yaw_rad"] = yaw_ned_to_enu(yaw) if ned else yaw
    if v["yaw"] == "csv" and kind != "csv":
        ctx.fail(path + ("yaw",),
                 "expected fixed, follow or keep (csv is only for csv segments), found 'csv'")
    if kind == "takeoff":
        return seg.Takeoff(height_m=v["height_m"], speed_m_s=v["speed_m_s"], **common)
    if kind == "hold":
        return seg.Hold(duration_s=v["duration_s"], **common)
    if kind == "land":
        return seg.Land(height_m=v["height_m"], speed_m_s=v["speed_m_s"],
                        ground_search_m=v["ground_search_m"], **common)
    speed = None if v.get("duration_s") is not None else v.get("speed_m_s")
    if kind == "goto":
        return seg.Goto(
            point_enu_m=P(v["point_m"]), speed_m_s=speed, duration_s=v["duration_s"], **common
        )
    if kind == "waypoints":
        pts = tuple(P(p) for p in v["points_m"])
        for k in range(1, len(pts)):
            if math.dist(pts[k], pts[k - 1]) < 1e-3:
                ctx.fail(path + ("points_m", k), "expected a point different from the "
                         f"previous one, found the same point {list(v['points_m'][k])}")
        return seg.Waypoints(
            points_enu_m=pts, speed_m_s=speed, duration_s=v["duration_s"], path=v["path"],
            max_deviation_m=v["max_deviation_m"], **common
        )
    if kind == "csv":
        cpath = os.path.normpath(os.path.join(base_dir, v["file"]))
        t, pts, yaws = _read_csv(cpath, ned)
        if v["yaw"] == "csv" and yaws is None:
            ctx.fail(path + ("yaw",),
                     f"expected a yaw_rad or yaw_deg column in {cpath} for yaw: csv, found none")
        return seg.CsvPath(path=cpath, times_s=t, points_enu_m=pts, yaw_samples_rad=yaws,
                           entry_speed_m_s=v["entry_speed_m_s"], **common)
    # curves
    if 2 * v["ramp_s"] > v["duration_s"]:
        ctx.fail(path + ("ramp_s",),
                 f"expected at most duration_s / 2 = {v['duration_s'] / 2:g} "
                 f"s (one ramp in, one out), found {v['ramp_s']:g}")
    rate = _angle(v, "angular_rate", rate=True)
    start = _angle(v, "start_angle") or 0.0
    if ned:  # headings: clockwise from north -> counter-clockwise from east
        rate, start = -rate, math.pi / 2 - start
    curve = dict(
        centre_enu_m=P(v["centre_m"]),
        angular_rate_rad_s=rate,
        start_angle_rad=start,
        duration_s=v["duration_s"],
        ramp_s=v["ramp_s"],
        entry_speed_m_s=v["entry_speed_m_s"],
    )
    if kind == "figure8":
        rot = _angle(v, "rotation") or 0.0
        ax, ay = v["half_width_m"]
        if ned:
            # NED -> ENU swaps axes: a reflection, i.e. a rotation plus a mirrored lobe
            rot, ay, curve["angular_rate_rad_s"], curve["start_angle_rad"] = (
                math.pi / 2 - rot,
                -ay,
                -rate,
                -(math.pi / 2 - start),
            )
        return seg.Figure8(half_width_m=(ax, ay), rotation_rad=rot, **curve, **common)
    if kind == "helix":
        return seg.Helix(
            radius_m=v["radius_m"], climb_rate_m_s=v["climb_rate_m_s"], **curve, **common
        )
    return seg.Circle(radius_m=v["radius_m"], climb_rate_m_s=0.0, **curve, **common)


# --------------------------------------------------------------------------- entry points


def mission_from_document(doc: dict, locs: Locations, source: str, *, base_dir: str | None = None,
                          vehicle_override: str | None = None) -> M.Mission:
    """Validate a mission document (plain data) and build the Mission (no limit checks).

    Parameters
    ----------
    doc : dict
        The mission mapping (as read from YAML or converted from a QGC plan).
    locs : Locations
        Where each value came from (lines of a YAML file, items of a plan).
    source : str
        File name used in messages.
    base_dir : str, optional
        Directory relative paths (vehicle, airframe, csv) are resolved against (default: that
        of ``source``).
    vehicle_override : str, optional
        A bundled vehicle name, a vehicle file or a plant airframe file that replaces the
        mission's vehicle section (its ``max_tilt_deg`` stays); ``gains: auto`` then follows it.

    Returns
    -------
    Mission

    Raises
    ------
    ConfigError
        On any invalid content, naming the location and field.
    """
    base_dir = base_dir if base_dir is not None else os.path.dirname(os.path.abspath(source))
    validate_document(doc, locs)
    ctx = _Ctx(source, locs)
    vehicle = _vehicle(ctx, doc.get("vehicle"), base_dir, vehicle_override)
    controller = _controller(ctx, doc.get("controller"))
    observer_auto = doc.get("observer") == "auto"
    observer = _observer(ctx, None if observer_auto else doc.get("observer"))
    loop = _loop(ctx, doc.get("loop"), controller.name)
    sec = doc.get("loop")
    loop = loop.with_vehicle_noise(vehicle.velocity_noise_m_s, vehicle.position_noise_m,
                                   isinstance(sec, dict) and "velocity_fuse_tau_s" in sec)
    gains_auto = (doc.get("controller") or {}).get("gains") == "auto"
    controller, observer = _resolve_auto(ctx, controller, observer, vehicle, loop, gains_auto,
                                         observer_auto)
    frame = _frame(doc.get("frame"))
    ned = frame.convention == "ned"
    safety = _safety(ctx, doc.get("safety"), ned)
    # a segment's line in its source (0 for a plan item, which has none)
    lines = [locs.at(("segments", i)).line or 0 for i in range(len(doc["segments"]))]
    segs = tuple(_segment(ctx, s, i, lines[i], base_dir, ned)
                 for i, s in enumerate(doc["segments"]))
    where = tuple(str(dataclasses.replace(locs.at(("segments", i)), path=f"segments[{i}] ({s.kind})"))
                  for i, s in enumerate(segs))
    name = doc.get("name") or os.path.splitext(os.path.basename(source))[0]
    return M.Mission(vehicle=vehicle, controller=controller, observer=observer, frame=frame,
                     safety=safety, segments=segs, source_path=source, name=name,
                     description=doc.get("description") or "", segment_where=where, loop=loop)


def parse_mission_text(text: str, source: str, *, base_dir: str | None = None,
                       vehicle_override: str | None = None) -> M.Mission:
    """Validate mission YAML ``text`` (schema only, no limit checks) into a Mission.

    See :func:`mission_from_document` for the parameters.

    Raises
    ------
    ConfigError
        On any invalid content, naming the line and field.
    """
    doc, locs = read_yaml_document(text, source)
    return mission_from_document(doc, locs, source, base_dir=base_dir,
                                 vehicle_override=vehicle_override)


def mission_from_text(path: str, text: str, *, speed_m_s: float | None = None, warn=None,
                      vehicle: str | None = None) -> M.Mission:
    """A Mission from file content of any supported format (no limit checks).

    A QGroundControl plan or WPL file (:func:`offboard_fxt.mission.qgc.sniff`) is converted by
    :func:`offboard_fxt.mission.qgc.convert` (flying ``vehicle``, default the bundled x500); its
    errors and its segments name the plan items. Anything else is mission YAML.

    Parameters
    ----------
    path, text : str
        File name and content.
    speed_m_s : float, optional
        Horizontal speed [m/s] of an imported plan (default: its hoverSpeed, else 1).
    warn : callable, optional
        Receives one line per QGC item that was ignored (default: ``warnings.warn``).
    vehicle : str, optional
        Fly this vehicle instead of the mission's (see :func:`mission_from_document`).
    """
    from offboard_fxt.mission import qgc

    if not qgc.sniff(path, text):
        return parse_mission_text(text, path, vehicle_override=vehicle)
    if warn is None:
        import warnings

        def warn(line):
            warnings.warn(line, UserWarning, stacklevel=3)

    conv = qgc.convert(path, text, speed_m_s=speed_m_s,
                       sections=qgc.vehicle_defaults(vehicle or qgc.DEFAULT_AIRFRAME))
    _log.debug("%s: %d segments from the QGC items, home %s, %d warnings", path,
               len(conv.segment_where), conv.home, len(conv.warnings))
    for w in conv.warnings:
        warn(w)
    m = mission_from_document(conv.document, AnchorLocations(path, conv.segment_where), path)
    return dataclasses.replace(m, segment_where=tuple(conv.segment_where))


def load_mission(path: str, *, check_limits: bool = True, warn=None,
                 vehicle: str | None = None, speed_m_s: float | None = None) -> M.Mission:
    """Load a mission file: YAML, or a QGroundControl ``.plan`` / ``QGC WPL 110`` file.

    Parameters
    ----------
    path : str
        File to read. ``.plan`` and WPL files are converted first (see ``offboard_fxt.mission.qgc``).
    check_limits : bool
        Also build the path and refuse it when it exceeds a limit (speed, tilt, thrust) or leaves
        the geofence (default True).
    warn : callable, optional
        Receives one line per QGC item that was ignored (default: ``warnings.warn``).
    vehicle : str, optional
        Fly this vehicle instead of the mission's (see :func:`mission_from_document`).
    speed_m_s : float, optional
        Horizontal speed of an imported plan [m/s].

    Returns
    -------
    Mission

    Raises
    ------
    ConfigError
        One line naming the file, the line or JSON path, the field, expected and found.
    """
    mission = mission_from_text(path, _read_text(path), speed_m_s=speed_m_s, warn=warn,
                                vehicle=vehicle)
    if check_limits:
        from offboard_fxt.mission.check import raise_on_violation, summarize

        raise_on_violation(summarize(mission))
    return mission


def _read_text(path: str) -> str:
    """Text of a mission file, bounded in size (:func:`offboard_fxt.safeyaml.read_text`)."""
    return read_text(path)
