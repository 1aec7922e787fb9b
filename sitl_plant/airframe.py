"""Airframe data files (YAML) loaded into a validated, frozen :class:`Airframe`.

An airframe states the rigid body, the rotor geometry and the motor model. The maximum thrust is
not given directly: it follows from ``hover_thrust`` (PX4's ``MPC_THR_HOVER``), so the normalised
command that balances gravity is exactly the stated one, which is what PX4's thrust model assumes.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

import numpy as np
import yaml

from offboard_fxt.errors import ConfigError


@dataclass(frozen=True)
class Rotor:
    """One rotor.

    Attributes
    ----------
    x_m, y_m : float
        Position in the body FRD frame [m].
    spin : str
        ``"ccw"`` or ``"cw"`` seen from above; a CCW rotor pushes the body clockwise (+yaw FRD).
    """

    x_m: float
    y_m: float
    spin: str


@dataclass(frozen=True)
class Airframe:
    """A multirotor airframe (body FRD, world NED).

    Attributes
    ----------
    name : str
        Airframe name.
    mass_kg : float
        Mass [kg].
    g_m_s2 : float
        Gravity [m/s^2].
    inertia_kg_m2 : tuple of 3 floats
        Principal inertia ``(Ixx, Iyy, Izz)`` [kg m^2].
    hover_thrust : float
        Normalised command ``u`` in (0, 1) whose thrust balances ``m g`` [-].
    thrust_model_factor : float
        ``f`` in ``T(u) = T_max ((1 - f) u + f u^2)`` (PX4 ``THR_MDL_FAC``); 0 is linear [-].
    motor_tau_up_s, motor_tau_down_s : float
        First-order motor time constants, thrust rising / falling [s].
    yaw_moment_m : float
        Reaction torque per newton of rotor thrust [N m / N].
    drag_lin_n_s_m : tuple of 3 floats
        Linear drag against the air-relative velocity, world axes [N s/m].
    drag_ang_n_m_s : tuple of 3 floats
        Linear rotational drag, body axes [N m s/rad].
    rotors : tuple of Rotor
        Rotor geometry.
    source : str
        File the airframe was read from.
    """

    name: str
    mass_kg: float
    g_m_s2: float
    inertia_kg_m2: tuple[float, float, float]
    hover_thrust: float
    thrust_model_factor: float
    motor_tau_up_s: float
    motor_tau_down_s: float
    yaw_moment_m: float
    drag_lin_n_s_m: tuple[float, float, float]
    drag_ang_n_m_s: tuple[float, float, float]
    rotors: tuple[Rotor, ...]
    source: str = "<built-in>"

    @property
    def n_rotors(self) -> int:
        """Number of rotors."""
        return len(self.rotors)

    def thrust_fraction(self, u: float) -> float:
        """Fraction of the maximum thrust produced by a normalised command ``u`` in [0, 1]."""
        f = self.thrust_model_factor
        return (1.0 - f) * u + f * u * u

    @property
    def rotor_max_thrust_n(self) -> float:
        """Maximum thrust of one rotor [N], such that ``hover_thrust`` balances gravity."""
        return self.mass_kg * self.g_m_s2 / (self.n_rotors * self.thrust_fraction(self.hover_thrust))

    @property
    def max_thrust_n(self) -> float:
        """Maximum total thrust [N]."""
        return self.rotor_max_thrust_n * self.n_rotors

    def effectiveness(self) -> np.ndarray:
        """Control effectiveness ``B`` (4 x n): ``[T, Mx, My, Mz] = B @ thrust_per_rotor_n``.

        Rows: total thrust along -z body [N] and body FRD torques [N m]. A rotor at ``(x, y)``
        pushing along -z gives ``r x F = (-y T, x T, 0)``.
        """
        cols = []
        for r in self.rotors:
            s = 1.0 if r.spin == "ccw" else -1.0
            cols.append([1.0, -r.y_m, r.x_m, s * self.yaw_moment_m])
        return np.array(cols).T


_FIELDS_POS = ("mass_kg", "g_m_s2", "motor_tau_up_s", "motor_tau_down_s")


def _num(file: str, where: str, value, *, lo=None, hi=None, lo_open=False) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise ConfigError(file, where, f"expected a finite number, got {value!r}")
    v = float(value)
    if lo is not None and (v <= lo if lo_open else v < lo):
        raise ConfigError(file, where, f"must be {'>' if lo_open else '>='} {lo}, got {v!r}")
    if hi is not None and v > hi:
        raise ConfigError(file, where, f"must be <= {hi}, got {v!r}")
    return v


def _vec(file: str, where: str, value, *, lo=0.0, lo_open=False) -> tuple[float, float, float]:
    if not isinstance(value, (list, tuple)) or len(value) != 3:
        raise ConfigError(file, where, f"expected a list of 3 numbers, got {value!r}")
    return tuple(_num(file, f"{where}[{i}]", v, lo=lo, lo_open=lo_open) for i, v in enumerate(value))


def parse_airframe(data, file: str) -> Airframe:
    """Validate a decoded YAML mapping and build an :class:`Airframe`.

    Parameters
    ----------
    data : dict
        Decoded YAML.
    file : str
        File name used in error messages.

    Raises
    ------
    ConfigError
        Naming the file, the field and the bad value.
    """
    if not isinstance(data, dict):
        raise ConfigError(file, "", f"expected a mapping of airframe fields, got {type(data).__name__}")
    known = {
        "name", "mass_kg", "g_m_s2", "inertia_kg_m2", "hover_thrust", "thrust_model_factor",
        "motor_tau_up_s", "motor_tau_down_s", "yaw_moment_m", "drag_lin_n_s_m", "drag_ang_n_m_s",
        "rotors",
    }
    for key in data:
        if key not in known:
            raise ConfigError(file, str(key), f"unknown field (expected one of {', '.join(sorted(known))})")
    for key in ("mass_kg", "inertia_kg_m2", "hover_thrust", "rotors"):
        if key not in data:
            raise ConfigError(file, key, "required field is missing")
    vals = {}
    for key in _FIELDS_POS:
        default = {"g_m_s2": 9.81, "motor_tau_up_s": 0.0125, "motor_tau_down_s": 0.025}.get(key)
        raw = data.get(key, default)
        vals[key] = _num(file, key, raw, lo=0.0, lo_open=True)
    vals["hover_thrust"] = _num(file, "hover_thrust", data["hover_thrust"], lo=0.05, hi=0.95)
    vals["thrust_model_factor"] = _num(
        file, "thrust_model_factor", data.get("thrust_model_factor", 0.0), lo=0.0, hi=1.0
    )
    vals["yaw_moment_m"] = _num(file, "yaw_moment_m", data.get("yaw_moment_m", 0.016), lo=0.0, lo_open=True)
    vals["inertia_kg_m2"] = _vec(file, "inertia_kg_m2", data["inertia_kg_m2"], lo_open=True)
    vals["drag_lin_n_s_m"] = _vec(file, "drag_lin_n_s_m", data.get("drag_lin_n_s_m", [0, 0, 0]))
    vals["drag_ang_n_m_s"] = _vec(file, "drag_ang_n_m_s", data.get("drag_ang_n_m_s", [0, 0, 0]))
    rotors_raw = data["rotors"]
    if not isinstance(rotors_raw, list) or len(rotors_raw) != 4:
        raise ConfigError(file, "rotors", f"expected a list of 4 rotors (quadrotor), got {rotors_raw!r}")
    rotors = []
    for i, r in enumerate(rotors_raw):
        where = f"rotors[{i}]"
        if not isinstance(r, dict) or set(r) != {"x_m", "y_m", "spin"}:
            raise ConfigError(file, where, f"expected {{x_m, y_m, spin}}, got {r!r}")
        spin = r["spin"]
        if spin not in ("cw", "ccw"):
            raise ConfigError(file, f"{where}.spin", f"expected 'cw' or 'ccw', got {spin!r}")
        xy = (_num(file, f"{where}.x_m", r["x_m"]), _num(file, f"{where}.y_m", r["y_m"]))
        for axis, v in zip(("x_m", "y_m"), xy, strict=True):
            if abs(v) > ROTOR_ARM_MAX_M:
                raise ConfigError(file, f"{where}.{axis}",
                                  f"must be within +-{ROTOR_ARM_MAX_M:g} m of the centre, got {v!r}")
        rotors.append(Rotor(xy[0], xy[1], spin))
    name = data.get("name", Path(file).stem)
    if not isinstance(name, str) or not name:
        raise ConfigError(file, "name", f"expected a non-empty string, got {name!r}")
    af = Airframe(name=name, rotors=tuple(rotors), source=file, **vals)
    b = af.effectiveness()
    if np.linalg.matrix_rank(b) < 4:
        raise ConfigError(file, "rotors", "rotor geometry cannot produce independent roll, pitch and yaw torques")
    return af


ROTOR_ARM_MAX_M = 10.0
"""Largest rotor offset from the centre along body x or y [m]; far beyond any multirotor, and it
keeps the mixer's normalisation well conditioned (an offset of ~1e5 m makes it divide by zero)."""


def load_airframe(path: str | Path | None = None) -> Airframe:
    """Load an airframe file; ``None`` or a bare name (``"x500"``) loads a bundled one.

    Parameters
    ----------
    path : str or Path or None
        YAML file, or the name of a file in ``sitl_plant/airframes``.

    Raises
    ------
    ConfigError
        If the file is missing, is not YAML or has a bad field.
    """
    if path is None:
        path = "x500"
    p = Path(path)
    if not p.suffix and not p.exists():
        bundled = resources.files("sitl_plant") / "airframes" / f"{p.name}.yaml"
        if not bundled.is_file():
            raise ConfigError(str(path), "", "no such airframe file or bundled airframe name")
        text, file = bundled.read_text(), f"{p.name}.yaml"
    else:
        try:
            text, file = p.read_text(), str(p)
        except OSError as exc:
            raise ConfigError(str(p), "", f"cannot read: {exc.strerror}") from None
        except UnicodeDecodeError as exc:
            raise ConfigError(str(p), "", f"not a text file (byte {exc.start} is not UTF-8)") from None
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f"line {mark.line + 1}" if mark else ""
        problem = " ".join(str(getattr(exc, "problem", None) or exc).split())  # one line
        raise ConfigError(file, where, f"not valid YAML ({problem})") from None
    return parse_airframe(data, file)
