"""Validate a mission document against the shipped JSON Schema (``mission.schema.json``, made
from the field tables) with ``jsonschema``, and say what is wrong in one line: file, line, field,
what was expected and what was found, with a did-you-mean hint for an unknown field.

The schema does the checking; this module only picks the first error in the file and words it
from the field's :class:`~offboard_fxt.fieldspec.FieldSpec` (the same table the schema was
generated from).
"""

from __future__ import annotations

import difflib
import functools
import json
import math
import os
from typing import Any

import jsonschema

from offboard_fxt.control.config import CONTROLLER_NAMES
from offboard_fxt.errors import ConfigError, Location
from offboard_fxt.fieldspec import FieldSpec
from offboard_fxt.mission import fields as F
from offboard_fxt.mission.document import Locations, Path, found
from offboard_fxt.mission.schema import SCHEMA_FILE
from offboard_fxt.mission.vehicles import finite


def _is_number(_checker, x: Any) -> bool:
    # NaN and infinities are not numbers a mission can mean (JSON has neither)
    return finite(x)


_Validator = jsonschema.validators.extend(
    jsonschema.Draft202012Validator,
    type_checker=jsonschema.Draft202012Validator.TYPE_CHECKER.redefine("number", _is_number),
)


@functools.cache
def mission_schema() -> dict:
    """The shipped JSON Schema of a mission file."""
    with open(os.path.join(os.path.dirname(__file__), SCHEMA_FILE), encoding="utf-8") as fh:
        return json.load(fh)


def validate_document(data: Any, locs: Locations) -> None:
    """Raise the first schema error of ``data`` as a one-line :class:`ConfigError`.

    Parameters
    ----------
    data : object
        The document (plain dicts, lists and scalars).
    locs : Locations
        Where each value came from.
    """
    problem = _first(_Validator(mission_schema()).iter_errors(data), (), data, locs)
    if problem is not None:
        loc, message = problem
        raise ConfigError(loc.file, loc, message)


# --------------------------------------------------------------------------- wording


def _sections() -> dict[str, tuple[FieldSpec, ...]]:
    ctrl = (FieldSpec("name", "enum", default="fxt", enum=CONTROLLER_NAMES),
            *F.CONTROLLER[1:])
    return {"vehicle": F.VEHICLE, "controller": ctrl, "observer": F.observer_fields(),
            "loop": F.LOOP, "frame": F.FRAME, "safety": F.SAFETY}


def _specs_of(path: Path, root: Any) -> tuple[FieldSpec, ...] | None:
    """The field table of the mapping at ``path``."""
    if path == ():
        return F.TOP_LEVEL
    if len(path) == 1:
        return _sections().get(path[0])
    node = _get(root, path)
    kind = node.get("type") if isinstance(node, dict) else None
    if path[:2] == ("safety", "geofence") and len(path) == 2:
        return {"box": F.GEOFENCE_BOX, "cylinder": F.GEOFENCE_CYLINDER}.get(kind)
    if path[0] == "segments" and len(path) == 2:
        return F.SEGMENTS.get(kind)
    return None


def _get(root: Any, path: Path) -> Any:
    for p in path:
        try:
            root = root[p]
        except (KeyError, IndexError, TypeError):
            return None
    return root


def _spec_at(path: Path, root: Any) -> FieldSpec | None:
    """The spec of the value at ``path`` (a vector's element: a number with its bounds)."""
    idx: list[int] = []
    while path and isinstance(path[-1], int) and not (len(path) == 2 and path[0] == "segments"):
        idx.insert(0, path[-1])
        path = path[:-1]
    if not path:
        return None
    specs = _specs_of(path[:-1], root)
    spec = next((s for s in specs or () if s.name == path[-1]), None)
    if spec is None or not idx:
        return spec
    if spec.kind == "points" and len(idx) == 1:
        return spec
    return FieldSpec(spec.name, "number", spec.unit, exclusive_minimum=spec.exclusive_minimum,
                     minimum=spec.minimum, maximum=spec.maximum)


def _expected(spec: FieldSpec | None) -> str:
    return "a valid value" if spec is None else spec.expected()


def _value_error(path: Path, instance: Any, root: Any, locs: Locations, keyword: str):
    if path == ():
        return locs.at(path), f"expected a mapping, found {found(instance)}"
    if path == ("segments",):
        return locs.at(path), f"expected a list of at least one segment, found {found(instance)}"
    if path[:2] == ("controller", "gains") and len(path) == 3:
        # names and ranges are the gain class's (checked when the gains are made)
        return locs.at(path), f"expected a finite number, found {found(instance)}"
    spec = _spec_at(path, root)
    if spec is not None and spec.kind in ("mapping", "geofence"):
        what = "a mapping"
    else:
        what = _expected(spec)
    if spec is not None and spec.kind == "points" and keyword == "minItems" \
            and not isinstance(path[-1], int):
        what += " (at least one)"
    return locs.at(path), f"expected {what}, found {found(instance)}"


def _group(path: Path, names: list[str], instance: dict, locs: Locations):
    given = [n for n in names if n in instance]
    if len(given) > 1:
        return (locs.at(path + (given[1],), key=True),
                f"expected at most one of {given[0]} and {given[1]}, found both")
    alts = " or ".join(names)
    loc = locs.at(path)
    return (Location(loc.file, loc.line, f"{loc.path}.{alts}" if loc.path else alts),
            f"missing required field: expected {alts}, found neither")


def _typed(path: Path, instance: Any, branches: list[dict], root: Any, locs: Locations):
    """A ``oneOf`` of typed mappings (segments, geofence): pick the branch by ``type``."""
    kinds = [k for b in branches for k in b.get("properties", {}).get("type", {}).get("enum", [])]
    if not isinstance(instance, dict):
        what = "a mapping with a type field" if path[0] == "segments" else "a mapping"
        return locs.at(path), f"expected {what}, found {found(instance)}"
    if "type" not in instance:
        return (locs.at(path + ("type",)),
                f"missing required field: expected one of {', '.join(kinds)}, found nothing")
    for b in branches:
        if instance["type"] in b["properties"]["type"]["enum"]:
            return _first(_Validator(b).iter_errors(instance), path, root, locs)
    return (locs.at(path + ("type",)),
            f"expected one of {', '.join(kinds)}, found {found(instance['type'])}")


def _one_of(err, path: Path, root: Any, locs: Locations):
    branches = err.validator_value
    instance = err.instance
    if all(set(b) == {"required"} for b in branches):  # alternatives: exactly one of them
        return _group(path, [n for b in branches for n in b["required"]], instance, locs)
    if any("type" in b.get("properties", {}) for b in branches):
        return _typed(path, instance, branches, root, locs)
    # a mapping or the word auto (gains, observer)
    obj = next(b for b in branches if b.get("type") == "object")
    if isinstance(instance, dict):
        return _first(_Validator(obj).iter_errors(instance), path, root, locs)
    return locs.at(path), f"expected a mapping or auto, found {found(instance)}"


def _explain(err, base: Path, root: Any, locs: Locations):
    path = base + tuple(err.absolute_path)
    res = _explain_at(err, path, root, locs)
    return res if res is not None else (locs.at(path), f"expected a valid value, found {found(err.instance)}")


def _explain_at(err, path: Path, root: Any, locs: Locations):
    kw = err.validator
    if kw == "additionalProperties":
        props = list(err.schema.get("properties", {}))
        extra = next(k for k in err.instance if k not in props)
        near = difflib.get_close_matches(extra, props, n=1)
        hint = f" (did you mean {near[0]}?)" if near else ""
        return (locs.at(path + (extra,), key=True),
                f"unknown field{hint}; expected one of {', '.join(sorted(props))}")
    if kw == "required":
        name = next(n for n in err.validator_value if n not in err.instance)
        props = list(err.schema.get("properties", {}))
        if props:
            # a misspelt required field is also an unknown one: name the misspelling, not the
            # gap it leaves (the gap is reported at the mapping's first line, before it)
            extras = [k for k in err.instance if isinstance(k, str) and k not in props]
            near = difflib.get_close_matches(name, extras, n=1)
            if near:
                return (locs.at(path + (near[0],), key=True),
                        f"unknown field (did you mean {name}?); expected one of "
                        f"{', '.join(sorted(props))}")
        specs = _specs_of(path, root) or ()
        spec = next((s for s in specs if s.name == name), None)
        return (locs.at(path + (name,)),
                f"missing required field: expected {_expected(spec)}, found nothing")
    if kw == "not" and isinstance(err.validator_value, dict) and "required" in err.validator_value:
        if not isinstance(err.instance, dict):
            # a section left empty (``frame:`` with nothing after it) reads as null
            return locs.at(path), f"expected a mapping, found {found(err.instance)}"
        return _group(path, err.validator_value["required"], err.instance, locs)
    if kw == "oneOf":
        return _one_of(err, path, root, locs)
    return _value_error(path, err.instance, root, locs, kw)


def _first(errors, base: Path, root: Any, locs: Locations):
    """The explained error that comes first in the file (unknown fields before the rest)."""
    best = None
    for err in errors:
        loc, msg = _explain(err, base, root, locs)
        rank = (loc.line if loc.line is not None else math.inf,
                0 if msg.startswith("unknown field") else 1)
        if best is None or rank < best[0]:
            best = (rank, loc, msg)
    return None if best is None else (best[1], best[2])
