"""Loading the baselines' gain dataclasses from a user mapping, with file/field error messages.

The fields themselves carry their schema (unit, range, default, description) through
:func:`offboard_fxt.control.config.gain_field`, exactly like the core's gains.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from typing import Any, TypeVar

from offboard_fxt.errors import ConfigError

T = TypeVar("T")


def check_bool(obj: Any, *names: str) -> None:
    """Raise ``ValueError("<name>: ...")`` unless each named field of ``obj`` is a bool."""
    for name in names:
        value = getattr(obj, name)
        if not isinstance(value, bool):
            raise ValueError(f"{name}: expected true or false, got {value!r}")


def load_gains(
    cls: type[T],
    data: Mapping[str, Any] | None,
    file: str,
    *,
    aliases: Mapping[str, str] | None = None,
) -> T:
    """Build gain dataclass ``cls`` from a mapping of field names (or aliases) to values.

    Parameters
    ----------
    cls : dataclass type
        The gain dataclass (its ``__post_init__`` validates ranges).
    data : mapping or None
        Values overriding the defaults; None or empty gives the defaults.
    file : str
        Source file name, for error messages.
    aliases : mapping, optional
        Other accepted names -> field name (e.g. PX4's ``MPC_XY_P`` -> ``xy_p``).

    Raises
    ------
    ConfigError
        Unknown field, wrong type or value out of range, naming the file, the field and the value.
    """
    if data is None:
        data = {}
    if not isinstance(data, Mapping):
        raise ConfigError(file, "gains", f"expected a mapping of gain names, got {data!r}")
    aliases = dict(aliases or {})
    names = {f.name for f in dataclasses.fields(cls)}
    kwargs: dict[str, Any] = {}
    where: dict[str, str] = {}
    for key, value in data.items():
        name = aliases.get(str(key), str(key))
        if name not in names:
            raise ConfigError(
                file, f"gains.{key}", f"unknown gain; expected one of {', '.join(sorted(names))}"
            )
        kwargs[name] = value
        where[name] = str(key)
    try:
        return cls(**kwargs)
    except (ValueError, TypeError) as exc:
        msg = str(exc)
        field = msg.split(":", 1)[0]
        if field in where:
            raise ConfigError(file, f"gains.{where[field]}", msg.split(":", 1)[1].strip()) from None
        raise ConfigError(file, "gains", msg) from None
