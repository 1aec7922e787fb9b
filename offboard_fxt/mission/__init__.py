"""Mission files: schema, loader, limit checks and QGroundControl import.

``load_mission(path) -> Mission``; ``Mission.trajectory(start_yaw_rad) -> Trajectory``;
``summarize(mission) -> MissionSummary``. See ``docs/missions.md`` for the format.

The names below are imported when first used, so a module that needs only the field tables
(``offboard_fxt.mission.fields``: a command line's option bounds) does not load the loader, the
schema validator and the checks with them.
"""

import importlib

_WHERE = {
    "MissionSummary": "check", "SegmentStats": "check", "Violation": "check", "summarize": "check",
    "load_mission": "loader", "parse_mission_text": "loader",
    "ControllerConfig": "model", "FrameConfig": "model", "GeofenceBox": "model",
    "GeofenceCylinder": "model", "Mission": "model", "SafetyConfig": "model", "VehicleConfig": "model",
}

__all__ = sorted(_WHERE)


def __getattr__(name: str):
    if name in _WHERE:
        value = getattr(importlib.import_module(f"{__name__}.{_WHERE[name]}"), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
