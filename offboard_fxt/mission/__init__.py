"""Mission files: schema, loader, limit checks and QGroundControl import.

``load_mission(path) -> Mission``; ``Mission.trajectory(start_yaw_rad) -> Trajectory``;
``summarize(mission) -> MissionSummary``. See ``docs/missions.md`` for the format.
"""

from offboard_fxt.mission.check import MissionSummary, SegmentStats, Violation, summarize
from offboard_fxt.mission.loader import load_mission, parse_mission_text
from offboard_fxt.mission.model import (
    ControllerConfig,
    FrameConfig,
    GeofenceBox,
    GeofenceCylinder,
    Mission,
    SafetyConfig,
    VehicleConfig,
)

__all__ = [
    "ControllerConfig",
    "FrameConfig",
    "GeofenceBox",
    "GeofenceCylinder",
    "Mission",
    "MissionSummary",
    "SafetyConfig",
    "SegmentStats",
    "VehicleConfig",
    "Violation",
    "load_mission",
    "parse_mission_text",
    "summarize",
]
