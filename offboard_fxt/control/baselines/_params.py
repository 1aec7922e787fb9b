"""Schema'd gain dataclasses of the baselines: unit, range, default and description per field,
checked at construction and at load (PX4 ``*_params.yaml`` style)."""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Any, TypeVar

from offboard_fxt.errors import ConfigError

T = TypeVar("T")


@dataclass(frozen=True)
class FieldSpec:
    """One gain's schema entry.

    Attributes
    ----------
    unit : str
        Physical unit (``"-"`` for dimensionless, ``"bool"`` for a switch).
    min, max : float
        Inclusive valid range (ignored for ``bool``).
    default : float or bool
        Default value (must equal the dataclass default; a test checks it).
    description : str
        One line for users.
    alias : str
        Name of the same parameter elsewhere (e.g. PX4's ``MPC_XY_P``); also accepted at load.
    """

    unit: str
    min: float
    max: float
    default: float | bool
    description: str
    alias: str = ""


def _check_value(name: str, spec: FieldSpec, value: Any) -> str | None:
    """Return an error message for a bad value, None when valid."""
    if spec.unit == "bool":
        return None if isinstance(value, bool) else f"expected true or false, got {value!r}"
    if isinstance(value, bool) or not isinstance(value, int | float):
        return f"expected a number [{spec.unit}], got {value!r}"
    if not math.isfinite(value):
        return f"expected a finite number [{spec.unit}], got {value!r}"
    if not spec.min <= value <= spec.max:
        return f"{value!r} is outside [{spec.min:g}, {spec.max:g}] {spec.unit}"
    return None


def params_schema(obj: Any, schema: dict[str, FieldSpec]) -> None:
    """Range-check every field of a gain dataclass instance.

    Raises
    ------
    ValueError
        ``"<field>: <what is wrong>"`` for the first bad field.
    """
    for f in dataclasses.fields(obj):
        msg = _check_value(f.name, schema[f.name], getattr(obj, f.name))
        if msg:
            raise ValueError(f"{f.name}: {msg}")


def load_params(
    cls: type[T], schema: dict[str, FieldSpec], data: dict[str, Any] | None, file: str
) -> T:
    """Build ``cls`` from a mapping of field names (or their aliases) to values.

    Parameters
    ----------
    cls : dataclass type
        The gain dataclass.
    schema : dict
        Its schema.
    data : mapping or None
        Values to override the defaults; None or empty gives the defaults.
    file : str
        Source file name, for error messages.

    Raises
    ------
    ConfigError
        Unknown field, wrong type, or value out of range, naming file, field and value.
    """
    if data is None:
        data = {}
    if not isinstance(data, dict):
        raise ConfigError(file, "gains", f"expected a mapping of gain names, got {data!r}")
    by_alias = {s.alias: n for n, s in schema.items() if s.alias}
    kwargs: dict[str, Any] = {}
    for key, value in data.items():
        name = by_alias.get(str(key), str(key))
        if name not in schema:
            known = ", ".join(sorted(schema))
            raise ConfigError(file, f"gains.{key}", f"unknown gain; known: {known}")
        spec = schema[name]
        if spec.unit != "bool" and isinstance(value, int) and not isinstance(value, bool):
            value = float(value)
        msg = _check_value(name, spec, value)
        if msg:
            raise ConfigError(file, f"gains.{key}", msg)
        kwargs[name] = value
    try:
        return cls(**kwargs)
    except ValueError as exc:
        raise ConfigError(file, "gains", str(exc)) from None
