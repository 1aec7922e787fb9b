"""Vehicle data a mission names: bundled vehicle files, vehicle files that ``identify`` writes,
and plant airframe files (read as data, never as the plant's code).

Every value read is checked against the mission's vehicle table
(:data:`offboard_fxt.mission.fields.VEHICLE`), so a vehicle file and a mission's vehicle section
accept exactly the same numbers. A file is recognised by its content, never by a fallback: a
vehicle file has a ``vehicle:`` mapping stating at least ``mass_kg`` and ``hover_thrust``; a plant
airframe file states ``mass_kg``, ``inertia_kg_m2``, ``hover_thrust`` and ``rotors``; anything
else (a mission, an empty or binary file) is an error naming the file and what it lacks.
"""

from __future__ import annotations

import difflib
import importlib.util
import math
import os
from typing import Any

from offboard_fxt import safeyaml
from offboard_fxt.errors import ConfigError
from offboard_fxt.mission import fields as F

AIRFRAME_KEYS = ("mass_kg", "g_m_s2", "hover_thrust", "thrust_max_n", "max_tilt_deg")
"""Vehicle fields a plant airframe file states under the same names."""

VEHICLE_FILE_KEYS = AIRFRAME_KEYS + ("thrust_min_n", "thrust_lag_s", "attitude_tau_s",
                                     "velocity_noise_m_s", "position_noise_m")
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


VEHICLE_FILE_SECTIONS = ("vehicle", "controller", "observer", "loop", "name", "description")
"""Top-level sections a vehicle file may have (those ``offboard-fxt identify`` writes)."""

VEHICLE_FILE_REQUIRED = ("mass_kg", "hover_thrust")
"""Values a vehicle file must state: nothing the thrust conversion needs is defaulted."""

AIRFRAME_REQUIRED = ("mass_kg", "inertia_kg_m2", "hover_thrust", "rotors")
"""Fields every plant airframe file states (the plant refuses a file without them)."""

VEHICLE_FILE_TEXT = ("a vehicle file (a vehicle: mapping with mass_kg and hover_thrust, as "
                     "offboard-fxt identify writes)")
AIRFRAME_FILE_TEXT = ("a plant airframe file (mass_kg, inertia_kg_m2, hover_thrust and rotors, as "
                      "sitl_plant/airframes/x500.yaml)")


def read_yaml(path: str, what: str):
    """Parsed YAML of ``path``, bounded in size and alias expansion
    (:func:`offboard_fxt.safeyaml.read`); unreadable, binary or invalid files are a ConfigError
    naming the file (and the line)."""
    return safeyaml.read(path, what)


def vehicle_kind(path: str) -> tuple[str, dict]:
    """What a vehicle or airframe file is, by its content, and its vehicle values.

    Parameters
    ----------
    path : str
        The file.

    Returns
    -------
    tuple of (str, dict)
        ``("file", values)`` for a vehicle file (a ``vehicle:`` mapping, the format
        ``offboard-fxt identify`` writes), ``("airframe", values)`` for a plant airframe file;
        ``values`` maps the mission vehicle fields the file states to floats.

    Raises
    ------
    ConfigError
        Naming the file and what it lacks when it is neither (a mission file, an empty file, a
        mapping without the required values), or a value out of its range.
    """
    data = read_yaml(path, "vehicle")
    either = f"expected {VEHICLE_FILE_TEXT} or {AIRFRAME_FILE_TEXT}"
    if not isinstance(data, dict):
        found = "an empty file" if data is None else f"a {type(data).__name__}"
        raise ConfigError(path, "", f"{either}, found {found}")
    if "segments" in data:
        raise ConfigError(path, "", f"{either}, found a mission file (it has segments:); a "
                          "mission names its vehicle in its vehicle section")
    if "vehicle" in data:
        return "file", _vehicle_file_values(path, data)
    missing = [k for k in AIRFRAME_REQUIRED if k not in data]
    if missing:
        raise ConfigError(path, "", f"{either}, found neither: it has no vehicle: mapping and "
                          f"lacks {', '.join(missing)}")
    return "airframe", _airframe_values(path, data)


def _vehicle_file_values(path: str, data: dict) -> dict:
    extra = [str(k) for k in data if k not in VEHICLE_FILE_SECTIONS]
    if extra:
        raise ConfigError(path, extra[0], "unknown section of a vehicle file (expected "
                          f"{', '.join(VEHICLE_FILE_SECTIONS)})")
    sec = data["vehicle"]
    if not isinstance(sec, dict):
        raise ConfigError(path, "vehicle", f"expected a mapping of {', '.join(VEHICLE_FILE_KEYS)}"
                          f", found {str(sec)[:40]!r}")
    for key in sec:
        if key not in VEHICLE_FILE_KEYS:
            hint = (" (a vehicle file states the vehicle's own values; it names no other file)"
                    if key in ("airframe", "file") else "")
            raise ConfigError(path, f"vehicle.{key}", "unknown field of a vehicle file (expected "
                              f"{', '.join(VEHICLE_FILE_KEYS)}){hint}")
    missing = [k for k in VEHICLE_FILE_REQUIRED if k not in sec]
    if missing:
        raise ConfigError(path, "vehicle", f"expected {', '.join(VEHICLE_FILE_REQUIRED)} in a "
                          f"vehicle file, found no {' and no '.join(missing)}")
    return _checked(path, sec, VEHICLE_FILE_KEYS, "vehicle.")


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


def _airframe_values(path: str, data: dict) -> dict:
    """Vehicle values of a plant airframe file's data (mass, thrust, tilt, motor lag, noise)."""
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


def read_airframe(path: str) -> dict:
    """Vehicle values of the file a mission's ``vehicle.airframe`` names: a plant airframe file,
    or a vehicle file (recognised by content: a bundled name may stand for either)."""
    return vehicle_kind(path)[1]


def read_vehicle_file(path: str) -> dict:
    """The ``vehicle:`` section of a vehicle file (``identify`` output or a bundled vehicle).

    Raises
    ------
    ConfigError
        When the file is not a vehicle file (an airframe file is named as ``airframe:``).
    """
    kind, values = vehicle_kind(path)
    if kind != "file":
        raise ConfigError(path, "", f"expected {VEHICLE_FILE_TEXT}, found a plant airframe file "
                          "(name it as vehicle.airframe)")
    return values


VEHICLE_CHOICES = ("expected a bundled vehicle name (x500, sih_quadx, sih_quadx_ekf2, arducopter_quad), a vehicle "
                   "file or an airframe YAML file")
"""What a vehicle may be named as (messages)."""


def named_vehicle(value: str, base_dir: str = ".", flag: str = "--airframe") -> tuple[str, str]:
    """``(key, value)`` of a vehicle named on the command line or by an importer: a bundled
    name stays ``("airframe", name)``; an existing file becomes ``("file" or "airframe",
    absolute path)`` by its content (:func:`vehicle_kind`).

    Parameters
    ----------
    value : str
        Bundled vehicle name or file path.
    base_dir : str
        Directory a relative path is resolved against.
    flag : str
        The option it was given as, for messages.

    Raises
    ------
    ConfigError
        If it is neither a bundled vehicle nor an existing vehicle or airframe file.
    """
    if bundled_vehicle(value) is not None:
        return "airframe", value
    path = os.path.normpath(os.path.join(base_dir, value))
    if not os.path.isfile(path):
        near = difflib.get_close_matches(value, bundled_names(), n=1)
        hint = f" (no file {path}; did you mean {near[0]}?)" if near else ""
        raise ConfigError(flag, "", f"{VEHICLE_CHOICES}, found {value!r}{hint}")
    return vehicle_kind(path)[0], os.path.abspath(path)
