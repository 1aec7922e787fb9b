"""Smooth references from mission segments: ``build_trajectory(segments) -> Trajectory``.

``Trajectory.sample(t_s) -> Reference`` is continuous in position, velocity and acceleration
across every segment join; ``Trajectory.segment_at(t_s) -> (index, kind)`` names the phase.
"""

from offboard_fxt.trajectory.segments import (
    SEGMENT_TYPES,
    Circle,
    CsvPath,
    Figure8,
    Goto,
    Helix,
    Hold,
    Land,
    SegmentBase,
    Takeoff,
    Waypoints,
)
from offboard_fxt.trajectory.trajectory import Trajectory, build_trajectory

__all__ = [
    "SEGMENT_TYPES",
    "Circle",
    "CsvPath",
    "Figure8",
    "Goto",
    "Helix",
    "Hold",
    "Land",
    "SegmentBase",
    "Takeoff",
    "Trajectory",
    "Waypoints",
    "build_trajectory",
]
