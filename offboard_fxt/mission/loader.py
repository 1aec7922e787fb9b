"""Load and validate a mission file (YAML) into a :class:`~offboard_fxt.mission.schema.Mission`.

The YAML is composed into nodes (``yaml.compose``) so every error names the line. Every error is
a :class:`~offboard_fxt.errors.ConfigError`: ``FILE: line N: path.to.field: expected ..., found
...``. After the schema checks the path is built and checked against the limits (speed, tilt,
thrust, geofence); see :mod:`offboard_fxt.mission.check`.
"""

from __future__ import annotations

import csv
import difflib
import importlib.util
import math
import os
from dataclasses import dataclass
from typing import Any

import yaml

from offboard_fxt.control.config import (
    CONTROLLER_NAMES,
    LoopOptions,
    ObserverParams,
    make_gains,
)
from offboard_fxt.errors import ConfigError
from offboard_fxt.frames import ned_to_enu, yaw_ned_to_enu
from offboard_fxt.mission import schema as S
from offboard_fxt.trajectory import segments as seg

_AIRFRAME_KEYS = ("mass_kg", "g_m_s2", "hover_thrust", "thrust_max_n", "max_tilt_deg")


def _finite(v: Any) -> bool:
    """True for a finite int/float (not bool); integers too large for a float are not finite."""
    if isinstance(v, bool) or not isinstance(v, int | float):
        return False
    try:
        return math.isfinite(float(v))
    except OverflowError:
        return False


def _found(node: yaml.Node, value: Any = None) -> str:
    if isinstance(node, yaml.MappingNode):
        return "a mapping"
    if isinstance(node, yaml.SequenceNode):
        return f"a list of {len(node.value)} item(s)"
    text = repr(value)
    return text if len(text) <= 40 else text[:37] + "..."


@dataclass
class _Ctx:
    file: str
    loader: yaml.SafeLoader
    line_offset: int = 0

    def where(self, node: yaml.Node | None, path: str) -> str:
        if node is None:
            return path
        line = node.start_mark.line + 1 + self.line_offset
        return f"line {line}: {path}" if path else f"line {line}"

    def fail(self, node: yaml.Node | None, path: str, message: str) -> None:
        raise ConfigError(self.file, self.where(node, path), message)

    def scalar(self, node: yaml.Node) -> Any:
        return self.loader.construct_object(node, deep=True)

    def mapping(self, node: yaml.Node, path: str, what: str = "a mapping") -> dict:
        """``{key: (key_node, value_node)}`` of a mapping node (duplicates refused)."""
        if not isinstance(node, yaml.MappingNode):
            self.fail(node, path, f"expected {what}, found {_found(node, self._safe(node))}")
        out: dict[str, tuple[yaml.Node, yaml.Node]] = {}
        for k, v in node.value:
            key = self._safe(k) if isinstance(k, yaml.ScalarNode) else None
            kp = f"{path}.{key}" if path else str(key)
            if not isinstance(key, str):
                self.fail(
                    k,
                    path or "(top level)",
                    f"expected field names (strings), found {_found(k, key)}",
                )
            if key in out:
                self.fail(k, kp, "duplicate field (given twice)")
            out[key] = (k, v)
        return out

    def _safe(self, node: yaml.Node) -> Any:
        if isinstance(node, yaml.ScalarNode):
            try:
                return self.scalar(node)
            except yaml.YAMLError:
                return node.value
        return None


def _number(ctx: _Ctx, spec: S.FieldSpec, node: yaml.Node, path: str) -> float:
    v = ctx._safe(node) if isinstance(node, yaml.ScalarNode) else None
    if isinstance(v, str) and node.style is None:
        try:  # YAML 1.1 reads 1e3 (no dot) as a string; accept it as the number it is
            v = float(v)
        except ValueError:
            pass
    if isinstance(v, bool) or not isinstance(v, int | float):
        ctx.fail(node, path, f"expected {spec.expected()}, found {_found(node, v)}")
    if not _finite(v):
        ctx.fail(node, path, f"expected {spec.expected()}, found {_found(node, v)}")
    x = float(v)
    bad = False
    bad = bad or (spec.minimum is not None and x < spec.minimum)
    bad = bad or (spec.maximum is not None and x > spec.maximum)
    bad = bad or (spec.exclusive_minimum is not None and x <= spec.exclusive_minimum)
    bad = bad or (spec.exclusive_maximum is not None and x >= spec.exclusive_maximum)
    bad = bad or (spec.nonzero and x == 0.0)
    if bad:
        ctx.fail(node, path, f"expected {spec.expected()}, found {_found(node, v)}")
    return x


def _vector(ctx: _Ctx, spec: S.FieldSpec, node: yaml.Node, path: str, n: int) -> tuple:
    if not isinstance(node, yaml.SequenceNode) or len(node.value) != n:
        ctx.fail(node, path, f"expected {spec.expected()}, found {_found(node, ctx._safe(node))}")
    elem = S.FieldSpec(
        spec.name,
        "number",
        spec.unit,
        exclusive_minimum=spec.exclusive_minimum,
        minimum=spec.minimum,
        maximum=spec.maximum,
    )
    return tuple(_number(ctx, elem, c, f"{path}[{i}]") for i, c in enumerate(node.value))


def _value(ctx: _Ctx, spec: S.FieldSpec, node: yaml.Node, path: str) -> Any:
    if spec.kind == "number":
        return _number(ctx, spec, node, path)
    if spec.kind == "boolean":
        v = ctx._safe(node) if isinstance(node, yaml.ScalarNode) else None
        if not isinstance(v, bool):
            ctx.fail(node, path, f"expected {spec.expected()}, found {_found(node, v)}")
        return v
    if spec.kind in ("string", "enum"):
        v = ctx._safe(node) if isinstance(node, yaml.ScalarNode) else None
        if not isinstance(v, str) or (spec.kind == "enum" and v not in (spec.enum or ())):
            ctx.fail(node, path, f"expected {spec.expected()}, found {_found(node, v)}")
        return v
    if spec.kind == "vec2":
        return _vector(ctx, spec, node, path, 2)
    if spec.kind == "vec3":
        return _vector(ctx, spec, node, path, 3)
    if spec.kind == "points":
        if not isinstance(node, yaml.SequenceNode) or not node.value:
            ctx.fail(
                node,
                path,
                f"expected {spec.expected()} (at least one), found {_found(node, ctx._safe(node))}",
            )
        return tuple(_vector(ctx, spec, c, f"{path}[{i}]", 3) for i, c in enumerate(node.value))
    if spec.kind in ("mapping", "geofence"):
        if spec.name == "segments" or (spec.name in ("gains", "observer") and _is_auto(node)):
            return node
        ctx.mapping(node, path)
        return node
    raise AssertionError(spec.kind)  # pragma: no cover


def _section(ctx: _Ctx, node: yaml.Node | None, path: str, specs, parent: yaml.Node | None = None):
    """Validate a mapping against ``specs``; returns ``(values, key_nodes)`` (absent -> default)."""
    items = {} if node is None else ctx.mapping(node, path)
    by_name = {s.name: s for s in specs}
    for key, (knode, _) in items.items():
        if key not in by_name:
            near = difflib.get_close_matches(key, list(by_name), n=1)
            hint = f" (did you mean {near[0]}?)" if near else ""
            ctx.fail(
                knode,
                f"{path}.{key}" if path else key,
                f"unknown field{hint}; expected one of {', '.join(sorted(by_name))}",
            )
    values: dict[str, Any] = {}
    groups: dict[str, str] = {}
    for s in specs:
        fp = f"{path}.{s.name}" if path else s.name
        if s.name in items:
            knode, vnode = items[s.name]
            if s.group:
                if s.group in groups:
                    ctx.fail(
                        knode,
                        fp,
                        f"expected at most one of {groups[s.group]} and {s.name}, found both",
                    )
                groups[s.group] = s.name
            values[s.name] = _value(ctx, s, vnode, fp)
        elif s.default is S.REQUIRED and not (s.group and _group_given(specs, s.group, items)):
            if s.group:
                alts = " or ".join(x.name for x in specs if x.group == s.group)
                ctx.fail(
                    node if node is not None else parent,
                    fp.rsplit(".", 1)[0] + "." + alts,
                    f"missing required field: expected {alts}, found neither",
                )
            ctx.fail(
                node if node is not None else parent,
                fp,
                f"missing required field: expected {s.expected()}, found nothing",
            )
        else:
            values[s.name] = None if s.default is S.REQUIRED else s.default
    return values, items


def _group_given(specs, group: str, items: dict) -> bool:
    return any(s.group == group and s.name in items for s in specs)


def _angle(values: dict, base: str, rate: bool = False) -> float | None:
    sfx = "_s" if rate else ""
    deg, rad = values.get(f"{base}_deg{sfx}"), values.get(f"{base}_rad{sfx}")
    if rad is not None:
        return float(rad)
    if deg is not None:
        return math.radians(deg)
    return None


# --------------------------------------------------------------------------- sections


def resolve_airframe(value: str, base_dir: str) -> str:
    """Path of an airframe file named in a mission.

    Parameters
    ----------
    value : str
        A path (relative to the mission's directory) or the bare name of a bundled airframe
        (``x500``: ``sitl_plant/airframes/x500.yaml`` of this installation).
    base_dir : str
        Directory of the mission file.

    Returns
    -------
    str
        Normalised path (it may not exist; reading it reports that).
    """
    if os.sep not in value and "/" not in value and not value.endswith((".yaml", ".yml")):
        # find_spec locates the package without importing it: the mission layer reads the
        # plant's data files, never its code.
        spec = importlib.util.find_spec("sitl_plant")
        for loc in (spec.submodule_search_locations or []) if spec else []:
            cand = os.path.join(loc, "airframes", value + ".yaml")
            if os.path.exists(cand):
                return cand
    return os.path.normpath(os.path.join(base_dir, value))


def _read_yaml(path: str, what: str):
    """Parsed YAML of ``path``; unreadable or invalid files are a ConfigError naming the line."""
    try:
        with open(path, encoding="utf-8") as fh:
            return yaml.safe_load(fh)
    except OSError as exc:
        raise ConfigError(path, "", f"cannot read the {what} file ({exc.strerror})") from None
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f"line {mark.line + 1}" if mark else ""
        raise ConfigError(path, where, f"invalid YAML ({getattr(exc, 'problem', exc)})") from None


def _read_airframe(path: str) -> dict:
    data = _read_yaml(path, "airframe")
    if not isinstance(data, dict):
        raise ConfigError(
            path, "", f"expected a mapping of airframe fields, found {type(data).__name__}"
        )
    out = {}
    for key in _AIRFRAME_KEYS:
        if key in data:
            spec = next(s for s in S.VEHICLE if s.name == key)
            v = data[key]
            ok = _finite(v)
            ok = ok and (spec.exclusive_minimum is None or v > spec.exclusive_minimum)
            ok = ok and (spec.maximum is None or v <= spec.maximum)
            ok = ok and (spec.exclusive_maximum is None or v < spec.exclusive_maximum)
            if not ok:
                raise ConfigError(path, key, f"expected {spec.expected()}, found {v!r}")
            out[key] = float(v)
    taus = [data[k] for k in ("motor_tau_up_s", "motor_tau_down_s") if k in data]
    if taus and all(_finite(t) and 0 <= t <= 1.0 for t in taus):
        # the plant's motor time constants are the thrust lag the loop should model
        out["thrust_lag_s"] = float(sum(taus) / len(taus))
    for key in ("attitude_tau_s", "velocity_noise_m_s"):
        if key in data and _finite(data[key]) and data[key] >= 0:
            out[key] = float(data[key])
    est = data.get("estimate")
    noise = est.get("vel_noise_std_m_s") if isinstance(est, dict) else None
    if "velocity_noise_m_s" not in out and isinstance(noise, list) and noise and all(_finite(n) for n in noise):
        # the plant's reporting model states the velocity noise the loop will see
        out["velocity_noise_m_s"] = float(max(noise))
    return out


VEHICLES_DIR = os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))),
                            "examples", "vehicles")
"""Controller-side data of the bundled vehicles (``NAME.yaml``, the format ``identify`` writes)."""

_VEHICLE_FILE_KEYS = _AIRFRAME_KEYS + ("thrust_lag_s", "attitude_tau_s", "velocity_noise_m_s")


def bundled_vehicle(name: str) -> str | None:
    """Path of the bundled vehicle file ``examples/vehicles/NAME.yaml``, or None."""
    if os.sep in name or "/" in name or name.endswith((".yaml", ".yml")):
        return None
    cand = os.path.join(VEHICLES_DIR, name + ".yaml")
    return cand if os.path.isfile(cand) else None


def _read_vehicle_file(path: str) -> dict:
    """The ``vehicle:`` section of a vehicle file (``identify`` output or a bundled vehicle)."""
    data = _read_yaml(path, "vehicle")
    sec = data.get("vehicle") if isinstance(data, dict) else None
    if not isinstance(sec, dict):
        raise ConfigError(path, "vehicle", "expected a vehicle file with a vehicle: mapping "
                          "(as offboard-fxt identify writes), found none")
    out = {}
    for key in _VEHICLE_FILE_KEYS:
        if key not in sec:
            continue
        spec = next(s for s in S.VEHICLE if s.name == key)
        v = sec[key]
        ok = _finite(v) and not isinstance(v, bool)
        ok = ok and (spec.exclusive_minimum is None or v > spec.exclusive_minimum)
        ok = ok and (spec.minimum is None or v >= spec.minimum)
        ok = ok and (spec.maximum is None or v <= spec.maximum)
        ok = ok and (spec.exclusive_maximum is None or v < spec.exclusive_maximum)
        if not ok:
            raise ConfigError(path, f"vehicle.{key}", f"expected {spec.expected()}, found {v!r}")
        out[key] = float(v)
    return out


def _vehicle(ctx: _Ctx, node, base_dir: str, override: str | None = None) -> S.VehicleConfig:
    vals, items = _section(ctx, node, "vehicle", S.VEHICLE)
    if override is not None:
        # the vehicle named on the command line replaces the mission's (its tilt limit stays)
        items = {k: v for k, v in items.items() if k == "max_tilt_deg"}
        vals = {s.name: (vals[s.name] if s.name in items else s.default) for s in S.VEHICLE}
        if bundled_vehicle(override) is None and os.path.isfile(override):
            with open(override, encoding="utf-8") as fh:
                head = yaml.safe_load(fh)
            key = "file" if isinstance(head, dict) and isinstance(head.get("vehicle"), dict) else "airframe"
            vals[key] = os.path.abspath(override)
        else:
            vals["airframe"] = override
    if vals["airframe"] and vals["file"]:
        ctx.fail(items["file"][1], "vehicle.file", "expected airframe or file, found both")
    merged: dict[str, Any] = {}
    airframe_path = None
    if vals["file"]:
        airframe_path = os.path.normpath(os.path.join(base_dir, vals["file"]))
        merged.update(_read_vehicle_file(airframe_path))
    elif vals["airframe"]:
        airframe_path = bundled_vehicle(vals["airframe"])
        if airframe_path is not None:
            merged.update(_read_vehicle_file(airframe_path))
        else:
            airframe_path = resolve_airframe(vals["airframe"], base_dir)
            if not os.path.exists(airframe_path):
                name = vals["airframe"]
                known = sorted(os.path.splitext(f)[0] for f in os.listdir(VEHICLES_DIR)
                               if f.endswith(".yaml"))
                close = difflib.get_close_matches(name, known, n=1)
                hint = f" (did you mean {close[0]}?)" if close else ""
                anode = items["airframe"][1] if "airframe" in items else node
                ctx.fail(anode, "vehicle.airframe",
                         f"expected a bundled vehicle ({', '.join(known)}) or an airframe file, "
                         f"found {name!r}: no such file {airframe_path}{hint}")
            merged.update(_read_airframe(airframe_path))
    for key in _AIRFRAME_KEYS:
        if key in items or key not in merged:
            merged[key] = vals[key]
    for key in ("thrust_lag_s", "attitude_tau_s", "velocity_noise_m_s"):
        if key in items or key not in merged:
            merged[key] = vals[key]
    if merged["thrust_lag_s"] is None:
        merged["thrust_lag_s"] = 0.0
    if merged["thrust_max_n"] is None:
        merged["thrust_max_n"] = merged["mass_kg"] * merged["g_m_s2"] / merged["hover_thrust"]
    weight = merged["mass_kg"] * merged["g_m_s2"]
    if merged["thrust_max_n"] <= weight:
        knode = items["thrust_max_n"][1] if "thrust_max_n" in items else node
        ctx.fail(
            knode,
            "vehicle.thrust_max_n",
            f"expected more than the weight mass_kg * g_m_s2 = {weight:.3g} N, "
            f"found {merged['thrust_max_n']:.3g} N",
        )
    return S.VehicleConfig(airframe_path=airframe_path, **merged)


def _is_auto(node) -> bool:
    return isinstance(node, yaml.ScalarNode) and node.value == "auto"


def _resolve_auto(ctx: _Ctx, controller: S.ControllerConfig, observer, vehicle: S.VehicleConfig,
                  loop: S.LoopConfig, gains_auto: bool, observer_auto: bool, cnode):
    """Fill ``gains: auto`` / ``observer: auto`` from the vehicle by the gain rule."""
    import dataclasses

    from offboard_fxt.control.bounds import theorem6_bound
    from offboard_fxt.control.config import FxtGains
    from offboard_fxt.control.tuning import DEFAULT_ATTITUDE_TAU_S, flight_gains

    if not (gains_auto or observer_auto):
        return controller, observer
    if gains_auto and controller.name != "fxt":
        ctx.fail(cnode, "controller.gains",
                 f"expected explicit gains for controller {controller.name} (auto is the FxT "
                 f"gain rule), found auto")
    # with prediction on, the loop compensates the delay; without it the stated setpoint delay
    # is what the rule must leave room for
    delay = 0.0 if loop.options.predict else (loop.setpoint_delay_s or 0.0)
    att = vehicle.attitude_tau_s if vehicle.attitude_tau_s is not None else DEFAULT_ATTITUDE_TAU_S
    noise = vehicle.velocity_noise_m_s or 0.0
    fg = flight_gains(vehicle.thrust_lag_s, att, delay_s=delay, velocity_noise_m_s=noise,
                      g_m_s2=vehicle.g_m_s2)
    gains = fg.gains if gains_auto else controller.gains
    obs = fg.observer if observer_auto else observer
    bound = theorem6_bound(gains, obs) if isinstance(gains, FxtGains) else math.nan
    derived = S.DerivedGains(gains_auto, observer_auto, vehicle.thrust_lag_s, att, delay, noise,
                             fg.omega_rad_s, fg.tau_eff_s, bound)
    return dataclasses.replace(controller, gains=gains, derived=derived), obs


def _gains_error(ctx: _Ctx, exc: Exception, gnode, items: dict, cnode) -> None:
    msg = str(exc)
    field, _, rest = msg.partition(": ")
    if field in items:
        knode, vnode = items[field]
        ctx.fail(vnode, f"controller.gains.{field}", rest.replace(" got ", " found "))
    ctx.fail(gnode if gnode is not None else cnode, "controller.gains", msg)


def _controller(ctx: _Ctx, node) -> S.ControllerConfig:
    specs = list(S.CONTROLLER)
    specs[0] = S.FieldSpec("name", "enum", default="fxt", enum=CONTROLLER_NAMES)
    vals, items = _section(ctx, node, "controller", specs)
    name = vals["name"]
    gains_map: dict[str, Any] = {}
    gitems: dict = {}
    gnode = items["gains"][1] if "gains" in items else None
    if _is_auto(gnode):
        # resolved from the vehicle once it is known (_resolve_auto); the defaults hold a place
        return S.ControllerConfig(name=name, gains=make_gains(name, {}))
    if gnode is not None:
        gitems = ctx.mapping(gnode, "controller.gains")
        for key, (_, vnode) in gitems.items():
            v = ctx._safe(vnode) if isinstance(vnode, yaml.ScalarNode) else None
            if not _finite(v):
                ctx.fail(
                    vnode,
                    f"controller.gains.{key}",
                    f"expected a finite number, found {_found(vnode, v)}",
                )
            gains_map[key] = v
    try:
        gains = make_gains(name, gains_map)
    except (ValueError, TypeError) as exc:
        _gains_error(ctx, exc, gnode, gitems, node)
    return S.ControllerConfig(name=name, gains=gains)


def _loop(ctx: _Ctx, node) -> S.LoopConfig:
    vals, _ = _section(ctx, node, "loop", S.LOOP)
    tilt = vals["tilt_rate_max_deg_s"]
    opts = LoopOptions(
        predict=vals["predict"],
        thrust_rate_max=vals["thrust_rate_max"],
        tilt_rate_max_rad_s=None if tilt is None else math.radians(tilt),
        velocity=vals["velocity"],
        velocity_cutoff_hz=vals["velocity_cutoff_hz"],
        velocity_fuse_tau_s=vals["velocity_fuse_tau_s"],
    )
    return S.LoopConfig(options=opts, thrust_lag=vals["thrust_lag"],
                        setpoint_delay_s=vals["setpoint_delay_s"],
                        takeoff_gate=vals["takeoff_gate"], takeoff_ramp_s=vals["takeoff_ramp_s"])


def _observer(ctx: _Ctx, node) -> ObserverParams:
    specs = S.observer_fields()
    vals, items = _section(ctx, node, "observer", specs)
    try:
        return ObserverParams(**vals)
    except (ValueError, TypeError) as exc:  # pragma: no cover - the field specs catch it first
        ctx.fail(node, "observer", str(exc))


def _frame(ctx: _Ctx, node) -> S.FrameConfig:
    vals, _ = _section(ctx, node, "frame", S.FRAME)
    yaw = _angle(vals, "yaw")
    if yaw is not None and vals["convention"] == "ned":
        yaw = yaw_ned_to_enu(yaw)
    rate = _angle(vals, "max_yaw_rate", rate=True)
    return S.FrameConfig(
        convention=vals["convention"],
        yaw_policy=vals["yaw"],
        yaw_rad=yaw,
        max_yaw_rate_rad_s=rate if rate is not None else math.radians(60.0),
    )


def _geofence(ctx: _Ctx, node, ned: bool):
    items = ctx.mapping(node, "safety.geofence")
    if "type" not in items:
        ctx.fail(
            node,
            "safety.geofence.type",
            "missing required field: expected one of box, cylinder, found nothing",
        )
    tnode = items["type"][1]
    t = ctx._safe(tnode)
    if t == "box":
        vals, _ = _section(ctx, node, "safety.geofence", S.GEOFENCE_BOX)
        a, b = vals["min_m"], vals["max_m"]
        if ned:
            a, b = tuple(ned_to_enu(a)), tuple(ned_to_enu(b))
        lo = tuple(float(min(x, y)) for x, y in zip(a, b, strict=True))
        hi = tuple(float(max(x, y)) for x, y in zip(a, b, strict=True))
        if not ned and any(x > y for x, y in zip(a, b, strict=True)):
            ctx.fail(
                items["max_m"][1],
                "safety.geofence.max_m",
                f"expected every coordinate >= min_m {list(a)}, found {list(b)}",
            )
        return S.GeofenceBox(lo, hi)
    if t == "cylinder":
        vals, _ = _section(ctx, node, "safety.geofence", S.GEOFENCE_CYLINDER)
        c = vals["centre_m"]
        if ned:
            c = (c[1], c[0])
        if vals["max_z_m"] <= vals["min_z_m"]:
            ctx.fail(
                items["max_z_m"][1] if "max_z_m" in items else node,
                "safety.geofence.max_z_m",
                f"expected more than min_z_m = {vals['min_z_m']:g} m, found {vals['max_z_m']:g}",
            )
        return S.GeofenceCylinder(tuple(c), vals["radius_m"], vals["min_z_m"], vals["max_z_m"])
    ctx.fail(
        tnode, "safety.geofence.type", f"expected one of box, cylinder, found {_found(tnode, t)}"
    )


def _safety(ctx: _Ctx, node, ned: bool) -> S.SafetyConfig:
    vals, items = _section(ctx, node, "safety", S.SAFETY)
    fence = _geofence(ctx, items["geofence"][1], ned) if "geofence" in items else None
    return S.SafetyConfig(
        geofence=fence,
        max_tilt_deg=vals["max_tilt_deg"],
        max_speed_m_s=vals["max_speed_m_s"],
        max_position_error_m=vals["max_position_error_m"],
        telemetry_timeout_s=vals["telemetry_timeout_s"],
        fault_action=vals["fault_action"],
    )


# --------------------------------------------------------------------------- segments


def _read_csv(path: str, ned: bool):
    try:
        with open(path, encoding="utf-8", newline="") as fh:
            rows = list(csv.reader(fh))
    except OSError as exc:
        raise ConfigError(path, "", f"cannot read the CSV file ({exc.strerror})") from None
    except (UnicodeDecodeError, csv.Error) as exc:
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


def _segment(ctx: _Ctx, node, path: str, base_dir: str, ned: bool) -> seg.SegmentBase:
    items = ctx.mapping(node, path, "a mapping with a type field")
    if "type" not in items:
        ctx.fail(
            node,
            f"{path}.type",
            f"missing required field: expected one of {', '.join(S.SEGMENTS)}, found nothing",
        )
    tnode = items["type"][1]
    kind = ctx._safe(tnode)
    if kind not in S.SEGMENTS:
        ctx.fail(
            tnode,
            f"{path}.type",
            f"expected one of {', '.join(S.SEGMENTS)}, found {_found(tnode, kind)}",
        )
    specs = list(S.SEGMENTS[kind])
    specs[0] = S.FieldSpec("type", "enum", default=S.REQUIRED, enum=(kind,))
    v, items = _section(ctx, node, path, specs)
    line = node.start_mark.line + 1 + ctx.line_offset

    def P(x):  # file position -> ENU
        return tuple(float(c) for c in (ned_to_enu(x) if ned else x))

    common: dict[str, Any] = {"line": line, "yaw": v["yaw"]}
    yaw = _angle(v, "yaw")
    if yaw is not None:
        common["yaw_rad"] = yaw_ned_to_enu(yaw) if ned else yaw
    if v["yaw"] == "csv" and kind != "csv":
        ctx.fail(
            items["yaw"][1],
            f"{path}.yaw",
            "expected fixed, follow or keep (csv is only for csv segments), found 'csv'",
        )
    if kind == "takeoff":
        return seg.Takeoff(height_m=v["height_m"], speed_m_s=v["speed_m_s"], **common)
    if kind == "hold":
        return seg.Hold(duration_s=v["duration_s"], **common)
    if kind == "land":
        return seg.Land(height_m=v["height_m"], speed_m_s=v["speed_m_s"], **common)
    if kind == "goto":
        speed = v["speed_m_s"] if v["speed_m_s"] or v["duration_s"] else 0.5
        return seg.Goto(
            point_enu_m=P(v["point_m"]), speed_m_s=speed, duration_s=v["duration_s"], **common
        )
    if kind == "waypoints":
        pts = tuple(P(p) for p in v["points_m"])
        for i in range(1, len(pts)):
            if math.dist(pts[i], pts[i - 1]) < 1e-3:
                pn = items["points_m"][1].value[i]
                ctx.fail(
                    pn,
                    f"{path}.points_m[{i}]",
                    "expected a point different from the "
                    f"previous one, found the same point {list(v['points_m'][i])}",
                )
        speed = v["speed_m_s"] if v["speed_m_s"] or v["duration_s"] else 1.0
        return seg.Waypoints(
            points_enu_m=pts, speed_m_s=speed, duration_s=v["duration_s"], path=v["path"],
            max_deviation_m=v["max_deviation_m"], **common
        )
    if kind == "csv":
        cpath = os.path.normpath(os.path.join(base_dir, v["file"]))
        t, pts, yaws = _read_csv(cpath, ned)
        if v["yaw"] == "csv" and yaws is None:
            ctx.fail(
                items["yaw"][1],
                f"{path}.yaw",
                f"expected a yaw_rad or yaw_deg column in {cpath} for yaw: csv, found none",
            )
        return seg.CsvPath(
            path=cpath,
            times_s=t,
            points_enu_m=pts,
            yaw_samples_rad=yaws,
            entry_speed_m_s=v["entry_speed_m_s"],
            **common,
        )
    # curves
    if 2 * v["ramp_s"] > v["duration_s"]:
        rn = items["ramp_s"][1] if "ramp_s" in items else node
        ctx.fail(
            rn,
            f"{path}.ramp_s",
            f"expected at most duration_s / 2 = {v['duration_s'] / 2:g} "
            f"s (one ramp in, one out), found {v['ramp_s']:g}",
        )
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


def parse_mission_text(text: str, source: str, *, base_dir: str | None = None,
                       vehicle_override: str | None = None) -> S.Mission:
    """Validate mission YAML ``text`` (schema only, no limit checks) into a Mission.

    Parameters
    ----------
    text : str
        YAML text.
    source : str
        Name used in messages (the file path).
    base_dir : str, optional
        Directory relative paths (airframe, csv) are resolved against (default: that of source).
    vehicle_override : str, optional
        A bundled vehicle name, a vehicle file or a plant airframe file that replaces the
        mission's vehicle section (its ``max_tilt_deg`` stays); ``gains: auto`` then follows it.

    Returns
    -------
    Mission

    Raises
    ------
    ConfigError
        On any invalid content, naming the line and field.
    """
    base_dir = base_dir if base_dir is not None else os.path.dirname(os.path.abspath(source))
    loader = None
    try:
        loader = yaml.SafeLoader(text)
        root = loader.get_single_node()
    except yaml.MarkedYAMLError as exc:
        mark = exc.problem_mark or exc.context_mark
        where = f"line {mark.line + 1}" if mark else ""
        problem = (exc.problem or exc.context or "syntax error").strip()
        raise ConfigError(source, where, f"invalid YAML: {problem}") from None
    except yaml.reader.ReaderError as exc:
        raise ConfigError(
            source,
            "",
            f"invalid YAML: unacceptable character #x{exc.character:04x} at offset {exc.position}",
        ) from None
    except yaml.YAMLError as exc:
        raise ConfigError(source, "", f"invalid YAML: {str(exc).splitlines()[0]}") from None
    except RecursionError:
        raise ConfigError(source, "", "invalid YAML: nested too deeply") from None
    finally:
        if loader is not None:
            loader.dispose()
    ctx = _Ctx(source, loader)
    if root is None:
        raise ConfigError(source, "line 1", "expected a mission mapping, found an empty document")
    top, items = _section(ctx, root, "", S.TOP_LEVEL)
    sec = {
        k: items[k][1] if k in items else None
        for k in ("vehicle", "controller", "observer", "loop", "frame", "safety")
    }
    vehicle = _vehicle(ctx, sec["vehicle"], base_dir, override=vehicle_override)
    controller = _controller(ctx, sec["controller"])
    observer_auto = _is_auto(sec["observer"])
    observer = _observer(ctx, None if observer_auto else sec["observer"])
    loop = _loop(ctx, sec["loop"])
    cnode = sec["controller"]
    gains_auto = False
    if cnode is not None and isinstance(cnode, yaml.MappingNode):
        gains_auto = any(getattr(k, "value", None) == "gains" and _is_auto(v) for k, v in cnode.value)
    controller, observer = _resolve_auto(ctx, controller, observer, vehicle, loop, gains_auto,
                                         observer_auto, cnode)
    frame = _frame(ctx, sec["frame"])
    ned = frame.convention == "ned"
    safety = _safety(ctx, sec["safety"], ned)
    snode = items["segments"][1]
    if not isinstance(snode, yaml.SequenceNode) or not snode.value:
        ctx.fail(
            snode,
            "segments",
            f"expected a list of at least one segment, found {_found(snode, ctx._safe(snode))}",
        )
    segs = tuple(
        _segment(ctx, n, f"segments[{i}]", base_dir, ned) for i, n in enumerate(snode.value)
    )
    where = tuple(
        ctx.where(n, f"segments[{i}] ({s.kind})")
        for i, (n, s) in enumerate(zip(snode.value, segs, strict=True))
    )
    name = top["name"] or os.path.splitext(os.path.basename(source))[0]
    return S.Mission(
        vehicle=vehicle,
        controller=controller,
        observer=observer,
        frame=frame,
        safety=safety,
        segments=segs,
        source_path=source,
        name=name,
        description=top["description"] or "",
        segment_where=where,
        loop=loop,
    )


def load_mission(path: str, *, check_limits: bool = True, warn=None,
                 vehicle: str | None = None) -> S.Mission:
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
        Fly this vehicle instead of the mission's (see :func:`parse_mission_text`).

    Returns
    -------
    Mission

    Raises
    ------
    ConfigError
        One line naming the file, the line or JSON path, the field, expected and found.
    """
    from offboard_fxt.mission import qgc

    text = _read_text(path)
    if qgc.sniff(path, text):
        if warn is None:
            import warnings

            def warn(line):
                warnings.warn(line, UserWarning, stacklevel=3)

        mission = qgc.mission_from_qgc(path, text, warn=warn, airframe=vehicle or qgc.DEFAULT_AIRFRAME)
    else:
        mission = parse_mission_text(text, path, vehicle_override=vehicle)
    if check_limits:
        from offboard_fxt.mission.check import raise_on_violation, summarize

        raise_on_violation(summarize(mission))
    return mission


def _read_text(path: str) -> str:
    try:
        with open(path, "rb") as fh:
            raw = fh.read()
    except OSError as exc:
        raise ConfigError(path, "", f"cannot read the file ({exc.strerror})") from None
    try:
        return raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise ConfigError(
            path, "", f"expected UTF-8 text, found undecodable byte at offset {exc.start}"
        ) from None
