"""A small JSON Schema validator for the keywords the shipped mission schema uses.

(type, properties, additionalProperties, required, enum, const, minimum, maximum, allOf,
exclusiveMinimum, exclusiveMaximum, items, minItems, maxItems, oneOf, anyOf, not.)
"""

from __future__ import annotations

import math

_TYPES = {
    "object": lambda v: isinstance(v, dict),
    "array": lambda v: isinstance(v, list),
    "string": lambda v: isinstance(v, str),
    "number": lambda v: isinstance(v, int | float) and not isinstance(v, bool),
}


def errors(schema: dict, value, path: str = "$") -> list[str]:
    """List of violations of ``value`` against ``schema`` (empty = valid)."""
    out: list[str] = []
    t = schema.get("type")
    if t and not _TYPES[t](value):
        return [f"{path}: not {t}"]
    if t == "number" and not math.isfinite(value):
        return [f"{path}: not finite"]
    if "enum" in schema and value not in schema["enum"]:
        out.append(f"{path}: not in enum")
    if "const" in schema and value != schema["const"]:
        out.append(f"{path}: not const")
    if isinstance(value, int | float) and not isinstance(value, bool):
        if "minimum" in schema and value < schema["minimum"]:
            out.append(f"{path}: < minimum")
        if "maximum" in schema and value > schema["maximum"]:
            out.append(f"{path}: > maximum")
        if "exclusiveMinimum" in schema and value <= schema["exclusiveMinimum"]:
            out.append(f"{path}: <= exclusiveMinimum")
        if "exclusiveMaximum" in schema and value >= schema["exclusiveMaximum"]:
            out.append(f"{path}: >= exclusiveMaximum")
    if isinstance(value, dict):
        props = schema.get("properties", {})
        for k in schema.get("required", []):
            if k not in value:
                out.append(f"{path}.{k}: required")
        for k, v in value.items():
            if k in props:
                out += errors(props[k], v, f"{path}.{k}")
            elif schema.get("additionalProperties") is False:
                out.append(f"{path}.{k}: additional property")
            elif isinstance(schema.get("additionalProperties"), dict):
                out += errors(schema["additionalProperties"], v, f"{path}.{k}")
    if isinstance(value, list):
        if "minItems" in schema and len(value) < schema["minItems"]:
            out.append(f"{path}: too few items")
        if "maxItems" in schema and len(value) > schema["maxItems"]:
            out.append(f"{path}: too many items")
        if "items" in schema:
            for i, v in enumerate(value):
                out += errors(schema["items"], v, f"{path}[{i}]")
    if "oneOf" in schema:
        n = sum(not errors(s, value, path) for s in schema["oneOf"])
        if n != 1:
            out.append(f"{path}: matches {n} of oneOf")
    if "anyOf" in schema and not any(not errors(s, value, path) for s in schema["anyOf"]):
        out.append(f"{path}: matches none of anyOf")
    for sub in schema.get("allOf", []):
        out += errors(sub, value, path)
    if "not" in schema and not errors(schema["not"], value, path):
        out.append(f"{path}: matches not")
    return out
