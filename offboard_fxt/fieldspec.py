"""One model of a configuration field: kind, unit, range, default and description.

Every configuration value of the project is declared with a :class:`FieldSpec`: the gain,
observer, limit and loop dataclasses of the control core (``control/config.py``, through
:func:`spec_field`), the mission file's section tables (``mission/fields.py``, from which the
shipped JSON Schema is generated) and the runtime's timing and safety limits
(``runtime/config.py``). A dataclass whose fields carry a spec calls :func:`validate_fields` from
``__post_init__``; the default of a field is the spec's default, so each default is written once.

Pure: no I/O, no imports beyond the standard library.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Any

REQUIRED = object()
"""Marker default: the field must be given."""

_KIND_TEXT = {
    "number": "a number",
    "boolean": "true or false",
    "string": "a string",
    "vec2": "a list of 2 numbers",
    "vec3": "a list of 3 numbers [x, y, z]",
    "points": "a list of points [x, y, z]",
    "mapping": "a mapping",
    "geofence": "a mapping",
}


@dataclass(frozen=True)
class FieldSpec:
    """One configuration field.

    Attributes
    ----------
    name : str
        Key as written in a file ("" for a dataclass field: its attribute name is the key).
    kind : str
        ``number``, ``boolean``, ``string``, ``enum``, ``vec2``, ``vec3``, ``points`` (list of
        vec3), ``mapping`` (free mapping validated elsewhere), ``geofence``.
    unit : str
        Unit named in messages and docs ("" when none is stated, ``"-"`` for dimensionless).
    default : object
        Default value, :data:`REQUIRED`, or None (optional, unset).
    minimum, maximum : float or None
        Inclusive bounds; ``exclusive_minimum``/``exclusive_maximum`` strict bounds.
    enum : tuple of str or None
        Allowed strings for ``enum`` fields.
    group : str or None
        Fields of one group are alternatives (an angle in ``_deg`` or ``_rad``; a speed or a
        duration): at most one may be given.
    nonzero : bool
        Zero is refused (a phase rate).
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

    # ------------------------------------------------------------------ text

    def conditions(self) -> list[str]:
        """The range as ``["> 0", "<= 1", "!= 0"]``."""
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
        return conds

    def expected(self) -> str:
        """Human-readable description of an admissible value, e.g. ``a number > 0 [m/s]``."""
        if self.kind == "enum":
            return "one of " + ", ".join(self.enum or ())
        conds = self.conditions()
        text = _KIND_TEXT[self.kind] + (" " + " and ".join(conds) if conds else "")
        return text + (f" [{self.unit}]" if self.unit else "")

    def range_text(self) -> str:
        """The admissible range of a number as ``0 < value <= 10 [m]`` (no brackets without a unit)."""
        lo = hi = ""
        if self.minimum is not None:
            lo = f"{self.minimum:g} <= "
        elif self.exclusive_minimum is not None:
            lo = f"{self.exclusive_minimum:g} < "
        if self.maximum is not None:
            hi = f" <= {self.maximum:g}"
        elif self.exclusive_maximum is not None:
            hi = f" < {self.exclusive_maximum:g}"
        return f"{lo}value{hi}{self._unit_text()}"

    def _unit_text(self) -> str:
        """`` [unit]``, or nothing for a field without a unit."""
        return f" [{self.unit}]" if self.unit else ""

    # ------------------------------------------------------------------ checks

    def in_range(self, x: float) -> bool:
        """True when the number ``x`` satisfies every bound (and ``nonzero``)."""
        return not (
            (self.minimum is not None and x < self.minimum)
            or (self.maximum is not None and x > self.maximum)
            or (self.exclusive_minimum is not None and x <= self.exclusive_minimum)
            or (self.exclusive_maximum is not None and x >= self.exclusive_maximum)
            or (self.nonzero and x == 0.0)
        )

    def check(self, name: str, value: Any) -> Any:
        """Validate a Python value for field ``name`` (a dataclass field); return it normalised
        (numbers as float; None when the default is None).

        Raises
        ------
        ValueError
            ``"<name>: ..."`` naming the bad value and what is admissible.
        """
        if self.kind == "boolean":
            if not isinstance(value, bool):
                raise ValueError(f"{name}: expected true or false, got {value!r}")
            return value
        if self.kind in ("enum", "string"):
            if not isinstance(value, str) or (self.kind == "enum" and value not in (self.enum or ())):
                raise ValueError(f"{name}: expected {self.expected()}, got {value!r}")
            return value
        if value is None:
            if self.default is None:
                return None
            raise ValueError(f"{name}: a number is required, got None")
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise ValueError(f"{name}: expected a number{self._unit_text()}, got {value!r}")
        v = float(value)
        if not math.isfinite(v):
            raise ValueError(f"{name}: expected a finite number{self._unit_text()}, got {value!r}")
        if not self.in_range(v):
            raise ValueError(f"{name}: {value!r} is out of range, expected {self.range_text()}")
        return v

    # ------------------------------------------------------------------ JSON Schema

    def json(self) -> dict:
        """The JSON Schema (draft 2020-12) of this field."""
        num: dict[str, Any] = {"type": "number"}
        for key, attr in (("minimum", "minimum"), ("maximum", "maximum"),
                          ("exclusiveMinimum", "exclusive_minimum"),
                          ("exclusiveMaximum", "exclusive_maximum")):
            if getattr(self, attr) is not None:
                num[key] = getattr(self, attr)
        if self.kind == "number":
            out = dict(num)
            if self.nonzero:
                out["not"] = {"const": 0}
        elif self.kind == "boolean":
            out = {"type": "boolean"}
        elif self.kind == "string":
            out = {"type": "string"}
        elif self.kind == "enum":
            out = {"type": "string", "enum": list(self.enum or ())}
        elif self.kind in ("vec2", "vec3"):
            n = 2 if self.kind == "vec2" else 3
            out = {"type": "array", "items": num, "minItems": n, "maxItems": n}
        elif self.kind == "points":
            out = {"type": "array", "minItems": 1,
                   "items": {"type": "array", "items": num, "minItems": 3, "maxItems": 3}}
        else:
            out = {"type": "object"}
        if self.description:
            out["description"] = self.description + (f" [{self.unit}]" if self.unit else "")
        return out


def number(default, unit: str, description: str, *, min=None, max=None, min_inclusive=True,
           max_inclusive=True, name: str = "") -> FieldSpec:
    """A number :class:`FieldSpec` from a range written as ``min``/``max`` with inclusivity flags.

    Parameters
    ----------
    default : float or None
        Default value (None = optional, unset).
    unit : str
        Physical unit.
    description : str
        One sentence for users.
    min, max : float, optional
        Admissible range.
    min_inclusive, max_inclusive : bool
        Whether the bounds are admissible.
    name : str
        Key in a file ("" for a dataclass field).
    """
    lo = {} if min is None else {("minimum" if min_inclusive else "exclusive_minimum"): min}
    hi = {} if max is None else {("maximum" if max_inclusive else "exclusive_maximum"): max}
    return FieldSpec(name, "number", unit, default, description=description, **lo, **hi)


def spec_field(spec: FieldSpec):
    """A dataclass field whose default is ``spec.default`` (none for :data:`REQUIRED`) and whose
    metadata carries ``spec``."""
    if spec.default is REQUIRED:
        return dataclasses.field(metadata={"spec": spec})
    return dataclasses.field(default=spec.default, metadata={"spec": spec})


def gain_field(default, unit, description, *, min=None, max=None, min_inclusive=True,
               max_inclusive=True):
    """A number dataclass field carrying its :class:`FieldSpec` (see :func:`number`).

    Returns
    -------
    dataclasses.Field
    """
    return spec_field(number(default, unit, description, min=min, max=max,
                             min_inclusive=min_inclusive, max_inclusive=max_inclusive))


def flag_field(default: bool, description: str):
    """A boolean dataclass field with its :class:`FieldSpec`."""
    return spec_field(FieldSpec("", "boolean", "", default, description=description))


def enum_field(default: str, choices: tuple[str, ...], description: str):
    """A string dataclass field restricted to ``choices``."""
    return spec_field(FieldSpec("", "enum", "", default, enum=tuple(choices),
                                description=description))


def field_spec(cls, name: str, key: str | None = None) -> FieldSpec:
    """The :class:`FieldSpec` of dataclass field ``cls.name``, named ``key`` (default ``name``)."""
    f = next(f for f in dataclasses.fields(cls) if f.name == name)
    return dataclasses.replace(f.metadata["spec"], name=key or name)


def field_specs(cls) -> tuple[FieldSpec, ...]:
    """Every spec-carrying field of dataclass ``cls``, named by its attribute."""
    return tuple(dataclasses.replace(f.metadata["spec"], name=f.name)
                 for f in dataclasses.fields(cls) if f.metadata.get("spec") is not None)


def validate_fields(obj) -> None:
    """Check every spec-carrying field of a dataclass instance against its spec.

    Dataclasses call this from ``__post_init__``; numbers are normalised to float.
    """
    for f in dataclasses.fields(obj):
        spec = f.metadata.get("spec")
        if spec is not None:
            object.__setattr__(obj, f.name, spec.check(f.name, getattr(obj, f.name)))


def field_of(specs, name: str) -> FieldSpec:
    """The field called ``name`` in a table of specs."""
    return next(s for s in specs if s.name == name)


def default_of(specs, name: str) -> Any:
    """Default of the field called ``name`` in a table of specs."""
    return next(s.default for s in specs if s.name == name)
