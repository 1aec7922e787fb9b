"""QGroundControl import: geodesy against known values, item mapping, refusals and warnings."""

from __future__ import annotations

import json
import math
import os

import numpy as np
import pytest

from offboard_fxt.errors import ConfigError
from offboard_fxt.mission import load_mission
from offboard_fxt.mission.loader import mission_from_text
from offboard_fxt.mission.qgc import convert, vehicle_defaults

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
PLAN = os.path.join(ROOT, "missions", "survey_box.plan")


def _plan(items, home=(0.0, 0.0, 100.0), hover=2.0):
    full = []
    for cmd, frame, params in items:
        full.append(
            {
                "type": "SimpleItem",
                "command": cmd,
                "frame": frame,
                "params": params,
                "autoContinue": True,
                "doJumpId": len(full) + 1,
            }
        )
    return json.dumps(
        {
            "fileType": "Plan",
            "version": 1,
            "groundStation": "QGroundControl",
            "mission": {
                "version": 2,
                "hoverSpeed": hover,
                "plannedHomePosition": list(home),
                "items": full,
            },
        }
    )


TAKEOFF = (22, 3, [0, 0, 0, None, 0, 0, 5.0])


def test_lat_lon_become_local_enu_metres_matching_wgs84_arc_lengths():
    # GIVEN home on the equator and waypoints 0.001 deg east and 0.001 deg north
    text = _plan(
        [
            TAKEOFF,
            (16, 3, [0, 0, 0, None, 0.0, 0.001, 5.0]),
            (16, 3, [0, 0, 0, None, 0.001, 0.001, 5.0]),
        ]
    )
    pts = convert("t.plan", text).document["segments"][1]["points_m"]
    # THEN east = a * dlon = 6378137 * 0.001 * pi/180 = 111.319 m; north = M(0) * dlat with the
    # meridian radius M(0) = a (1 - e^2) = 6335439 m -> 110.574 m (both to the 1 mm the file keeps)
    assert pts[0] == pytest.approx([111.319, 0.0, 5.0], abs=2e-3)
    assert pts[1] == pytest.approx([111.319, 110.574, 5.0], abs=2e-3)


def test_amsl_frame_altitude_is_taken_relative_to_the_home_altitude():
    text = _plan([TAKEOFF, (16, 0, [0, 0, 0, None, 0.0, 0.0001, 108.5])])
    seg = convert("t.plan", text).document["segments"][1]
    assert seg["type"] == "goto" and seg["point_m"][2] == pytest.approx(8.5)


def test_shipped_plan_maps_takeoff_speed_holds_loiter_and_land():
    conv = convert(PLAN, open(PLAN, encoding="utf-8").read())
    kinds = [s["type"] for s in conv.document["segments"]]
    assert kinds == ["takeoff", "waypoints", "hold", "waypoints", "hold", "goto", "land"]
    segs = conv.document["segments"]
    assert segs[0]["height_m"] == 3.0
    # the plan was written from these ENU points with lat/lon rounded to 1e-8 deg (1.1 mm)
    assert segs[1]["points_m"] == [
        pytest.approx([4.0, 0.0, 3.0], abs=2e-3),
        pytest.approx([4.0, 4.0, 3.5], abs=2e-3),
    ]
    assert segs[1]["speed_m_s"] == 1.5  # DO_CHANGE_SPEED after the takeoff
    assert segs[2]["duration_s"] == 2.0 and segs[4]["duration_s"] == 3.0  # hold, loiter time
    assert conv.segment_where[0] == "mission.items[0]"
    assert conv.warnings == [
        f"{PLAN}: mission.items[5]: DO_SET_CAM_TRIGG_DIST ignored (it does not move the vehicle)"
    ]


def test_wpl_file_gives_the_same_segments_as_the_equivalent_plan(tmp_path):
    wpl = (
        "\n".join(
            [
                "QGC WPL 110",
                "0\t1\t0\t16\t0\t0\t0\t0\t0.0\t0.0\t100.0\t1",
                "1\t0\t3\t22\t0\t0\t0\t0\t0\t0\t5.0\t1",
                "2\t0\t3\t16\t2\t0\t0\t0\t0.0\t0.001\t5.0\t1",
                "3\t0\t3\t21\t0\t0\t0\t0\t0\t0\t0\t1",
            ]
        )
        + "\n"
    )
    plan = _plan([TAKEOFF, (16, 3, [2, 0, 0, None, 0.0, 0.001, 5.0]), (21, 3, [0] * 7)], hover=None)
    a = convert("t.waypoints", wpl).document["segments"]
    b = convert("t.plan", plan).document["segments"]
    assert a == b and [s["type"] for s in a] == ["takeoff", "goto", "hold", "land"]
    p = tmp_path / "t.waypoints"
    p.write_text(wpl)
    m = load_mission(str(p))
    assert m.segment_where == ("line 3", "line 4", "line 4", "line 5")


@pytest.mark.parametrize(
    "cmd,frag",
    [
        (20, "NAV_RETURN_TO_LAUNCH depends on autopilot parameters"),
        (177, "DO_JUMP repeats items"),
        (17, "NAV_LOITER_UNLIM never ends"),
        (84, "VTOL_TAKEOFF (84)"),
    ],
)
def test_commands_that_move_the_vehicle_unmappably_are_refused_naming_the_item(cmd, frag):
    text = _plan([TAKEOFF, (cmd, 3, [0, 0, 0, None, 0.0, 0.0, 5.0])])
    with pytest.raises(ConfigError) as exc:
        convert("t.plan", text)
    msg = str(exc.value)
    assert (
        msg.startswith("t.plan: mission.items[1].command: expected one of NAV_TAKEOFF")
        and frag in msg
    )


def test_terrain_frame_and_complex_items_are_refused():
    with pytest.raises(ConfigError, match=r"mission.items\[1\].frame: .*terrain frame \(10\)"):
        convert("t.plan", _plan([TAKEOFF, (16, 10, [0, 0, 0, None, 0.0, 0.001, 5.0])]))
    doc = json.loads(_plan([TAKEOFF]))
    doc["mission"]["items"].append({"type": "ComplexItem", "complexItemType": "survey"})
    with pytest.raises(ConfigError, match=r"mission.items\[1\].type: expected SimpleItem"):
        convert("t.plan", json.dumps(doc))


def test_waypoint_before_takeoff_is_refused():
    with pytest.raises(ConfigError, match=r"items\[0\]: expected NAV_TAKEOFF before NAV_WAYPOINT"):
        convert("t.plan", _plan([(16, 3, [0, 0, 0, None, 0.0, 0.001, 5.0])]))


def test_limit_violations_of_an_imported_plan_name_the_qgc_item():
    from offboard_fxt.mission.check import raise_on_violation, summarize

    text = _plan([TAKEOFF, (16, 3, [0, 0, 0, None, 0.0, 0.001, 5.0])], hover=5.0)
    m = mission_from_text("fast.plan", text)
    with pytest.raises(
        ConfigError, match=r"^fast.plan: mission.items\[1\]: needs a speed of 5 m/s"
    ):
        raise_on_violation(summarize(m))
    assert math.isclose(
        mission_from_text("fast.plan", text, speed_m_s=2.0).segments[1].speed_m_s, 2.0
    )


def test_land_with_coordinates_flies_there_first_and_speed_types_set_climb_and_descent():
    text = _plan(
        [
            (178, 2, [2, 0.8, -1, 0, 0, 0, 0]),  # climb speed
            (178, 2, [3, 0.2, -1, 0, 0, 0, 0]),  # descent speed
            TAKEOFF,
            (21, 3, [0, 0, 0, None, 0.0, 0.0001, 0.0]),
        ]
    )
    segs = convert("t.plan", text).document["segments"]
    assert [s["type"] for s in segs] == ["takeoff", "goto", "land"]
    assert segs[0]["speed_m_s"] == 0.8 and segs[2]["speed_m_s"] == 0.2
    assert segs[1]["point_m"] == pytest.approx([11.132, 0.0, 5.0], abs=2e-3)  # at 5 m, then down


def test_load_mission_reports_ignored_items_through_the_warn_callback(tmp_path):
    seen = []
    load_mission(PLAN, warn=seen.append)
    assert len(seen) == 1 and "DO_SET_CAM_TRIGG_DIST ignored" in seen[0]


from hypothesis import assume, given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402


@settings(max_examples=30, deadline=None)
@given(st.floats(-60, 60), st.floats(-179, 179), st.floats(-500, 500), st.floats(-500, 500))
def test_enu_offsets_survive_a_round_trip_through_lat_lon(lat0, lon0, east, north):
    # GIVEN a point `east`, `north` metres from a home anywhere (lat within +-60 deg) written as
    # lat/lon by pymap3d's inverse, WHEN imported THEN the offsets come back to the file's 1 mm
    import pymap3d

    assume(math.hypot(east, north) > 0.01)  # a point at home would be merged with the takeoff
    lat, lon, _ = pymap3d.enu2geodetic(east, north, 0.0, lat0, lon0, 0.0)
    text = _plan(
        [TAKEOFF, (16, 3, [0, 0, 0, None, float(lat), float(lon), 5.0])], home=(lat0, lon0, 0.0)
    )
    p = convert("t.plan", text).document["segments"][1]["point_m"]
    assert p[0] == pytest.approx(east, abs=1e-3) and p[1] == pytest.approx(north, abs=1e-3)


def _rectangle_plan():
    """Take off to 5 m, three waypoints around a 16.7 m (east) x 20.6 m (north) rectangle, land."""
    lat0, lon0 = 47.3977, 8.5456
    dlat = 20.6 / 6_367_000 * 180 / math.pi  # about 20.6 m north (the test reads the real ENU)
    dlon = 16.7 / (6_378_137 * math.cos(math.radians(lat0))) * 180 / math.pi
    wp = [(lat0, lon0 + dlon), (lat0 + dlat, lon0 + dlon), (lat0 + dlat, lon0)]
    items = [TAKEOFF] + [(16, 3, [0, 0, 0, None, la, lo, 5.0]) for la, lo in wp] + [(21, 3, [0, 0, 0, None, 0, 0, 0])]
    return _plan(items, home=(lat0, lon0, 400.0), hover=2.0)


def test_imported_waypoints_stay_near_the_polyline_and_inside_a_geofence_with_margin():
    """GIVEN the rectangle plan (take-off, 3 waypoints, land) imported from QGroundControl
    THEN its waypoints path is ``smooth`` bounded at 0.5 m, the path stays within that of the
    straight lines home -> waypoints, the mission has a box geofence around every planned point
    with a 5 m margin (0.5 m below ground), and the whole path is inside it (before: no geofence,
    and the spline left the rectangle by about 5 m, 2 m behind home)."""
    from offboard_fxt.mission.check import summarize
    from offboard_fxt.mission.qgc import (
        IMPORT_FENCE_BELOW_M,
        IMPORT_FENCE_MARGIN_M,
        IMPORT_MAX_DEVIATION_M,
    )

    assert (IMPORT_FENCE_MARGIN_M, IMPORT_FENCE_BELOW_M, IMPORT_MAX_DEVIATION_M) == (5.0, 0.5, 0.5)
    text = _rectangle_plan()
    conv = convert("rect.plan", text)
    wps = [s for s in conv.document["segments"] if s["type"] == "waypoints"]
    assert len(wps) == 1 and wps[0]["path"] == "smooth" and wps[0]["max_deviation_m"] == 0.5
    pts = np.array(wps[0]["points_m"])
    fence = conv.document["safety"]["geofence"]
    allp = np.vstack([[0, 0, 0], pts])
    assert fence["type"] == "box"
    np.testing.assert_allclose(fence["min_m"][:2], allp[:, :2].min(axis=0) - 5.0, atol=1e-3)
    np.testing.assert_allclose(fence["max_m"], allp.max(axis=0) + 5.0, atol=1e-3)
    assert fence["min_m"][2] == -0.5
    m = mission_from_text("rect.plan", text)
    summary = summarize(m)
    assert summary.ok, summary.violations
    assert 0.0 < summary.max_deviation_m <= 0.5
    assert summary.lowest_z_m == pytest.approx(0.0, abs=1e-9)


def test_imported_plan_names_its_vehicle_flies_the_robust_loop_and_derives_its_gains():
    """GIVEN the shipped QGroundControl plan converted with no --airframe, and with
    --airframe sih_quadx
    THEN the mission names that bundled vehicle, carries the shipped missions' loop section
    (thrust lag, prediction, take-off gate on, the velocity fused with the position rate, the
    disturbance lead) and ``gains: auto`` / ``observer: auto``, which
    resolve at load to flight_gains of that vehicle: x500 (lag 18.75 ms, attitude 0.16 s, noise
    0.02 m/s) a double pole 0.55 / 0.17875 s = 3.0769 1/s; SIH quadx (lag 50 ms, attitude
    0.175 s, noise 0.021 m/s) 0.55 / 0.225 s = 2.4444 1/s, eps_o 2.5 x 0.021 = 0.0525 m/s.
    (Before: every airframe got the x500's gains and no loop section.)"""
    import math

    import yaml

    from offboard_fxt.mission.qgc import DEFAULT_AIRFRAME

    assert DEFAULT_AIRFRAME == "x500"
    with open(os.path.join(ROOT, "offboard_fxt", "examples", "missions", "paper_helix.yaml")) as fh:
        shipped = yaml.safe_load(fh)
    text = open(PLAN, encoding="utf-8").read()
    # (the converter is pure: the flight sections come from vehicle_defaults)
    doc = convert(PLAN, text, sections=vehicle_defaults(DEFAULT_AIRFRAME)).document
    assert doc["vehicle"] == {"airframe": "x500", "max_tilt_deg": 35.0}
    assert doc["controller"] == {"name": "fxt", "gains": "auto"} and doc["observer"] == "auto"
    assert doc["loop"] == shipped["loop"] == {"thrust_lag": True, "predict": True, "takeoff_gate": True,
                                              "velocity": "fused", "feedforward_lead": True,
                                              "tilt_decouple": True}

    m = mission_from_text(PLAN, text)
    assert (m.vehicle.mass_kg, m.vehicle.hover_thrust) == (2.0, 0.6)
    assert (m.loop.thrust_lag, m.loop.options.predict, m.loop.takeoff_gate) == (True, True, True)
    g, d = m.controller.gains, m.controller.derived
    omega = 0.55 / (0.16 + 0.01875)
    assert math.isclose(d.omega_rad_s, omega, rel_tol=1e-12) and round(omega, 4) == 3.0769
    assert math.isclose(g.c1, omega / (1 + 1.5 / math.sqrt(0.3)), rel_tol=1e-12)
    assert math.isclose(g.k2, omega / 2, rel_tol=1e-12) and math.isclose(g.eps, 0.3 / (omega / 2))
    assert (g.delta, g.k3, m.observer.eps_o, m.observer.sigma_dead_m_s) == (0.3, 0.3, 0.05, 0.04)

    s = mission_from_text(PLAN, text, vehicle="sih_quadx")
    assert (s.vehicle.mass_kg, s.vehicle.hover_thrust, s.vehicle.thrust_lag_s) == (1.0, 0.4905, 0.05)
    assert s.loop.takeoff_gate and s.loop.options.predict
    # the pole where the vehicle's lags put it (no activity budget stated): alpha 0.55
    alpha = s.controller.derived.alpha
    omega = alpha / (0.175 + 0.05)
    assert math.isclose(s.controller.derived.omega_rad_s, omega, rel_tol=1e-12)
    assert alpha == 0.55 and round(omega, 4) == 2.4444
    assert math.isclose(s.controller.gains.k2, omega / 2, rel_tol=1e-12)
    assert (s.observer.eps_o, s.observer.sigma_dead_m_s) == (0.0525, 0.042)


def test_imported_plan_flies_well_on_the_x500_in_process():
    """GIVEN the shipped plan converted with the defaults, flown in-process on the x500 plant
    (case-1 disturbance, 30 Hz states, the same controller code as over MAVLink)
    THEN it tracks within 3 cm RMS. Measured: 0.011 m; the earlier conversion (paper gains, hover
    0.5) flew the same plan at 0.109 m RMS, and the issue measured 0.119 m with 1303 saturated
    ticks over MAVLink."""
    from offboard_fxt.flights.mission import fly_in_process
    from offboard_fxt.runtime.plan import plan_from_mission

    m = mission_from_text(PLAN, open(PLAN, encoding="utf-8").read())
    r = fly_in_process(plan_from_mission(m))
    assert r["rmse_m"] < 0.03, r


def test_airframe_file_gives_its_own_hover_thrust_and_unknown_names_are_one_line(tmp_path):
    """GIVEN --airframe pointing at a copy of the x500 file that hovers at 0.45
    THEN the imported mission takes 0.45; an unknown airframe is a one-line error."""
    src = open(os.path.join(ROOT, "sitl_plant", "airframes", "x500.yaml"), encoding="utf-8").read()
    af = tmp_path / "light.yaml"
    af.write_text(src.replace("hover_thrust: 0.60", "hover_thrust: 0.45"))
    text = open(PLAN, encoding="utf-8").read()
    m = mission_from_text(PLAN, text, vehicle=str(af))
    assert m.vehicle.hover_thrust == 0.45
    with pytest.raises(ConfigError, match="expected a bundled vehicle name"):
        convert(PLAN, text, sections=vehicle_defaults("nope"))


def test_the_converter_is_a_pure_function_of_the_plan_text(monkeypatch):
    """GIVEN the shipped plan's text WHEN converted with every file access refused
    THEN the mapping is made all the same: the conversion reads nothing (the flight sections,
    which read vehicle files, are passed in by the loader)."""
    import builtins

    text = open(PLAN, encoding="utf-8").read()

    def no_io(*a, **k):
        raise AssertionError("the converter opened a file")

    monkeypatch.setattr(builtins, "open", no_io)
    conv = convert(PLAN, text)
    assert conv.document["segments"][0]["type"] == "takeoff" and len(conv.segment_where) == 7


def test_a_schema_error_in_a_converted_plan_names_the_plan_item():
    """GIVEN a converted plan whose third segment is made invalid (speed 0)
    WHEN it is validated with the plan's item locations
    THEN the error names the plan items of that segment and the field, not a line of any YAML."""
    from offboard_fxt.mission.document import AnchorLocations
    from offboard_fxt.mission.loader import mission_from_document

    conv = convert(PLAN, open(PLAN, encoding="utf-8").read())
    conv.document["segments"][1]["speed_m_s"] = 0.0
    with pytest.raises(ConfigError) as exc:
        mission_from_document(conv.document, AnchorLocations(PLAN, conv.segment_where), PLAN)
    assert str(exc.value) == (f"{PLAN}: {conv.segment_where[1]}.speed_m_s: expected a number "
                              ">= 0.01 and <= 100 [m/s], found 0.0")
    assert exc.value.where.line is None and exc.value.where.path.endswith(".speed_m_s")
