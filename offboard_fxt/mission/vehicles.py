"""Vehicle data a mission names: bundled vehicle files, vehicle files that ``identify`` writes,
and plant airframe files (read as data, never as the plant's code).

Every value read is checked against the mission's vehicle table
(:data:`offboard_fxt.mission.fields.VEHICLE`), so a vehicle file and a mission's vehicle section
accept exactly the same numbers.
"""

from __future__ import annotations

import importlib.util
import math
import os
from typing import Any

import yaml

from offboard_fxt.errors import ConfigError
from offboard_fxt.mission import fields as F

AIRFRAME_KEYS = ("mass_kg", "g_m_s2", "hover_thrust", "thrust_max_n", "max_tilt_deg")
"""Vehicle fields a plant airframe file states under the same names."""

VEHICLE_FILE_KEYS = AIRFRAME_KEYS + ("thrust_lag_s", "attitude_tau_s", "velocity_noise_m_s",
                                     "position_noise_m")
"""Vehicle fields a vehicle file's ``vehicle:`` section may state."""

VEHICLES_DIR = os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))),
                            "examples", "vehicles")
"""Controller-side data of the bundled vehicles (``NAME.yaml``, the format ``identify`` writes)."""


def finite(v: Any) -> bool:
    """True for a finite int/float (not bool); integers too large for a float are not finite."""
    if isinstance(v, bool) or not isinstance(v, int | float):
        return False
    try:
        return math.isfinite(float(v))
    except OverflowError:
        return False


def bundled_names() -> list[str]:
    """Names of the bundled vehicles (``x500``, ...)."""
    return sorted(os.path.splitext(f)[0] for f in os.listdir(VEHICLES_DIR) if f.endswith(".yaml"))


def bundled_vehicle(name: str) -> str | None:
    """Path of the bundled vehicle file ``examples/vehicles/NAME.yaml``, or None."""
    if os.sep in name or "/" in name or name.endswith((".yaml", ".yml")):
        return None
    cand = os.path.join(VEHICLES_DIR, name + ".yaml")
    return cand if os.path.isfile(cand) else None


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


def read_yaml(path: str, what: str):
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


def is_vehicle_file(path: str) -> bool:
    """True when ``path`` is a vehicle file (a ``vehicle:`` mapping), False for an airframe."""
    try:
        with open(path, encoding="utf-8") as fh:
            head = yaml.safe_load(fh)
    except (OSError, yaml.YAMLError) as exc:
        raise ConfigError(path, "", f"cannot read the vehicle file ({exc})") from None
    return isinstance(head, dict) and isinstance(head.get("vehicle"), dict)


def _checked(path: str, data: dict, keys, prefix: str) -> dict:
    """``{key: float}`` of the ``keys`` present in ``data``, each in its vehicle-table range."""
    specs = {s.name: s for s in F.VEHICLE}
    out = {}
    for key in keys:
        if key in data:
            spec, v = specs[key], data[key]
            if not (finite(v) and spec.in_range(float(v))):
                raise ConfigError(path, prefix + key, f"expected {spec.expected()}, found {v!r}")
            out[key] = float(v)
    return out


def read_airframe(path: str) -> dict:
    """Vehicle values of a plant airframe file (mass, thrust, tilt, motor lag, velocity noise)."""
    data = read_yaml(path, "airframe")
    if not isinstance(data, dict):
        raise ConfigError(
            path, "", f"expected a mapping of airframe fields, found {type(data).__name__}"
        )
    out = _checked(path, data, AIRFRAME_KEYS, "")
    taus = [data[k] for k in ("motor_tau_up_s", "motor_tau_down_s") if k in data]
    if taus and all(finite(t) and 0 <= t <= 1.0 for t in taus):
        # the plant's motor time constants are the thrust lag the loop should model
        out["thrust_lag_s"] = float(sum(taus) / len(taus))
    for key in ("attitude_tau_s", "velocity_noise_m_s"):
        if key in data and finite(data[key]) and data[key] >= 0:
            out[key] = float(data[key])
    est = data.get("estimate")
    if "velocity_noise_m_s" not in out and isinstance(est, dict):
        noise = _reported_velocity_noise(est)
        if noise is not None:
            out["velocity_noise_m_s"] = noise
    return out


RANDOM_WALK_FIT_RESIDUAL = 0.138
"""Residual std after a 1 s local order-2 fit of 30 Hz samples of a random walk whose derivative
has a one-sided spectral density of 1 (m/s^2)^2/Hz [m/s] (computed from the fit's filter)."""


def _reported_velocity_noise(est: dict) -> float | None:
    """Velocity noise figure (1 s fit residual) of a plant airframe's ``estimate`` section: its
    white velocity noise and the velocity random walk of its inertial error (accelerometer noise
    per refresh at ``rate_hz``), the larger axis; None when it states neither."""
    def vec(key):
        v = est.get(key)
        return [float(x) for x in v] if isinstance(v, list) and v and all(finite(x) for x in v) else None

    white, inertial = vec("vel_noise_std_m_s"), vec("inertial_noise_std_m_s2")
    if white is None and inertial is None:
        return None
    rate = est.get("rate_hz", 250.0)
    rate = float(rate) if finite(rate) and rate > 0 else 250.0
    w = max(white) if white else 0.0
    a = max(inertial) if inertial else 0.0
    return round(math.hypot(w, RANDOM_WALK_FIT_RESIDUAL * a * math.sqrt(2.0 / rate)), 3)


def read_vehicle_file(path: str) -> dict:
    """The ``vehicle:`` section of a vehicle file (``identify`` output or a bundled vehicle)."""
    data = read_yaml(path, "vehicle")
    sec = data.get("vehicle") if isinstance(data, dict) else None
    if not isinstance(sec, dict):
        raise ConfigError(path, "vehicle", "expected a vehicle file with a vehicle: mapping "
                          "(as offboard-fxt identify writes), found none")
    return _checked(path, sec, VEHICLE_FILE_KEYS, "vehicle.")


VEHICLE_CHOICES = ("expected a bundled vehicle name (x500, sih_quadx, arducopter_quad), a vehicle "
                   "file or an airframe YAML file")
"""What a vehicle may be named as (messages)."""


def named_vehicle(value: str, base_dir: str = ".") -> tuple[str, str]:
    """``(key, value)`` of a vehicle named on the command line or by an importer: a bundled
    name stays ``("airframe", name)``; an existing file becomes ``("file" or "airframe",
    absolute path)`` by its content.

    Raises
    ------
    ConfigError
        If it is neither a bundled vehicle nor an existing file.
    """
    if bundled_vehicle(value) is not None:
        return "airframe", value
    path = os.path.normpath(os.path.join(base_dir, value))
    if not os.path.isfile(path):
        raise ConfigError("--airframe", "", f"{VEHICLE_CHOICES}, found {value!r}")
    return ("file" if is_vehicle_file(path) else "airframe"), os.path.abspath(path)
