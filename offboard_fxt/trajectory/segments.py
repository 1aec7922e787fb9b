"""Segment descriptions: what a mission asks to fly, as typed frozen data (SI units, ENU).

These are the validated output of the mission loader and the input of
:func:`offboard_fxt.trajectory.build_trajectory`. Positions are local ENU metres relative to the
position at arming (z = height above the arming position). Angles are radians here; files may
state them in degrees (``_deg`` keys), the loader converts.

Yaw policy per segment (``yaw``): ``"fixed"`` (hold ``yaw_rad``, or the mission's yaw when None),
``"follow"`` (face the direction of travel), ``"keep"`` (keep the yaw the segment starts with),
``"csv"`` (the CSV yaw column), or None to use the mission's policy.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

YAW_POLICIES = ("fixed", "follow", "keep", "csv")


@dataclass(frozen=True)
class SegmentBase:
    """Fields every segment has.

    Attributes
    ----------
    yaw : str or None
        Yaw policy of the segment (see module docstring); None = the mission's.
    yaw_rad : float or None
        Yaw for the ``fixed`` policy [rad, ENU: 0 = east, counter-clockwise].
    line : int
        Line of the segment in its source file (0 when unknown), for messages.
    """

    yaw: str | None = None
    yaw_rad: float | None = None
    line: int = 0

    kind = "segment"


@dataclass(frozen=True)
class Takeoff(SegmentBase):
    """Climb vertically to ``height_m`` [m above arming] at peak speed ``speed_m_s`` [m/s]."""

    height_m: float = 1.0
    speed_m_s: float = 0.5
    kind = "takeoff"


@dataclass(frozen=True)
class Hold(SegmentBase):
    """Hold the current position for ``duration_s`` [s]."""

    duration_s: float = 1.0
    kind = "hold"


@dataclass(frozen=True)
class Goto(SegmentBase):
    """Fly a straight minimum-jerk line to ``point_enu_m``; peak ``speed_m_s`` or ``duration_s``."""

    point_enu_m: tuple[float, float, float] = (0.0, 0.0, 1.0)
    speed_m_s: float | None = None
    duration_s: float | None = None
    kind = "goto"


@dataclass(frozen=True)
class Waypoints(SegmentBase):
    """Pass through ``points_enu_m``, starting and ending at rest.

    ``path="smooth"``: one minimum-jerk quintic spline through the points, with extra knots on
    the straight lines between them wherever it would stray farther than ``max_deviation_m``
    [m] from that polyline. ``path="stop"``: a minimum-jerk straight line to each point,
    stopping there (exactly the polyline). Exactly one of ``speed_m_s`` (the peak speed) or
    ``duration_s`` (of the whole segment).
    """

    points_enu_m: tuple[tuple[float, float, float], ...] = ()
    speed_m_s: float | None = None
    duration_s: float | None = None
    path: str = "smooth"
    max_deviation_m: float = 0.5
    kind = "waypoints"


@dataclass(frozen=True)
class Helix(SegmentBase):
    """The paper's cylindrical spiral (control-law.md section 13).

    ``p = centre + (r cos th, r sin th, climb_rate/omega * (th - start_angle))``, ``th' = omega``
    after a minimum-jerk phase ramp of ``ramp_s``; the phase ramps down again over the last
    ``ramp_s``. ``duration_s`` includes both ramps. The vehicle is first brought to the start
    point (at rest) by a minimum-jerk line at ``entry_speed_m_s``.
    """

    centre_enu_m: tuple[float, float, float] = (0.0, 0.0, 1.0)
    radius_m: float = 1.0
    angular_rate_rad_s: float = 0.5
    climb_rate_m_s: float = 0.0
    start_angle_rad: float = 0.0
    duration_s: float = 10.0
    ramp_s: float = 2.0
    entry_speed_m_s: float = 0.5
    kind = "helix"


@dataclass(frozen=True)
class Circle(Helix):
    """A helix with zero climb rate (same fields, ``climb_rate_m_s`` = 0)."""

    kind = "circle"


@dataclass(frozen=True)
class Figure8(SegmentBase):
    """Lemniscate of Gerono ``centre + R(rotation) (ax sin th, ay sin 2th)``, horizontal.

    ``half_width_m = (ax, ay)`` [m]; ``angular_rate_rad_s`` is the phase rate (one loop per
    ``2 pi / omega`` s); ramps and entry as for :class:`Helix`.
    """

    centre_enu_m: tuple[float, float, float] = (0.0, 0.0, 1.0)
    half_width_m: tuple[float, float] = (1.0, 0.5)
    rotation_rad: float = 0.0
    angular_rate_rad_s: float = 0.5
    start_angle_rad: float = 0.0
    duration_s: float = 10.0
    ramp_s: float = 2.0
    entry_speed_m_s: float = 0.5
    kind = "figure8"


@dataclass(frozen=True)
class CsvPath(SegmentBase):
    """A sampled trajectory resampled by a clamped quintic spline (rest at both ends).

    ``times_s`` strictly increasing (shifted to start at 0), ``points_enu_m`` (N, 3) and an
    optional unwrapped ``yaw_samples_rad`` (N,). ``path`` is the source CSV (for messages).
    """

    path: str = ""
    times_s: tuple[float, ...] = ()
    points_enu_m: tuple[tuple[float, float, float], ...] = ()
    yaw_samples_rad: tuple[float, ...] | None = None
    entry_speed_m_s: float = 0.5
    kind = "csv"


@dataclass(frozen=True)
class Land(SegmentBase):
    """Descend vertically at ``speed_m_s`` to ``height_m`` (default 0 = the arming height) and on
    below it by up to ``ground_search_m``, until the ground stops the vehicle.

    The height is the estimate's, which wanders from the truth (PX4 SIH's EKF2: 0.2-0.8 m over a
    minute): the descent keeps its speed through ``height_m`` so that a vehicle whose ground is
    lower than its estimate says still reaches it (the touchdown is decided by the ground's stop,
    :class:`~offboard_fxt.control.robust.TouchdownDetector`), and slows to rest
    ``ground_search_m`` below (0: at ``height_m``). The search is the mission's last segment's:
    a land followed by other segments rests at ``height_m`` and the mission goes on.
    """

    height_m: float = 0.0
    speed_m_s: float = 0.3
    ground_search_m: float = 1.0
    kind = "land"


SEGMENT_TYPES: dict[str, type[SegmentBase]] = {
    c.kind: c for c in (Takeoff, Hold, Goto, Waypoints, Helix, Circle, Figure8, CsvPath, Land)
}
"""Segment kind (as written in a mission file) -> its dataclass."""


def as_points(points) -> np.ndarray:
    """Tuple-of-tuples points -> (N, 3) float array."""
    return np.asarray(points, dtype=float).reshape(-1, 3)
