"""The JSON Schema (draft 2020-12) of a mission file, generated from the field tables.

The shipped ``mission.schema.json`` is this module's output (a test regenerates it and compares);
``validate.py`` checks every mission against it. Run ``python -m offboard_fxt.mission.schema``
after changing a table in ``fields.py``.
"""

from __future__ import annotations

from offboard_fxt.fieldspec import REQUIRED, FieldSpec
from offboard_fxt.mission.fields import (
    CONTROLLER,
    FRAME,
    GEOFENCE_BOX,
    GEOFENCE_CYLINDER,
    LOOP,
    SAFETY,
    SEGMENTS,
    TOP_LEVEL,
    VEHICLE,
    observer_fields,
)


def _object(specs, extra: dict | None = None) -> dict:
    props = {s.name: s.json() for s in specs}
    out = {"type": "object", "additionalProperties": False, "properties": props}
    req = [s.name for s in specs if s.default is REQUIRED and not s.group]
    if req:
        out["required"] = req
    groups: dict[str, list[FieldSpec]] = {}
    for s in specs:
        if s.group:
            groups.setdefault(s.group, []).append(s)
    rules = []
    for members in groups.values():
        names = [m.name for m in members]
        if any(m.default is REQUIRED for m in members):  # exactly one of the alternatives
            rules.append({"oneOf": [{"required": [n]} for n in names]})
        elif len(names) > 1:  # at most one
            rules.append({"not": {"required": names}})
    if rules:
        out["allOf"] = rules
    if extra:
        out.update(extra)
    return out


def json_schema(controller_names: tuple[str, ...]) -> dict:
    """The JSON Schema (draft 2020-12) of a mission file, generated from the tables of ``fields.py``.

    Parameters
    ----------
    controller_names : tuple of str
        Allowed ``controller.name`` values.

    Returns
    -------
    dict
    """
    ctrl = list(CONTROLLER)
    ctrl[0] = FieldSpec(
        "name",
        "enum",
        default="fxt",
        enum=tuple(controller_names),
        description="Position controller.",
    )
    segs = []
    for kind, specs in SEGMENTS.items():
        specs = list(specs)
        specs[0] = FieldSpec(
            "type", "enum", default=REQUIRED, enum=(kind,), description="Segment kind."
        )
        segs.append(_object(specs))
    gains = {
        "type": "object",
        "additionalProperties": {"type": "number"},
        "description": "Gains of the chosen controller; names and ranges: "
        "offboard_fxt.control.config.gain_schema(name).",
    }
    top = _object(TOP_LEVEL)
    top["properties"].update(
        vehicle=_object(VEHICLE),
        controller=_object(ctrl),
        observer=_object(observer_fields()),
        loop=_object(LOOP),
        frame=_object(FRAME),
        safety=_object(SAFETY),
        segments={"type": "array", "minItems": 1, "items": {"oneOf": segs}},
    )
    auto = {"const": "auto", "description": "From the vehicle: offboard_fxt.control.tuning.flight_gains."}
    top["properties"]["controller"]["properties"]["gains"] = {"oneOf": [gains, auto]}
    top["properties"]["observer"] = {"oneOf": [top["properties"]["observer"], auto]}
    top["properties"]["safety"]["properties"]["geofence"] = {
        "oneOf": [_object(GEOFENCE_BOX), _object(GEOFENCE_CYLINDER)]
    }
    return {
        "$schema": "https://json-schema.org/draft/2020-12/schema",
        "$id": "https://offboard-fxt/mission.schema.json",
        "title": "offboard-fxt mission file",
        **top,
    }


SCHEMA_FILE = "mission.schema.json"
"""Name of the shipped JSON Schema, next to this module."""


def write_json_schema(path: str | None = None) -> str:
    """Regenerate the shipped JSON Schema file; returns its path.

    Run ``python -m offboard_fxt.mission.schema`` after changing the tables of ``fields.py``.
    """
    import json
    import os

    from offboard_fxt.control.config import CONTROLLER_NAMES

    path = path or os.path.join(os.path.dirname(__file__), SCHEMA_FILE)
    with open(path, "w", encoding="utf-8") as fh:
        json.dump(json_schema(CONTROLLER_NAMES), fh, indent=2)
        fh.write("\n")
    return path


if __name__ == "__main__":
    print(write_json_schema())
