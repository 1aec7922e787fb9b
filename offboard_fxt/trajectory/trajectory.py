"""Segments -> one smooth trajectory ``Reference(t)`` (pure: no I/O, no clock).

:func:`build_trajectory` turns a sequence of segment descriptions (``segments.py``) into pieces
(``pieces.py``) that each start and end at rest, so position, velocity and acceleration are
continuous across every join. Curves (helix, circle, figure-eight) and CSV paths are entered by a
minimum-jerk line to their start point and flown with a smoothly ramped phase.

Yaw: every piece has a policy (fixed, follow the path, keep, CSV column). The yaw at a join is the
previous piece's final yaw; a new target is reached by a minimum-jerk blend
``psi = base(tau) + (psi_start - base(0)) (1 - s(tau/T_b))``, so yaw and its rate stay continuous.
``Reference.yaw_rad`` is continuous (unwrapped): it may leave ``[-pi, pi)`` after whole turns.
"""

from __future__ import annotations

import bisect
import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from offboard_fxt.frames import unwrap_near
from offboard_fxt.trajectory.pieces import (
    MINJERK_PEAK_SPEED,
    DescentPiece,
    Figure8Curve,
    HelixCurve,
    HoldPiece,
    MinJerkLine,
    PhaseCurve,
    Piece,
    SplinePiece,
    smoothstep,
)
from offboard_fxt.trajectory.segments import (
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
from offboard_fxt.types import Reference

MIN_MOVE_M = 1e-3
"""Moves shorter than this [m] are skipped (nothing to fly)."""


@dataclass
class _YawPlan:
    mode: str  # "keep" | "target"
    start_rad: float
    offset_rad: float = 0.0
    blend_s: float = 1.0
    base: object = None  # callable tau -> (yaw, rate, acc), continuous, or None
    grid_t: np.ndarray | None = None
    grid_yaw: np.ndarray | None = None
    const_rad: float | None = None

    def base_at(self, tau: float) -> tuple[float, float, float]:
        if self.const_rad is not None:
            return self.const_rad, 0.0, 0.0
        y, r, a = self.base(tau)
        if self.grid_t is not None:  # continuous determination of a wrapped angle
            ref = float(np.interp(tau, self.grid_t, self.grid_yaw))
            y = unwrap_near(y, ref)
        return y, r, a

    def at(self, tau: float) -> tuple[float, float, float]:
        if self.mode == "keep":
            return self.start_rad, 0.0, 0.0
        y, r, a = self.base_at(tau)
        s, ds, d2s, _ = smoothstep(tau / self.blend_s)
        Tb = self.blend_s
        return (
            y + self.offset_rad * (1.0 - s),
            r - self.offset_rad * ds / Tb,
            a - self.offset_rad * d2s / Tb**2,
        )


@dataclass
class _Entry:
    piece: Piece
    t0_s: float
    segment_index: int
    kind: str
    yaw: _YawPlan = field(default=None)
    landing_z_m: float | None = None  # a land segment's height_m (the ground it descends to)


class Trajectory:
    """A smooth reference over ``[0, duration_s]``, built by :func:`build_trajectory`.

    Before 0 it returns the start, after ``duration_s`` the final state at rest.
    """

    def __init__(self, entries: list[_Entry], start_pos_enu_m: np.ndarray, start_yaw_rad: float):
        self._entries = entries
        self._t0 = [e.t0_s for e in entries]
        self._start_pos = np.asarray(start_pos_enu_m, dtype=float)
        self._start_yaw = float(start_yaw_rad)
        self.duration_s: float = entries[-1].t0_s + entries[-1].piece.duration_s if entries else 0.0
        """Total duration [s]."""

    @property
    def joins_s(self) -> tuple[float, ...]:
        """Start times of every piece after the first [s] (where continuity matters)."""
        return tuple(self._t0[1:])

    @property
    def pieces(self) -> tuple[tuple[float, float, int, str], ...]:
        """``(t_start_s, duration_s, segment_index, kind)`` of every piece."""
        return tuple((e.t0_s, e.piece.duration_s, e.segment_index, e.kind) for e in self._entries)

    def _locate(self, t_s: float) -> tuple[_Entry, float] | None:
        if not self._entries:
            return None
        i = max(bisect.bisect_right(self._t0, t_s) - 1, 0)
        e = self._entries[i]
        return e, min(max(t_s - e.t0_s, 0.0), e.piece.duration_s)

    def segment_at(self, t_s: float) -> tuple[int, str]:
        """Index (in the mission's segment list) and kind of the segment flown at ``t_s`` [s].

        Entry transitions belong to the segment they lead into. Returns ``(-1, "none")`` for an
        empty trajectory.
        """
        loc = self._locate(t_s)
        if loc is None:
            return -1, "none"
        return loc[0].segment_index, loc[0].kind

    def sample(self, t_s: float) -> Reference:
        """Reference at time ``t_s`` [s] since the start of the trajectory.

        Parameters
        ----------
        t_s : float
            Time since the start [s]; clamped to ``[0, duration_s]``.

        Returns
        -------
        Reference
            Position [m], velocity [m/s], acceleration [m/s^2], jerk [m/s^3] in ENU, and yaw
            [rad] with its rate and acceleration; all finite.
        """
        loc = self._locate(t_s)
        if loc is None:
            return Reference(t_s=t_s, pos_enu_m=self._start_pos, yaw_rad=self._start_yaw)
        e, tau = loc
        p, v, a, j = e.piece.eval(tau)
        if t_s >= self.duration_s and e is self._entries[-1]:
            v, a, j = np.zeros(3), np.zeros(3), np.zeros(3)
        y, yr, ya = e.yaw.at(tau)
        return Reference(
            t_s=t_s,
            pos_enu_m=p,
            vel_enu_m_s=v,
            acc_enu_m_s2=a,
            yaw_rad=y,
            yaw_rate_rad_s=yr,
            yaw_acc_rad_s2=ya,
            jerk_enu_m_s3=j,
        )

    __call__ = sample

    def landing_height_at(self, t_s: float) -> float | None:
        """Height of the reference above the landing height at ``t_s`` [s] [m].

        The landing height is the ``height_m`` of a land that is the mission's last segment (one
        followed by others rests at its height and the mission goes on); the value is negative
        in its ground search below it, and None outside that segment. It is what
        :meth:`~offboard_fxt.control.step.ControlStep.update` takes as ``landing_height_m``.

        Parameters
        ----------
        t_s : float
            Time since the start [s] (after the end: the end's).

        Returns
        -------
        float or None
        """
        loc = self._locate(t_s)
        if loc is None or loc[0].landing_z_m is None:
            return None
        e, tau = loc
        return float(e.piece.eval(tau)[0][2]) - e.landing_z_m

    def time_at_rise(self, rise_m: float) -> float:
        """Time along the take-off [s] at which its reference has risen ``rise_m`` [m] above
        its start (0 when the trajectory does not start with a take-off or ``rise_m <= 0``;
        the take-off's end when it never rises that far).

        Where a vehicle that lifted off already stands on its take-off: the mission's clock
        starts there rather than at a reference still on the ground below it.
        """
        if not self._entries or self._entries[0].kind != "takeoff" or not rise_m > 0.0:
            return 0.0
        end = 0.0
        for e in self._entries:
            if e.kind != "takeoff":
                break
            end = e.t0_s + e.piece.duration_s
        z0 = float(self.sample(0.0).pos_enu_m[2])
        if float(self.sample(end).pos_enu_m[2]) - z0 <= rise_m:
            return end
        lo, hi = 0.0, end
        for _ in range(40):  # bisection on a monotonic climb: 1e-12 of the take-off's length
            mid = 0.5 * (lo + hi)
            if float(self.sample(mid).pos_enu_m[2]) - z0 < rise_m:
                lo = mid
            else:
                hi = mid
        return hi

    def sample_many(self, times_s: Sequence[float]) -> dict[str, np.ndarray]:
        """Sample at many times; returns arrays ``t, pos, vel, acc, jerk`` (N, 3), ``yaw, yaw_rate``."""
        refs = [self.sample(float(t)) for t in times_s]
        return {
            "t": np.asarray(times_s, dtype=float),
            "pos": np.array([r.pos_enu_m for r in refs]).reshape(-1, 3),
            "vel": np.array([r.vel_enu_m_s for r in refs]).reshape(-1, 3),
            "acc": np.array([r.acc_enu_m_s2 for r in refs]).reshape(-1, 3),
            "jerk": np.array([r.jerk_enu_m_s3 for r in refs]).reshape(-1, 3),
            "yaw": np.array([r.yaw_rad for r in refs]),
            "yaw_rate": np.array([r.yaw_rate_rad_s for r in refs]),
        }


def _line(p0: np.ndarray, p1: np.ndarray, speed_m_s: float | None, duration_s: float | None):
    d = float(np.linalg.norm(p1 - p0))
    if d < MIN_MOVE_M:
        return None
    T = duration_s if duration_s is not None else MinJerkLine.duration_for_speed(d, speed_m_s)
    return MinJerkLine(p0, p1, T)


def distance_to_polyline(points_enu_m, vertices_enu_m) -> np.ndarray:
    """Distance of each point to the polyline through ``vertices`` [m].

    Parameters
    ----------
    points_enu_m : array (N, 3)
        Points [m].
    vertices_enu_m : array (M, 3)
        Polyline vertices in order [m] (M >= 1).

    Returns
    -------
    array (N,)
        Distance of each point to the nearest point of any segment of the polyline [m].
    """
    X = np.atleast_2d(np.asarray(points_enu_m, dtype=float))
    V = np.atleast_2d(np.asarray(vertices_enu_m, dtype=float))
    if len(V) == 1:
        return np.linalg.norm(X - V[0], axis=1)
    A, B = V[:-1], V[1:]
    AB = B - A
    L2 = np.maximum(np.einsum("ij,ij->i", AB, AB), 1e-300)
    u = np.clip(np.einsum("nij,ij->ni", X[:, None, :] - A[None], AB) / L2, 0.0, 1.0)
    nearest = A[None] + u[..., None] * AB[None]
    return np.linalg.norm(X[:, None, :] - nearest, axis=2).min(axis=1)


WAYPOINT_REFINE_STEPS = 12
"""Most knot-insertion rounds of a smooth waypoint path (each halves the offending intervals)."""


def _stop_and_go(P: np.ndarray, speed_m_s, duration_s) -> list[Piece]:
    d = np.linalg.norm(np.diff(P, axis=0), axis=1)
    if duration_s is not None:
        T = duration_s * d / d.sum()
    else:
        T = [MinJerkLine.duration_for_speed(x, speed_m_s) for x in d]
    return [MinJerkLine(P[k], P[k + 1], float(T[k])) for k in range(len(d))]


def _knot_times(K: np.ndarray, corner: np.ndarray) -> np.ndarray:
    dt = np.linalg.norm(np.diff(K, axis=0), axis=1)
    # The end intervals start/stop at rest: give them more time so the speed profile is even.
    dt[0] *= 1.5
    dt[-1] *= 1.5
    return np.concatenate([[0.0], np.cumsum(dt)])


def _smooth_through(P: np.ndarray, max_dev_m: float) -> SplinePiece | None:
    """Quintic spline through the vertices ``P`` plus knots inserted on the polyline until the
    path stays within ``max_dev_m`` of it; None if that is not reached (caller stops and goes)."""
    K = P.copy()
    corner = np.zeros(len(K), dtype=bool)
    corner[[0, -1]] = True
    for _ in range(WAYPOINT_REFINE_STEPS + 1):
        t = _knot_times(K, corner)
        spl = SplinePiece(t, K)
        # 24 samples per knot interval resolve the spline's bulges (each is one quintic)
        ts = np.concatenate([np.linspace(t[k], t[k + 1], 24, endpoint=False) for k in range(len(t) - 1)])
        dev = distance_to_polyline(np.array([spl.eval(x)[0] for x in ts]), P).reshape(len(t) - 1, 24)
        bad = np.nonzero(dev.max(axis=1) > max_dev_m)[0]
        if bad.size == 0:
            return spl
        if len(K) + bad.size > 4000:
            return None
        mids = 0.5 * (K[bad] + K[bad + 1])
        K = np.insert(K, bad + 1, mids, axis=0)
        corner = np.insert(corner, bad + 1, False)
    return None


def _waypoint_spline(p0: np.ndarray, points: np.ndarray, speed_m_s, duration_s, path: str = "smooth",
                     max_deviation_m: float = 0.5) -> list[Piece]:
    P = np.vstack([p0[None, :], points])
    d = np.linalg.norm(np.diff(P, axis=0), axis=1)
    keep = np.concatenate([[True], d >= MIN_MOVE_M])  # drop repeated points
    P = P[keep]
    if len(P) < 2:  # every point is where the vehicle already is: nothing to fly
        return []
    spl = _smooth_through(P, max_deviation_m) if path == "smooth" else None
    if spl is None:
        return _stop_and_go(P, speed_m_s, duration_s)
    if duration_s is not None:
        scale = duration_s / spl.duration_s
    else:
        ts = np.linspace(0.0, spl.duration_s, 200 * (len(spl.times_s) - 1) + 1)
        vmax = max(float(np.linalg.norm(spl.eval(x)[1])) for x in ts)
        scale = vmax / speed_m_s  # speed scales as 1/scale under uniform time scaling
    return [SplinePiece(spl.times_s * scale, spl.knots_enu_m)]


def _curve_piece(seg) -> PhaseCurve:
    c = np.asarray(seg.centre_enu_m, dtype=float)
    if isinstance(seg, Figure8):
        curve = Figure8Curve(c, seg.half_width_m[0], seg.half_width_m[1], seg.rotation_rad)
    else:
        climb = getattr(seg, "climb_rate_m_s", 0.0) or 0.0
        curve = HelixCurve(c, seg.radius_m, seg.start_angle_rad, climb / seg.angular_rate_rad_s)
    return PhaseCurve(
        curve, seg.start_angle_rad, seg.angular_rate_rad_s, seg.duration_s, seg.ramp_s
    )


def _pieces_for(seg: SegmentBase, pos: np.ndarray, last: bool = True) -> list[Piece]:
    """Pieces flying ``seg`` from ``pos`` (at rest); ``last``: the mission's last segment (a
    land followed by others descends to its height and no further: the mission goes on)."""
    out: list[Piece | None] = []
    if isinstance(seg, Takeoff):
        out.append(_line(pos, np.array([pos[0], pos[1], seg.height_m]), seg.speed_m_s, None))
    elif isinstance(seg, Land):
        z_end = seg.height_m - (seg.ground_search_m if last else 0.0)
        if pos[2] - seg.height_m >= MIN_MOVE_M and pos[2] - z_end >= MIN_MOVE_M:
            out.append(DescentPiece(pos.copy(), z_end, seg.speed_m_s))
        else:  # a land that starts at or below its height is no descent: a line to it
            out.append(_line(pos, np.array([pos[0], pos[1], seg.height_m]), seg.speed_m_s, None))
    elif isinstance(seg, Hold):
        out.append(HoldPiece(pos.copy(), seg.duration_s))
    elif isinstance(seg, Goto):
        speed = seg.speed_m_s if seg.speed_m_s is not None else (None if seg.duration_s else 0.5)
        out.append(_line(pos, np.asarray(seg.point_enu_m, dtype=float), speed, seg.duration_s))
    elif isinstance(seg, Waypoints):
        out.extend(
            _waypoint_spline(
                pos,
                np.asarray(seg.points_enu_m, dtype=float).reshape(-1, 3),
                seg.speed_m_s,
                seg.duration_s,
                seg.path,
                seg.max_deviation_m,
            )
        )
    elif isinstance(seg, Helix | Figure8):
        curve = _curve_piece(seg)
        out.append(_line(pos, curve.start_pos_enu_m, seg.entry_speed_m_s, None))
        out.append(curve)
    elif isinstance(seg, CsvPath):
        t = np.asarray(seg.times_s, dtype=float)
        spl = SplinePiece(t - t[0], seg.points_enu_m, seg.yaw_samples_rad)
        out.append(_line(pos, spl.start_pos_enu_m, seg.entry_speed_m_s, None))
        out.append(spl)
    else:  # pragma: no cover - the loader only produces the kinds above
        raise ValueError(f"unknown segment type {type(seg).__name__}")
    return [p for p in out if p is not None and p.duration_s > 0]


def _yaw_plan(
    piece: Piece, policy: str, target_rad: float | None, start_rad: float, max_yaw_rate_rad_s: float
) -> _YawPlan:
    plan = _YawPlan(mode="target", start_rad=start_rad)
    if policy == "keep" or (policy == "fixed" and target_rad is None):
        plan.mode = "keep"
        return plan
    if policy == "fixed":
        plan.const_rad = unwrap_near(target_rad, start_rad)
    else:
        fn = piece.own_yaw if policy == "csv" and isinstance(piece, SplinePiece) else piece.heading
        if policy == "csv" and not isinstance(piece, SplinePiece):
            fn = piece.heading  # the entry line of a CSV path faces its direction of travel
        if fn(0.0) is None:
            plan.mode = "keep"
            return plan
        plan.base = fn
        if not isinstance(piece, SplinePiece):
            # wrapped heading (atan2): unwrap along a grid so the angle stays continuous
            n = max(int(piece.duration_s / 0.02), 2)
            gt = np.linspace(0.0, piece.duration_s, n + 1)
            gy = np.unwrap([fn(x)[0] for x in gt])
            plan.grid_t, plan.grid_yaw = gt, gy
            k = round((start_rad - gy[0]) / (2 * math.pi))
            plan.grid_yaw = gy + 2 * math.pi * k
        else:
            y0 = fn(0.0)[0]
            k = round((start_rad - y0) / (2 * math.pi))
            plan.base = _shifted(fn, 2 * math.pi * k)
    b0 = plan.base_at(0.0)[0]
    plan.offset_rad = start_rad - b0
    need = MINJERK_PEAK_SPEED * abs(plan.offset_rad) / max_yaw_rate_rad_s
    plan.blend_s = min(piece.duration_s, max(1.0, need))
    return plan


def _shifted(fn, shift):
    def g(tau):
        y, r, a = fn(tau)
        return y + shift, r, a

    return g


def build_trajectory(
    segments: Sequence[SegmentBase],
    *,
    start_pos_enu_m=(0.0, 0.0, 0.0),
    start_yaw_rad: float = 0.0,
    yaw_policy: str = "fixed",
    yaw_rad: float | None = None,
    max_yaw_rate_rad_s: float = math.radians(60.0),
) -> Trajectory:
    """Build the smooth trajectory of a segment list.

    Parameters
    ----------
    segments : sequence of SegmentBase
        Segments in flight order (see ``offboard_fxt.trajectory.segments``).
    start_pos_enu_m : array (3,)
        Position at the start [m] (the arming position is the origin of missions).
    start_yaw_rad : float
        Yaw at the start [rad, ENU].
    yaw_policy : {"fixed", "follow", "keep"}
        Default yaw policy for segments that do not set their own.
    yaw_rad : float or None
        Yaw of the ``fixed`` policy [rad]; None keeps ``start_yaw_rad``.
    max_yaw_rate_rad_s : float
        Peak yaw rate used to size yaw blends [rad/s] (blends last at least 1 s).

    Returns
    -------
    Trajectory
    """
    pos = np.asarray(start_pos_enu_m, dtype=float).reshape(3).copy()
    yaw = float(start_yaw_rad)
    t = 0.0
    entries: list[_Entry] = []
    for i, seg in enumerate(segments):
        policy = seg.yaw or yaw_policy
        target = seg.yaw_rad if seg.yaw_rad is not None else yaw_rad
        if seg.yaw_rad is not None and seg.yaw is None:
            policy = "fixed"
        for piece in _pieces_for(seg, pos, last=i == len(segments) - 1):
            plan = _yaw_plan(piece, policy, target, yaw, max_yaw_rate_rad_s)
            # the landing height is the last segment's only: a land followed by others rests
            # at its height and the mission goes on (no ground to meet there)
            ground = float(seg.height_m) if isinstance(seg, Land) and i == len(segments) - 1 else None
            entries.append(_Entry(piece, t, i, seg.kind, plan, ground))
            t += piece.duration_s
            pos = np.asarray(piece.end_pos_enu_m, dtype=float)
            yaw = plan.at(piece.duration_s)[0]
    return Trajectory(entries, np.asarray(start_pos_enu_m, dtype=float), start_yaw_rad)
