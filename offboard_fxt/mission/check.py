"""What a mission's path needs (speed, acceleration, tilt, thrust) and whether the limits allow it.

Tilt needed at a reference acceleration ``a`` is ``atan2(|a_xy|, g + a_z)`` (the thrust vector
must point along ``a + g e_z``); thrust needed is ``m |a + g e_z|``. The path is sampled every
``dt_s`` plus at every piece boundary.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from offboard_fxt.errors import ConfigError
from offboard_fxt.mission.model import Mission

MAX_SEGMENT_S = 3600.0
"""Longest segment accepted [s] (a guard against absurd inputs such as a speed of 1e-9 m/s)."""

MAX_DISTANCE_M = 10_000.0
"""Farthest point from the arming position accepted [m] (local flight)."""

GROUND_Z_M = 0.0
"""Lowest height a path may reach [m]: the take-off ground (heights are measured from the arming
position). A point below it is an error in every mission, with or without a geofence."""

MIN_FLIGHT_HEIGHT_M = 0.1
"""Lowest top of a path [m above the arming position]: a mission that never leaves the ground
(only land or hold segments) would arm, report success and do nothing."""

CHECK_DT_S = 0.02
"""Sampling step of the checks [s]; pieces last seconds, so 20 ms resolves every peak to < 0.1 %."""


@dataclass(frozen=True)
class SegmentStats:
    """What one segment needs (over its pieces, entry transitions included).

    Attributes
    ----------
    index : int
        Position in the mission's segment list.
    kind : str
        Segment kind.
    where : str
        Location in the source file.
    t_start_s, duration_s : float
        Start time and duration [s].
    length_m : float
        Path length [m].
    max_speed_m_s, max_acc_m_s2 : float
        Peaks of the reference speed [m/s] and acceleration [m/s^2].
    max_tilt_deg : float
        Peak tilt needed [deg].
    max_thrust_n : float
        Peak total thrust needed [N].
    max_yaw_rate_deg_s : float
        Peak yaw rate [deg/s].
    max_deviation_m : float
        Waypoints: largest distance of the path from the straight lines between its points
        (from the segment's start) [m]; 0 for other kinds.
    """

    index: int
    kind: str
    where: str
    t_start_s: float
    duration_s: float
    length_m: float
    max_speed_m_s: float
    max_acc_m_s2: float
    max_tilt_deg: float
    max_thrust_n: float
    max_yaw_rate_deg_s: float
    max_deviation_m: float = 0.0


@dataclass(frozen=True)
class Violation:
    """A limit the path exceeds: ``where`` (source location) and a one-line ``message``."""

    where: str
    field: str
    message: str


@dataclass(frozen=True)
class MissionSummary:
    """Result of :func:`summarize`."""

    mission: Mission
    segments: tuple[SegmentStats, ...]
    duration_s: float
    length_m: float
    max_speed_m_s: float
    max_acc_m_s2: float
    max_tilt_deg: float
    max_thrust_n: float
    violations: tuple[Violation, ...]
    lowest_z_m: float = 0.0
    """Lowest height of the path [m] (relative to the arming position)."""
    lowest_t_s: float = 0.0
    """When the path is lowest [s]."""
    max_deviation_m: float = 0.0
    """Largest distance of a waypoints path from the straight lines between its points [m]."""

    @property
    def ok(self) -> bool:
        """True when no limit is exceeded."""
        return not self.violations


def needed_tilt_deg(acc_enu_m_s2: np.ndarray, g_m_s2: float) -> np.ndarray:
    """Tilt needed to produce accelerations ``acc`` (N, 3) [m/s^2] -> (N,) [deg] (the total tilt
    that the control step limits: :func:`offboard_fxt.control.step.thrust_tilt_rad`)."""
    from offboard_fxt.control.step import thrust_tilt_rad

    return np.degrees(thrust_tilt_rad(np.atleast_2d(acc_enu_m_s2), g_m_s2))


def summarize(
    mission: Mission, *, dt_s: float = CHECK_DT_S, start_yaw_rad: float = 0.0
) -> MissionSummary:
    """Sample the mission's trajectory and compare what it needs with the limits.

    Parameters
    ----------
    mission : Mission
        A loaded mission.
    dt_s : float
        Sampling step [s].
    start_yaw_rad : float
        Yaw at arming [rad] (only yaw rates depend on it).

    Returns
    -------
    MissionSummary
    """
    try:
        traj = mission.trajectory(start_yaw_rad)
    except (OverflowError, ValueError, ZeroDivisionError, FloatingPointError) as exc:
        # only absurd combinations of in-range numbers get here (the schema bounds each one)
        raise ConfigError(
            mission.source_path,
            "",
            f"expected numbers from which a path can be "
            f"computed, found a combination that cannot ({exc})",
        ) from None
    v, s = mission.vehicle, mission.safety
    g, m = v.g_m_s2, v.mass_kg
    tilt_limit = mission.max_tilt_deg
    tilt_field = (
        "safety.max_tilt_deg" if s.max_tilt_deg <= v.max_tilt_deg else "vehicle.max_tilt_deg"
    )
    stats, viol = [], []
    lowest = (math.inf, 0.0)
    highest = -math.inf
    pieces = traj.pieces
    for i, sg in enumerate(mission.segments):
        own = [p for p in pieces if p[2] == i]
        where = mission.segment_where[i] if i < len(mission.segment_where) else f"segments[{i}]"
        if not own:
            stats.append(SegmentStats(i, sg.kind, where, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, m * g, 0.0))
            continue
        t0, t1 = own[0][0], own[-1][0] + own[-1][1]
        if not t1 - t0 <= MAX_SEGMENT_S:
            raise ConfigError(
                mission.source_path,
                where,
                f"expected a segment lasting at most {MAX_SEGMENT_S:g} s, found {t1 - t0:.4g} s",
            )
        n = max(int(math.ceil((t1 - t0) / dt_s)), 1)
        ts = np.unique(np.concatenate([np.linspace(t0, t1, n + 1), [p[0] for p in own]]))
        with np.errstate(all="ignore"):
            smp = traj.sample_many(ts)
        if not all(np.isfinite(a).all() for a in smp.values()):
            raise ConfigError(
                mission.source_path,
                where,
                "expected a path with finite values, "
                "found non-finite position, velocity or acceleration",
            )
        far = np.abs(smp["pos"]).max()
        if not far <= MAX_DISTANCE_M:
            raise ConfigError(
                mission.source_path,
                where,
                f"expected points within "
                f"{MAX_DISTANCE_M:g} m of the arming position, found {far:.4g} m",
            )
        highest = max(highest, float(smp["pos"][:, 2].max()))
        # a land segment's descent below its final height is the ground search: flown only
        # where the estimated height is off, and the ground stops the vehicle on the way
        search = sg.kind == "land" and smp["pos"][0, 2] > sg.height_m
        flown = smp["pos"][:, 2] >= sg.height_m - 1e-9 if search else np.ones(len(ts), dtype=bool)
        z_flown = np.where(flown, smp["pos"][:, 2], np.inf)
        k = int(np.argmin(z_flown))
        if z_flown[k] < lowest[0]:
            lowest = (float(z_flown[k]), float(ts[k]))
        if z_flown[k] < GROUND_Z_M - 1e-9:
            pt = ", ".join(f"{c:.2f}" for c in smp["pos"][k])
            viol.append(
                Violation(
                    where,
                    "ground",
                    f"goes below the take-off ground: point [{pt}] m at t = {ts[k]:.2f} s "
                    f"(heights are measured from the arming position; the lowest allowed is "
                    f"{GROUND_Z_M:g} m)",
                )
            )
        speed = np.linalg.norm(smp["vel"], axis=1)
        acc = np.linalg.norm(smp["acc"], axis=1)
        tilt = needed_tilt_deg(smp["acc"], g)
        thrust = m * np.linalg.norm(smp["acc"] + np.array([0.0, 0.0, g]), axis=1)
        length = float(np.sum(np.linalg.norm(np.diff(smp["pos"], axis=0), axis=1)))
        dev = 0.0
        if sg.kind == "waypoints":
            from offboard_fxt.trajectory.trajectory import distance_to_polyline

            poly = np.vstack([smp["pos"][:1], np.asarray(sg.points_enu_m, dtype=float).reshape(-1, 3)])
            dev = float(distance_to_polyline(smp["pos"], poly).max())
        st = SegmentStats(
            i,
            sg.kind,
            where,
            t0,
            t1 - t0,
            length,
            float(speed.max()),
            float(acc.max()),
            float(tilt.max()),
            float(thrust.max()),
            float(np.degrees(np.abs(smp["yaw_rate"]).max())),
            dev,
        )
        stats.append(st)
        k = int(speed.argmax())
        if speed[k] > s.max_speed_m_s + 1e-9:
            viol.append(
                Violation(
                    where,
                    "safety.max_speed_m_s",
                    f"needs a speed of {speed[k]:.3g} m/s at t = {ts[k]:.2f} s, above "
                    f"the limit safety.max_speed_m_s = {s.max_speed_m_s:g} m/s",
                )
            )
        k = int(tilt.argmax())
        if tilt[k] > tilt_limit + 1e-9:
            viol.append(
                Violation(
                    where,
                    tilt_field,
                    f"needs a tilt of {tilt[k]:.3g} deg at t = {ts[k]:.2f} s, above the "
                    f"limit {tilt_field} = {tilt_limit:g} deg",
                )
            )
        k = int(thrust.argmax())
        if thrust[k] > v.thrust_max_n + 1e-9:
            viol.append(
                Violation(
                    where,
                    "vehicle.thrust_max_n",
                    f"needs a thrust of {thrust[k]:.3g} N at t = {ts[k]:.2f} s, above "
                    f"vehicle.thrust_max_n = {v.thrust_max_n:.3g} N",
                )
            )
        if s.geofence is not None:
            for k, p in enumerate(smp["pos"]):
                if flown[k] and not s.geofence.contains(p):
                    pt = ", ".join(f"{c:.2f}" for c in p)
                    viol.append(
                        Violation(
                            where,
                            "safety.geofence",
                            f"leaves the geofence at t = {ts[k]:.2f} s: point [{pt}] m "
                            f"is outside the {s.geofence.describe()}",
                        )
                    )
                    break
    if mission.segments and not highest >= MIN_FLIGHT_HEIGHT_M:
        where = mission.segment_where[0] if mission.segment_where else "segments[0]"
        top = highest if math.isfinite(highest) else 0.0
        viol.insert(0, Violation(
            where, "ground",
            f"expected a path that leaves the ground (a takeoff to at least "
            f"{MIN_FLIGHT_HEIGHT_M:g} m), found one whose highest point is {top:.2f} m above "
            "the arming position: it would arm and do nothing"))
    return MissionSummary(
        mission=mission,
        segments=tuple(stats),
        duration_s=traj.duration_s,
        length_m=sum(x.length_m for x in stats),
        max_speed_m_s=max((x.max_speed_m_s for x in stats), default=0.0),
        max_acc_m_s2=max((x.max_acc_m_s2 for x in stats), default=0.0),
        max_tilt_deg=max((x.max_tilt_deg for x in stats), default=0.0),
        max_thrust_n=max((x.max_thrust_n for x in stats), default=0.0),
        violations=tuple(viol),
        lowest_z_m=lowest[0] if math.isfinite(lowest[0]) else 0.0,
        lowest_t_s=lowest[1],
        max_deviation_m=max((x.max_deviation_m for x in stats), default=0.0),
    )


def raise_on_violation(summary: MissionSummary) -> None:
    """Raise a :class:`ConfigError` for the first violation of ``summary`` (if any)."""
    if summary.violations:
        v = summary.violations[0]
        more = len(summary.violations) - 1
        tail = f" (and {more} more)" if more else ""
        raise ConfigError(summary.mission.source_path, v.where, v.message + tail)
