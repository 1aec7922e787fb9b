"""Trajectory pieces and joins: continuity of p, v, a (and yaw), derivative consistency."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st

from offboard_fxt.frames import wrap_pi
from offboard_fxt.trajectory import (
    Circle,
    Figure8,
    Goto,
    Helix,
    Hold,
    Land,
    Takeoff,
    Waypoints,
    build_trajectory,
)
from offboard_fxt.trajectory.pieces import (
    MINJERK_PEAK_ACCEL,
    MINJERK_PEAK_SPEED,
    MinJerkLine,
    smoothstep,
    smoothstep_integral,
)

# Sampled jumps at a join are evaluated 1e-9 s either side: a smooth signal moves by at most
# (its derivative) * 2e-9 there, i.e. < 1e-7 for the derivatives of these paths (jerk < 50 m/s^3).
JUMP_TOL = 1e-7


def _jumps(traj, t):
    a, b = traj.sample(t - 1e-9), traj.sample(t + 1e-9)
    return (
        np.abs(a.pos_enu_m - b.pos_enu_m).max(),
        np.abs(a.vel_enu_m_s - b.vel_enu_m_s).max(),
        np.abs(a.acc_enu_m_s2 - b.acc_enu_m_s2).max(),
        abs(a.yaw_rad - b.yaw_rad),
    )


def test_smoothstep_goes_from_rest_to_rest_and_integrates_to_one_half():
    # GIVEN the minimum-jerk smoothstep WHEN evaluated at its ends THEN s, s', s'' are 0/1, 0, 0
    assert smoothstep(0.0)[:3] == (0.0, 0.0, 0.0)
    s1 = smoothstep(1.0)
    assert s1[0] == pytest.approx(1.0) and abs(s1[1]) < 1e-12 and abs(s1[2]) < 1e-12
    assert smoothstep_integral(1.0) == pytest.approx(0.5)


def test_minjerk_line_peak_speed_and_acceleration_are_the_closed_form_constants():
    # GIVEN a 3 m line over 2 s WHEN sampled finely THEN peaks are 1.875 D/T and 5.7735 D/T^2
    line = MinJerkLine(np.zeros(3), np.array([3.0, 0.0, 0.0]), 2.0)
    ts = np.linspace(0, 2.0, 20001)
    v = max(np.linalg.norm(line.eval(t)[1]) for t in ts)
    a = max(np.linalg.norm(line.eval(t)[2]) for t in ts)
    assert v == pytest.approx(MINJERK_PEAK_SPEED * 3.0 / 2.0, rel=1e-6)
    assert a == pytest.approx(MINJERK_PEAK_ACCEL * 3.0 / 4.0, rel=1e-4)  # grid of 0.1 ms


def test_goto_with_speed_reaches_exactly_that_peak_speed():
    # GIVEN goto at 1.2 m/s WHEN built THEN the peak reference speed is 1.2 m/s
    tr = build_trajectory([Takeoff(height_m=1.0), Goto(point_enu_m=(4.0, 3.0, 1.0), speed_m_s=1.2)])
    # the peak is at the middle of the line, which this odd-sized grid contains exactly
    t0, T = tr.pieces[1][0], tr.pieces[1][1]
    speed = np.linalg.norm(tr.sample_many(np.linspace(t0, t0 + T, 2001))["vel"], axis=1)
    assert speed.max() == pytest.approx(1.2, rel=1e-9)


def test_waypoint_spline_passes_through_every_point_and_respects_its_peak_speed():
    pts = ((2.0, 0.0, 1.5), (3.0, 2.0, 2.0), (1.0, 3.5, 2.5))
    tr = build_trajectory([Takeoff(height_m=1.5), Waypoints(points_enu_m=pts, speed_m_s=1.0)])
    ts = np.linspace(0, tr.duration_s, 20001)
    s = tr.sample_many(ts)
    for p in pts:  # THEN each waypoint is passed within 1 mm (it is an interpolating spline)
        assert np.linalg.norm(s["pos"] - np.array(p), axis=1).min() < 1e-3
    assert np.linalg.norm(s["vel"], axis=1).max() == pytest.approx(1.0, rel=1e-3)


def test_helix_steady_part_is_the_papers_spiral():
    # GIVEN the paper's spiral (x = cos 0.5t, y = sin 0.5t, z = 1 + 0.2t) as a helix segment
    h = Helix(
        centre_enu_m=(0, 0, 1),
        radius_m=1,
        angular_rate_rad_s=0.5,
        climb_rate_m_s=0.2,
        duration_s=24,
        ramp_s=2,
    )
    tr = build_trajectory([h], start_pos_enu_m=(1.0, 0.0, 1.0))
    # WHEN sampled in the steady part THEN speed is sqrt((r w)^2 + vz^2) and |a_xy| = r w^2
    r = tr.sample(10.0)
    assert np.linalg.norm(r.vel_enu_m_s) == pytest.approx(math.hypot(0.5, 0.2), rel=1e-12)
    assert np.linalg.norm(r.acc_enu_m_s2[:2]) == pytest.approx(0.25, rel=1e-12)
    assert math.hypot(r.pos_enu_m[0], r.pos_enu_m[1]) == pytest.approx(1.0, rel=1e-12)
    # the ramps sweep half the phase of full rate: theta(10) = 0.5 * (10 - 1)
    assert math.atan2(r.pos_enu_m[1], r.pos_enu_m[0]) == pytest.approx(wrap_pi(0.5 * 9.0))
    assert r.pos_enu_m[2] == pytest.approx(1.0 + 0.2 * 9.0, rel=1e-12)


EXAMPLE = [
    Takeoff(height_m=1.0, speed_m_s=0.5),
    Hold(duration_s=1.0),
    Helix(
        centre_enu_m=(0, 0, 1),
        radius_m=1,
        angular_rate_rad_s=0.5,
        climb_rate_m_s=0.2,
        duration_s=16,
        ramp_s=2,
    ),
    Waypoints(points_enu_m=((2, 0, 2), (2, 2, 2), (0, 2, 1.5)), speed_m_s=1.0, yaw="follow"),
    Figure8(centre_enu_m=(0, 0, 1.5), half_width_m=(1.5, 0.75), duration_s=15, yaw="follow"),
    Circle(
        centre_enu_m=(0, 0, 1.5), radius_m=1.0, angular_rate_rad_s=-0.6, duration_s=12, yaw_rad=3.0
    ),
    Goto(point_enu_m=(-1, -1, 1), duration_s=4.0, yaw="follow"),
    Land(),
]


def test_every_join_is_continuous_in_position_velocity_acceleration_and_yaw():
    tr = build_trajectory(EXAMPLE, yaw_rad=0.3)
    assert len(tr.joins_s) >= 9
    for t in tr.joins_s:
        dp, dv, da, dy = _jumps(tr, t)
        assert dp < JUMP_TOL and dv < JUMP_TOL and da < JUMP_TOL and dy < JUMP_TOL, t


def test_velocity_and_acceleration_match_numerical_derivatives_everywhere():
    tr = build_trajectory(EXAMPLE, yaw_rad=0.3)
    h = 1e-3
    ts = np.arange(h, tr.duration_s - h, 0.013)
    s, sp, sm = tr.sample_many(ts), tr.sample_many(ts + h), tr.sample_many(ts - h)
    # Central differences err by h^2/6 * snap inside a piece (< 1e-6 here). At a join the
    # acceleration is continuous but the jerk may jump (a minimum-jerk line starts with jerk
    # 60 D / T^3), which adds at most h |jerk jump| / 4 = 1e-3 * 2 / 4 = 5e-4 to the
    # acceleration check: hence 1e-3. A velocity or acceleration jump of 2 mm/s (2 mm/s^2) would
    # add 1e-3 and fail.
    assert np.abs((sp["pos"] - sm["pos"]) / (2 * h) - s["vel"]).max() < 1e-4
    assert np.abs((sp["vel"] - sm["vel"]) / (2 * h) - s["acc"]).max() < 1e-3
    joins = np.array(tr.joins_s)
    inside = np.abs(ts[:, None] - joins[None, :]).min(axis=1) > 2 * h
    jerk_fd = (sp["acc"] - sm["acc"]) / (2 * h)
    assert np.abs(jerk_fd - s["jerk"])[inside].max() < 1e-2
    # yaw rate: spline headings are C2, the same bound holds
    assert np.abs((sp["yaw"] - sm["yaw"]) / (2 * h) - s["yaw_rate"]).max() < 1e-3


def test_yaw_never_jumps_by_a_wrap_when_following_several_turns():
    # GIVEN three turns of a circle facing along the path WHEN sampled at 10 ms THEN yaw
    # changes by at most rate * dt per sample (0.6 rad/s * 0.01 s), never by 2 pi
    c = Circle(
        centre_enu_m=(0, 0, 1),
        radius_m=1,
        angular_rate_rad_s=0.6,
        duration_s=3 * 2 * math.pi / 0.6 + 4,
        ramp_s=2,
        yaw="follow",
    )
    tr = build_trajectory([c], start_pos_enu_m=(1, 0, 1), start_yaw_rad=math.pi / 2)
    y = tr.sample_many(np.arange(0, tr.duration_s, 0.01))["yaw"]
    assert np.abs(np.diff(y)).max() < 0.6 * 0.01 * 1.01
    assert y[-1] - y[0] == pytest.approx(0.6 * (tr.duration_s - 2.0), rel=1e-3)  # 3+ turns


def test_segment_at_reports_the_segment_of_entry_transitions_and_clamps_at_the_ends():
    tr = build_trajectory(EXAMPLE)
    kinds = [tr.segment_at(t + 1e-6)[1] for t, *_ in tr.pieces]
    assert kinds[:4] == ["takeoff", "hold", "helix", "helix"]  # entry line belongs to the helix
    assert tr.segment_at(-5.0) == (0, "takeoff")
    assert tr.segment_at(tr.duration_s + 5.0) == (len(EXAMPLE) - 1, "land")
    end = tr.sample(tr.duration_s + 5.0)
    assert not end.vel_enu_m_s.any() and not end.acc_enu_m_s2.any()


_point = st.tuples(*(st.floats(-5, 5, allow_nan=False),) * 2, st.floats(0.5, 4, allow_nan=False))


@st.composite
def _segments(draw):
    segs = [Takeoff(height_m=draw(st.floats(0.5, 3)), speed_m_s=draw(st.floats(0.2, 2)))]
    for _ in range(draw(st.integers(1, 4))):
        k = draw(st.sampled_from(["goto", "hold", "waypoints", "circle", "figure8"]))
        yaw = draw(st.sampled_from([None, "follow", "keep", "fixed"]))
        yaw_rad = draw(st.floats(-10, 10)) if yaw == "fixed" else None
        if k == "goto":
            segs.append(
                Goto(
                    point_enu_m=draw(_point),
                    speed_m_s=draw(st.floats(0.2, 2)),
                    yaw=yaw,
                    yaw_rad=yaw_rad,
                )
            )
        elif k == "hold":
            segs.append(Hold(duration_s=draw(st.floats(0.1, 3)), yaw=yaw, yaw_rad=yaw_rad))
        elif k == "waypoints":
            pts = draw(st.lists(_point, min_size=1, max_size=4))
            segs.append(
                Waypoints(
                    points_enu_m=tuple(pts),
                    speed_m_s=draw(st.floats(0.3, 2)),
                    yaw=yaw,
                    yaw_rad=yaw_rad,
                )
            )
        else:
            cls = Circle if k == "circle" else Figure8
            kw = (
                dict(radius_m=draw(st.floats(0.3, 3)))
                if k == "circle"
                else dict(half_width_m=(draw(st.floats(0.3, 3)), draw(st.floats(0.3, 3))))
            )
            rate = draw(st.floats(0.2, 1.0)) * draw(st.sampled_from([-1, 1]))
            ramp = draw(st.floats(0.5, 3))
            segs.append(
                cls(
                    centre_enu_m=draw(_point),
                    angular_rate_rad_s=rate,
                    ramp_s=ramp,
                    duration_s=2 * ramp + draw(st.floats(0, 10)),
                    start_angle_rad=draw(st.floats(-4, 4)),
                    yaw=yaw,
                    yaw_rad=yaw_rad,
                    **kw,
                )
            )
    segs.append(Land())
    return segs


@settings(max_examples=25, deadline=None)
@given(_segments(), st.floats(-4, 4))
def test_any_segment_sequence_joins_continuously_and_stays_finite(segs, yaw0):
    # GIVEN any sequence of segments WHEN built THEN no join jumps and every sample is finite
    tr = build_trajectory(segs, start_yaw_rad=yaw0)
    eps = 1e-9
    for t in tr.joins_s:
        a, b = tr.sample(t - eps), tr.sample(t + eps)

        # A continuous signal moves by at most sup|its derivative| * 2 eps across the join; the
        # derivative is sampled on both sides (a short minimum-jerk line can have a jerk of 1e5
        # m/s^3 at its ends), doubled for margin, plus 1e-12 for rounding of positions ~10 m.
        def tol(d1, d2):
            return 4 * eps * (1 + max(np.abs(d1).max(), np.abs(d2).max())) + 1e-12

        assert np.abs(a.pos_enu_m - b.pos_enu_m).max() < tol(a.vel_enu_m_s, b.vel_enu_m_s)
        assert np.abs(a.vel_enu_m_s - b.vel_enu_m_s).max() < tol(a.acc_enu_m_s2, b.acc_enu_m_s2)
        assert np.abs(a.acc_enu_m_s2 - b.acc_enu_m_s2).max() < tol(a.jerk_enu_m_s3, b.jerk_enu_m_s3)
        assert abs(a.yaw_rad - b.yaw_rad) < tol(a.yaw_rate_rad_s, b.yaw_rate_rad_s)
    s = tr.sample_many(np.linspace(0, tr.duration_s, 400))
    assert all(np.isfinite(v).all() for v in s.values())


# --------------------------------------------------------------------------- waypoint paths
from offboard_fxt.trajectory.trajectory import distance_to_polyline  # noqa: E402

RECT_H = 5.0
RECT = ((16.7, 0.0, RECT_H), (16.7, 20.6, RECT_H), (0.0, 20.6, RECT_H))
"""A QGroundControl-like plan: take off, three waypoints around a 16.7 m x 20.6 m rectangle."""


def _waypoint_samples(path, max_dev=0.5, pts=RECT, speed=2.0):
    tr = build_trajectory([Takeoff(height_m=RECT_H), Waypoints(points_enu_m=pts, speed_m_s=speed, path=path,
                                                               max_deviation_m=max_dev), Land(height_m=0.0)])
    ts = np.arange(0.0, tr.duration_s, 0.01)
    s = tr.sample_many(ts)
    on = np.array([tr.segment_at(t)[1] == "waypoints" for t in ts])
    return s, on, tr


def test_smooth_waypoints_stay_within_the_stated_distance_of_the_polyline():
    """GIVEN take-off and three waypoints around a 16.7 x 20.6 m rectangle at 2 m/s
    THEN the default smooth path stays within its max_deviation_m (0.5 m) of the straight lines
    from the take-off point through the waypoints, and never passes behind home by more than
    that (before: the plain quintic spline left the rectangle by 5.1 m and passed 2.1 m behind
    home); it still passes through every waypoint and keeps its peak speed."""
    s, on, _ = _waypoint_samples("smooth")
    poly = np.array([(0.0, 0.0, RECT_H), *RECT])
    dev = distance_to_polyline(s["pos"][on], poly)
    assert dev.max() <= 0.5
    assert s["pos"][:, 1].min() >= -0.5 and s["pos"][:, 0].min() >= -0.5
    for w in RECT:
        assert np.linalg.norm(s["pos"] - np.array(w), axis=1).min() < 0.02
    assert np.linalg.norm(s["vel"], axis=1).max() == pytest.approx(2.0, rel=0.01)


def test_stop_waypoints_fly_the_polyline_exactly_and_stop_at_each_point():
    """GIVEN the same plan with ``path: stop``
    THEN the path is the polyline (distance < 1 um) and the vehicle is at rest at each waypoint."""
    s, on, tr = _waypoint_samples("stop")
    poly = np.array([(0.0, 0.0, RECT_H), *RECT])
    assert distance_to_polyline(s["pos"][on], poly).max() < 1e-6
    for w in RECT:
        k = int(np.linalg.norm(s["pos"] - np.array(w), axis=1).argmin())
        assert np.linalg.norm(s["vel"][k]) < 0.01


def test_distance_to_polyline_of_known_points():
    """Point-to-polyline distances with known answers (perpendicular foot, end cap, vertex)."""
    V = np.array([[0, 0, 0], [10, 0, 0], [10, 10, 0]], dtype=float)
    X = np.array([[5, 3, 0], [-4, 0, 3], [12, 5, 0], [11, 11, 0]], dtype=float)
    np.testing.assert_allclose(distance_to_polyline(X, V), [3.0, 5.0, 2.0, math.sqrt(2)])


def test_default_waypoint_deviation_bound_is_half_a_metre():
    """The documented defaults, asserted exactly."""
    w = Waypoints(points_enu_m=((1, 0, 1),))
    assert (w.path, w.max_deviation_m) == ("smooth", 0.5)


@settings(max_examples=12, deadline=None)
@given(pts=st.lists(st.tuples(st.floats(-15, 15), st.floats(-15, 15), st.floats(1, 8)), min_size=2, max_size=5),
       bound=st.sampled_from([0.2, 0.5, 1.0]))
@example(pts=[(0.0, 0.0, 2.0), (0.0, 0.0, 2.0)], bound=0.2)  # every point at the start
def test_any_smooth_waypoint_path_keeps_its_bound(pts, bound):
    """Property: for any waypoints (2-5 points within 15 m, 1-8 m up), the smooth path stays
    within its bound of the polyline (sampled at 10 ms, finer than the 24 checks per knot interval
    the construction uses; 2 % slack for that sampling difference)."""
    tr = build_trajectory([Takeoff(height_m=2.0), Waypoints(points_enu_m=tuple(pts), speed_m_s=2.0,
                                                            max_deviation_m=bound)])
    ts = np.arange(0.0, tr.duration_s, 0.01)
    s = tr.sample_many(ts)
    on = np.array([tr.segment_at(t)[1] == "waypoints" for t in ts])
    poly = np.array([(0.0, 0.0, 2.0), *pts])
    if not on.any():
        # every waypoint where the vehicle already is: the segment has nothing to fly
        from offboard_fxt.trajectory.trajectory import MIN_MOVE_M

        assert np.all(np.linalg.norm(np.diff(poly, axis=0), axis=1) < MIN_MOVE_M), pts
        return
    assert distance_to_polyline(s["pos"][on], poly).max() <= bound * 1.02


def test_waypoints_all_at_the_start_fly_nothing_and_the_path_goes_on():
    """GIVEN waypoints that all repeat the take-off's end point (the case a property search
    found) WHEN built THEN the waypoint segment is empty (nothing to fly) and the mission is the
    take-off alone, its end held."""
    tr = build_trajectory([Takeoff(height_m=2.0), Waypoints(points_enu_m=((0.0, 0.0, 2.0), (0.0, 0.0, 2.0)))])
    only = build_trajectory([Takeoff(height_m=2.0)])
    assert tr.duration_s == only.duration_s
    assert np.allclose(tr.sample(tr.duration_s).pos_enu_m, (0.0, 0.0, 2.0))


def test_land_descends_at_its_speed_through_the_landing_height_and_stops_a_search_below_it():
    """GIVEN a land from 2 m at 0.5 m/s with the default ground search (1 m) WHEN sampled THEN
    it crosses the landing height (0) at exactly 0.5 m/s (an estimate that is off still finds
    its ground at that speed), never descends faster, ramps at 0.5 m/s^2 at most, and ends at
    rest 1 m below the landing height."""
    tr = build_trajectory([Takeoff(height_m=2.0, speed_m_s=0.5), Land(speed_m_s=0.5)])
    t0 = next(t0 for t0, _, i, _ in tr.pieces if i == 1)
    ts = np.linspace(t0, tr.duration_s, 40001)
    s = tr.sample_many(ts)
    z, vz, az = s["pos"][:, 2], s["vel"][:, 2], s["acc"][:, 2]
    k = int(np.argmin(np.abs(z)))
    assert vz[k] == pytest.approx(-0.5, abs=1e-9)
    assert vz.min() >= -0.5 - 1e-12
    assert np.abs(az).max() == pytest.approx(0.5, rel=1e-3)
    assert z[-1] == pytest.approx(-1.0, abs=1e-9) and abs(vz[-1]) < 1e-12 and abs(az[-1]) < 1e-9


@given(start=st.floats(0.05, 20.0), speed=st.floats(0.05, 3.0), search=st.floats(0.0, 5.0))
@settings(max_examples=60, deadline=None)
def test_any_land_is_a_descent_from_rest_to_rest_within_its_speed(start, speed, search):
    # a land from any height at any speed: monotone down, at most its speed, rest at both ends
    # at height - search (a drop too short for the two ramps lowers the cruise speed instead)
    tr = build_trajectory([Takeoff(height_m=start, speed_m_s=1.0), Land(speed_m_s=speed, ground_search_m=search)])
    t0 = next(t0 for t0, _, i, _ in tr.pieces if i == 1)
    ts = np.linspace(t0, tr.duration_s, 4001)
    s = tr.sample_many(ts)
    assert np.all(np.diff(s["pos"][:, 2]) <= 1e-12)
    assert s["vel"][:, 2].min() >= -speed - 1e-9
    assert s["pos"][-1, 2] == pytest.approx(-search, abs=1e-9)
    assert abs(s["vel"][0, 2]) < 1e-12 and abs(s["vel"][-1, 2]) < 1e-12


def test_a_land_followed_by_other_segments_stops_at_its_height():
    """GIVEN a land to 0.5 m followed by a take-off (a land is not always the end) WHEN built THEN
    that land rests at 0.5 m (the ground search is the last segment's: going on below would put
    a vehicle on the ground and end the mission there), where the same land as the last segment
    rests 1 m below its height."""
    mid = build_trajectory([Takeoff(height_m=2.0), Land(height_m=0.5), Takeoff(height_m=1.5)])
    t_end = next(t0 + d for t0, d, i, _ in mid.pieces if i == 1)
    assert mid.sample(t_end).pos_enu_m[2] == pytest.approx(0.5, abs=1e-9)
    last = build_trajectory([Takeoff(height_m=2.0), Land(height_m=0.5)])
    assert last.sample(last.duration_s).pos_enu_m[2] == pytest.approx(-0.5, abs=1e-9)


def test_the_landing_height_is_the_references_height_above_the_land_segments_own():
    """In a land segment to 0.5 m: the reference's height less 0.5 (1.5 at its start, negative
    in the ground search below); None in the take-off and the hold."""
    tr = build_trajectory([Takeoff(height_m=2.0, speed_m_s=1.0), Hold(duration_s=1.0),
                           Land(height_m=0.5, speed_m_s=0.5, ground_search_m=1.0)])
    t_land = next(t0 for t0, _, _, kind in tr.pieces if kind == "land")
    assert tr.landing_height_at(0.5 * t_land) is None
    assert tr.landing_height_at(t_land - 0.5) is None
    for t in np.linspace(t_land, tr.duration_s, 25):
        assert tr.landing_height_at(t) == pytest.approx(float(tr.sample(t).pos_enu_m[2]) - 0.5, abs=1e-12)
    assert tr.landing_height_at(t_land) == pytest.approx(1.5, abs=1e-9)
    assert tr.landing_height_at(tr.duration_s) == pytest.approx(-1.0, abs=1e-9)


def test_a_land_followed_by_other_segments_has_no_landing_height():
    """Only the mission's last land meets the ground: one followed by a take-off rests at its
    height and the mission goes on, so the step is told of no landing there."""
    tr = build_trajectory([Takeoff(height_m=2.0), Land(height_m=0.5), Takeoff(height_m=1.5), Land()])
    for t0, d, i, kind in tr.pieces:
        if kind == "land":
            h = tr.landing_height_at(t0 + 0.5 * d)
            assert (h is None) if i == 1 else h == pytest.approx(float(tr.sample(t0 + 0.5 * d).pos_enu_m[2]), abs=1e-12)
