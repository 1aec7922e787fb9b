"""Mission loader: examples load, values arrive in SI/ENU, every bad input is one clean line."""

from __future__ import annotations

import glob
import json
import math
import os
import textwrap

import jsonschema
import pytest
import yaml

from offboard_fxt.control.config import CONTROLLER_NAMES, FxtGains, SmcGains
from offboard_fxt.errors import ConfigError, Location
from offboard_fxt.mission import GeofenceBox, load_mission, parse_mission_text, summarize
from offboard_fxt.mission.schema import SCHEMA_FILE, json_schema
from offboard_fxt.trajectory import Figure8, Goto, Helix, Takeoff


def schema_errors(schema: dict, doc) -> list[str]:
    # The shipped schema checked by the reference implementation of JSON Schema.
    validator = jsonschema.Draft202012Validator(schema)
    return [e.message for e in validator.iter_errors(doc)]

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
EXAMPLES = sorted(glob.glob(os.path.join(ROOT, "missions", "*.yaml")))

BASE = textwrap.dedent(
    """\
    name: t
    vehicle: {mass_kg: 2.0, hover_thrust: 0.5}
    controller:
      name: fxt
      gains: {k1: 2.0}
    frame: {convention: enu}
    safety:
      geofence: {type: box, min_m: [-5, -5, -1], max_m: [5, 5, 6]}
      max_speed_m_s: 2.0
    segments:
      - {type: takeoff, height_m: 1.0}
      - type: goto
        point_m: [1.0, 1.0, 1.0]
        speed_m_s: 0.5
      - {type: land}
    """
)


def _load(text, name="m.yaml"):
    return parse_mission_text(text, name)


def test_all_five_shipped_examples_load_and_pass_their_limits():
    # GIVEN the shipped missions WHEN loaded with limit checks THEN none is refused
    assert {os.path.basename(p) for p in EXAMPLES} >= {
        "paper_helix.yaml",
        "square.yaml",
        "figure8.yaml",
        "waypoints.yaml",
    }
    for path in EXAMPLES + glob.glob(os.path.join(ROOT, "missions", "*.plan")):
        m = load_mission(path, warn=[].append)  # the .plan's camera item is reported
        assert summarize(m).ok
        assert m.trajectory().duration_s > 10


def test_paper_helix_carries_the_papers_numbers_and_the_airframe_file_values():
    m = load_mission(os.path.join(ROOT, "missions", "paper_helix.yaml"))
    h = next(s for s in m.segments if isinstance(s, Helix))
    assert (h.radius_m, h.angular_rate_rad_s, h.climb_rate_m_s) == (1.0, 0.5, 0.2)
    assert m.frame.yaw_rad == 0.3
    # examples/vehicles/x500.yaml: 2.0 kg, g 9.81, hover 0.60 -> thrust_max = m g / hover
    # (linear thrust model), the motors' mean lag 18.75 ms, attitude 0.16 s, noise 0.02 m/s
    assert (m.vehicle.mass_kg, m.vehicle.g_m_s2, m.vehicle.hover_thrust) == (2.0, 9.81, 0.6)
    assert m.vehicle.thrust_max_n == pytest.approx(2.0 * 9.81 / 0.6)
    assert (m.vehicle.thrust_lag_s, m.vehicle.attitude_tau_s, m.vehicle.velocity_noise_m_s) == (
        0.01875, 0.16, 0.02)
    assert m.vehicle.airframe_path.endswith(os.path.join("examples", "vehicles", "x500.yaml"))
    assert isinstance(m.controller.gains, FxtGains) and m.controller.gains.k3 == 0.3


def test_defaults_fill_sections_that_are_left_out():
    m = _load("segments:\n  - {type: takeoff, height_m: 2}\n")
    assert m.controller.name == "fxt" and m.controller.gains == FxtGains()
    assert m.vehicle.thrust_max_n == pytest.approx(2.0 * 9.8 / 0.5)
    assert (m.safety.max_tilt_deg, m.safety.max_speed_m_s, m.safety.fault_action) == (35, 3, "land")
    assert m.safety.telemetry_timeout_s == 0.5 and m.safety.max_position_error_m == 2.0
    assert m.safety.geofence is None and m.frame.max_yaw_rate_rad_s == pytest.approx(
        math.radians(60)
    )
    assert m.segments == (Takeoff(height_m=2.0, speed_m_s=0.5, line=2),)


def test_ned_convention_converts_points_yaw_and_rotation_sense_to_enu():
    text = textwrap.dedent(
        """\
        frame: {convention: ned, yaw_deg: 90}
        segments:
          - {type: goto, point_m: [3, 1, -2]}
          - {type: circle, centre_m: [0, 0, -2], radius_m: 1, angular_rate_deg_s: 30, duration_s: 8}
        """
    )
    m = _load(text)
    assert m.frame.yaw_rad == pytest.approx(0.0)  # heading east = ENU yaw 0
    g, c = m.segments
    assert g.point_enu_m == (1.0, 3.0, 2.0)  # north 3, east 1, down -2 -> x=1, y=3, z=2
    assert c.angular_rate_rad_s == pytest.approx(-math.radians(30))  # clockwise seen from above
    assert c.start_angle_rad == pytest.approx(math.pi / 2)  # angle 0 = north = ENU +y


def test_ned_figure8_is_the_mirror_image_of_the_same_numbers_in_enu():
    seg = "{type: figure8, centre_m: [0, 0, %s], half_width_m: [2, 1], angular_rate_rad_s: 0.5, duration_s: 10}"
    enu = _load(f"segments:\n  - {seg % 1}\n").trajectory()
    ned = _load(f"frame: {{convention: ned}}\nsegments:\n  - {seg % -1}\n").trajectory()
    for t in (3.0, 5.5, 8.0):  # the NED path, read back in NED, equals the ENU numbers' path
        pe, pn = enu.sample(t).pos_enu_m, ned.sample(t).pos_enu_m
        assert pn[1] == pytest.approx(pe[0]) and pn[0] == pytest.approx(pe[1])
        assert pn[2] == pytest.approx(pe[2])
    assert isinstance(_load(f"segments:\n  - {seg % 1}\n").segments[0], Figure8)


def test_goto_without_speed_or_duration_uses_the_documented_default_speed():
    m = _load("segments:\n  - {type: goto, point_m: [1, 0, 1]}\n")
    assert m.segments[0] == Goto(point_enu_m=(1.0, 0.0, 1.0), speed_m_s=0.5, line=2)


def test_controller_gains_go_through_the_control_core_schema():
    m = _load(
        "controller: {name: smc, gains: {c: 3.0}}\nsegments:\n  - {type: hold, duration_s: 1}\n"
    )
    assert m.controller.gains == SmcGains(c=3.0)


def _bad(text, *, name="bad.yaml"):
    with pytest.raises(ConfigError) as exc:
        _load(text, name)
    msg = str(exc.value)
    assert "\n" not in msg and msg.startswith(f"{name}: ")
    return msg


BAD_CASES = [
    # (description, old, new, expected fragments)
    (
        "unknown key",
        "  max_speed_m_s: 2.0",
        "  max_sped_m_s: 2.0",
        ["line 9: safety.max_sped_m_s", "unknown field", "did you mean max_speed_m_s?"],
    ),
    (
        "wrong type",
        "speed_m_s: 0.5",
        "speed_m_s: fast",
        [
            "line 14: segments[1].speed_m_s",
            "expected a number >= 0.01 and <= 100 [m/s], found 'fast'",
        ],
    ),
    (
        "missing field",
        "{type: takeoff, height_m: 1.0}",
        "{type: takeoff}",
        ["line 11: segments[0].height_m", "missing required field", "found nothing"],
    ),
    (
        # the misspelling is named where it stands, not the gap it leaves at the segment's line
        "misspelt required field",
        "{type: takeoff, height_m: 1.0}",
        "{type: takeoff, hieght_m: 1.0}",
        ["line 11: segments[0].hieght_m", "unknown field (did you mean height_m?)"],
    ),
    (
        "negative duration",
        "{type: land}",
        "{type: hold, duration_s: -2}",
        ["line 15: segments[2].duration_s", "expected a number > 0 and <= 3600 [s], found -2"],
    ),
    (
        "nan",
        "point_m: [1.0, 1.0, 1.0]",
        "point_m: [1.0, .nan, 1.0]",
        ["line 13: segments[1].point_m[1]", "found nan"],
    ),
    ("inf", "mass_kg: 2.0", "mass_kg: .inf", ["line 2: vehicle.mass_kg", "found inf"]),
    (
        "bad gain",
        "gains: {k1: 2.0}",
        "gains: {k1: -1}",
        ["line 5: controller.gains.k1", "out of range", "-1"],
    ),
    (
        "unknown gain",
        "gains: {k1: 2.0}",
        "gains: {kk: 2.0}",
        ["line 5: controller.gains.kk", "unknown fxt gains field"],
    ),
    (
        "unknown controller",
        "name: fxt",
        "name: lqr",
        ["line 4: controller.name", "expected one of " + ", ".join(CONTROLLER_NAMES), "'lqr'"],
    ),
    (
        "unknown segment",
        "{type: land}",
        "{type: teleport}",
        ["line 15: segments[2].type", "expected one of takeoff, hold", "found 'teleport'"],
    ),
    (
        "both speed and duration",
        "speed_m_s: 0.5",
        "speed_m_s: 0.5\n    duration_s: 3",
        ["segments[1].duration_s", "at most one of speed_m_s and duration_s"],
    ),
    (
        "duplicate key",
        "  max_speed_m_s: 2.0",
        "  max_speed_m_s: 2.0\n  max_speed_m_s: 1.0",
        ["line 10: safety.max_speed_m_s", "duplicate field"],
    ),
    (
        "vector length",
        "point_m: [1.0, 1.0, 1.0]",
        "point_m: [1.0, 1.0]",
        ["segments[1].point_m", "expected a list of 3 numbers", "found a list of 2 item(s)"],
    ),
    (
        "bad enum",
        "convention: enu",
        "convention: lla",
        ["line 6: frame.convention", "expected one of enu, ned, found 'lla'"],
    ),
    (
        "boolean is not a number",
        "height_m: 1.0",
        "height_m: yes",
        ["segments[0].height_m", "found True"],
    ),
    (
        "thrust below weight",
        "hover_thrust: 0.5}",
        "hover_thrust: 0.5, thrust_max_n: 10}",
        ["vehicle.thrust_max_n", "expected more than the weight", "found 10 N"],
    ),
    ("syntax error", "  - {type: land}", "  - {type: land", ["bad.yaml: line", "invalid YAML"]),
    # a section left empty reads as null (found by the fuzz test on a file cut after `frame:`)
    ("empty section", "frame: {convention: enu}", "frame:", ["line 6: frame", "expected a mapping"]),
]


@pytest.mark.parametrize("desc,old,new,frags", BAD_CASES, ids=[c[0] for c in BAD_CASES])
def test_bad_input_gives_one_line_naming_file_line_field_expected_and_found(desc, old, new, frags):
    assert old in BASE
    msg = _bad(BASE.replace(old, new, 1))
    for f in frags:
        assert f in msg, msg


def test_the_error_location_is_structured_file_line_and_field_path():
    # GIVEN a misspelt safety field on line 9 WHEN loaded THEN where is (file, line, path)
    with pytest.raises(ConfigError) as exc:
        _load(BASE.replace("  max_speed_m_s: 2.0", "  max_sped_m_s: 2.0", 1), "bad.yaml")
    assert exc.value.where == Location("bad.yaml", 9, "safety.max_sped_m_s")


def test_ramp_longer_than_half_the_curve_is_refused_with_the_bound():
    msg = _bad(
        "segments:\n  - {type: circle, centre_m: [0,0,1], radius_m: 1, angular_rate_rad_s: 1,"
        " duration_s: 3, ramp_s: 2}\n"
    )
    assert "line 2: segments[0].ramp_s: expected at most duration_s / 2 = 1.5 s" in msg


def test_repeated_waypoint_is_refused_at_its_index():
    msg = _bad(
        "segments:\n  - type: waypoints\n    points_m:\n      - [1, 0, 1]\n      - [1, 0, 1]\n"
    )
    assert "line 5: segments[0].points_m[1]" in msg and "same point" in msg


def test_path_outside_the_geofence_is_refused_naming_the_segment_line():
    text = BASE.replace("point_m: [1.0, 1.0, 1.0]", "point_m: [7.0, 1.0, 1.0]")
    with pytest.raises(ConfigError) as exc:
        from offboard_fxt.mission.check import raise_on_violation

        raise_on_violation(summarize(_load(text, "fence.yaml")))
    msg = str(exc.value)
    assert msg.startswith("fence.yaml: line 12: segments[1] (goto): leaves the geofence at t = ")
    assert "is outside the box [-5.0, -5.0, -1.0]..[5.0, 5.0, 6.0] m" in msg


def test_path_needing_more_speed_or_tilt_than_allowed_is_refused_with_both_numbers():
    from offboard_fxt.mission.check import raise_on_violation

    fast = BASE.replace("speed_m_s: 0.5", "speed_m_s: 2.5")
    with pytest.raises(
        ConfigError,
        match=r"line 12: segments\[1\] \(goto\): needs a speed of 2.5 m/s"
        r" at t = .* above the limit safety.max_speed_m_s = 2 m/s",
    ):
        raise_on_violation(summarize(_load(fast)))
    # a 0.6 s, 1.4 m line needs 5.77 * 1.41 / 0.36 = 22.6 m/s^2 sideways: about 67 deg of tilt
    steep = BASE.replace("speed_m_s: 0.5", "duration_s: 0.6").replace(
        "max_speed_m_s: 2.0", "max_speed_m_s: 9.0"
    )
    with pytest.raises(
        ConfigError,
        match=r"needs a tilt of .* deg .* above the limit "
        r"safety.max_tilt_deg = 35 deg",
    ):
        raise_on_violation(summarize(_load(steep)))


def test_tilt_limit_is_the_tighter_of_airframe_and_safety_and_has_its_exact_value():
    m = _load(BASE.replace("hover_thrust: 0.5}", "hover_thrust: 0.5, max_tilt_deg: 20}"))
    assert m.max_tilt_deg == 20.0
    assert _load(BASE).max_tilt_deg == 35.0


def test_missing_airframe_file_and_csv_file_name_the_file(tmp_path):
    with pytest.raises(ConfigError) as exc:
        parse_mission_text(
            "vehicle: {airframe: nowhere.yaml}\nsegments:\n  - {type: hold, duration_s: 1}\n",
            str(tmp_path / "m.yaml"),
        )
    # THEN the mission's line and field are named, with the file looked for
    assert str(exc.value) == (
        f"{tmp_path / 'm.yaml'}: line 1: vehicle.airframe: expected a bundled vehicle name "
        "(x500, sih_quadx, sih_quadx_ekf2, arducopter_quad), a vehicle file or an airframe YAML file, found "
        "'nowhere.yaml' "
        f"(no file {tmp_path / 'nowhere.yaml'})"
    )
    (tmp_path / "p.csv").write_text("t_s,x_m,y_m,z_m\n0,0,0,1\n1,1,0,1\n0.5,2,0,1\n")
    with pytest.raises(ConfigError) as exc:
        parse_mission_text("segments:\n  - {type: csv, file: p.csv}\n", str(tmp_path / "m.yaml"))
    assert str(exc.value).startswith(
        str(tmp_path / "p.csv") + ": line 4: t_s: expected a time > 1 s"
    )


def test_a_misspelt_bundled_vehicle_is_named_with_the_closest_one(tmp_path):
    # GIVEN airframe: x50 (no such file, one letter from the bundled x500)
    with pytest.raises(ConfigError, match=r"line 1: vehicle.airframe: .* found 'x50' .*did you mean x500\?"):
        parse_mission_text("vehicle: {airframe: x50}\nsegments:\n  - {type: land}\n",
                           str(tmp_path / "m.yaml"))


def test_csv_segment_is_resampled_smoothly_through_its_samples(tmp_path):
    rows = ["t_s,x_m,y_m,z_m,yaw_deg"] + [
        f"{t:.1f},{math.cos(t):.6f},{math.sin(t):.6f},1.5,{math.degrees(t):.4f}"
        for t in [i * 0.5 for i in range(13)]
    ]
    (tmp_path / "arc.csv").write_text("\n".join(rows) + "\n")
    m = parse_mission_text(
        "segments:\n  - {type: takeoff, height_m: 1.5}\n  - {type: csv, file: arc.csv, yaw: csv}\n",
        str(tmp_path / "m.yaml"),
    )
    tr = m.trajectory()
    t_csv = [p[0] for p in tr.pieces if p[3] == "csv"][-1]
    r = tr.sample(t_csv + 3.0)
    # THEN the spline passes through the sample at t = 3 s and follows the yaw column
    assert r.pos_enu_m == pytest.approx([math.cos(3.0), math.sin(3.0), 1.5], abs=1e-6)
    assert r.yaw_rad == pytest.approx(3.0, abs=1e-6)


def test_shipped_json_schema_is_generated_from_the_loader_tables():
    import offboard_fxt.mission as pkg

    with open(os.path.join(os.path.dirname(pkg.__file__), SCHEMA_FILE), encoding="utf-8") as fh:
        shipped = json.load(fh)
    assert shipped == json.loads(json.dumps(json_schema(CONTROLLER_NAMES)))


def test_every_example_validates_against_the_json_schema_and_the_loader_agrees_on_bad_ones():
    schema = json_schema(CONTROLLER_NAMES)
    for path in EXAMPLES:
        with open(path, encoding="utf-8") as fh:
            assert schema_errors(schema, yaml.safe_load(fh)) == [], path
    assert schema_errors(schema, yaml.safe_load(BASE)) == []
    for desc, old, new, _ in BAD_CASES:
        if desc in (
            "syntax error",
            "duplicate key",
            "thrust below weight",
            "bad gain",
            "nan",
            "inf",
            "unknown gain",
        ):
            # not expressible in JSON / JSON Schema, or per-controller gains, which the schema
            # leaves to offboard_fxt.control.config.gain_schema: checked by the loader only
            continue
        doc = yaml.safe_load(BASE.replace(old, new, 1))
        assert schema_errors(schema, doc), desc  # both refuse


def test_geofence_box_contains_its_boundary_exactly():
    box = GeofenceBox((-1.0, -1.0, 0.0), (1.0, 1.0, 2.0))
    assert box.contains((1.0, -1.0, 2.0)) and not box.contains((1.001, 0.0, 1.0))


def test_speed_limit_is_inclusive_and_exact():
    # GIVEN a goto whose peak speed is the limit (minimum-jerk peak = speed_m_s exactly)
    at = BASE.replace("speed_m_s: 0.5", "speed_m_s: 2.0")
    assert summarize(_load(at)).ok
    # WHEN 0.1 % faster THEN refused
    over = BASE.replace("speed_m_s: 0.5", "speed_m_s: 2.002")
    assert [v.field for v in summarize(_load(over)).violations] == ["safety.max_speed_m_s"]


def test_thrust_limit_uses_the_exact_value_of_thrust_max_n():
    # GIVEN a 1 m climb over 1.2 s: peak upward acceleration 5.7735 / 1.44 = 4.009 m/s^2,
    # needing 2 kg * (9.8 + 4.009) = 27.62 N
    text = "vehicle: {thrust_max_n: %s}\nsegments:\n  - {type: goto, point_m: [0, 0, 1], duration_s: 1.2}\n"
    s = summarize(_load(text % 27.7))
    assert s.ok and s.max_thrust_n == pytest.approx(2.0 * (9.8 + 5.7735 / 1.44), rel=1e-3)
    assert [v.field for v in summarize(_load(text % 27.5)).violations] == ["vehicle.thrust_max_n"]


def test_airframe_file_values_are_used_unless_the_mission_overrides_them(tmp_path):
    # (an airframe file is recognised by the fields every plant airframe states)
    (tmp_path / "af.yaml").write_text("name: af\nmass_kg: 1.5\nhover_thrust: 0.4\n"
                                      "inertia_kg_m2: [0.02, 0.02, 0.04]\nrotors: []\n")
    m = parse_mission_text(
        "vehicle: {airframe: af.yaml, hover_thrust: 0.45}\nsegments:\n"
        "  - {type: hold, duration_s: 1}\n",
        str(tmp_path / "m.yaml"),
    )
    # THEN mass from the file, hover from the mission, thrust_max from both (1.5 * 9.8 / 0.45)
    assert (m.vehicle.mass_kg, m.vehicle.hover_thrust) == (1.5, 0.45)
    assert m.vehicle.thrust_max_n == pytest.approx(1.5 * 9.8 / 0.45)
    (tmp_path / "bad.yaml").write_text("mass_kg: -2\nhover_thrust: 0.4\n"
                                       "inertia_kg_m2: [0.02, 0.02, 0.04]\nrotors: []\n")
    with pytest.raises(ConfigError) as exc:
        parse_mission_text(
            "vehicle: {airframe: bad.yaml}\nsegments:\n  - {type: hold, duration_s: 1}\n",
            str(tmp_path / "m.yaml"),
        )
    assert (
        str(exc.value) == f"{tmp_path / 'bad.yaml'}: mass_kg: expected a number >= 0.01 and <= 200 [kg], found -2"
    )


def test_vehicle_airframe_naming_a_vehicle_file_takes_its_values_and_a_mission_is_refused(tmp_path):
    # GIVEN a vehicle file (as identify writes) named as vehicle.airframe
    (tmp_path / "v.yaml").write_text("vehicle: {mass_kg: 1.2, hover_thrust: 0.42, thrust_lag_s: 0.03}\n")
    m = parse_mission_text("vehicle: {airframe: v.yaml}\nsegments:\n  - {type: hold, duration_s: 1}\n",
                           str(tmp_path / "m.yaml"))
    # THEN it is recognised by its content and its values are flown (they used to be read as an
    # airframe's top-level fields: none found, hover thrust 0.5 and mass 2 kg without a word)
    assert (m.vehicle.mass_kg, m.vehicle.hover_thrust, m.vehicle.thrust_lag_s) == (1.2, 0.42, 0.03)
    # AND a mission named as the vehicle is refused naming that file, not taken as a vehicle
    (tmp_path / "other.yaml").write_text("vehicle: {airframe: x500}\nsegments:\n  - {type: land}\n")
    with pytest.raises(ConfigError) as exc:
        parse_mission_text("vehicle: {file: other.yaml}\nsegments:\n  - {type: hold, duration_s: 1}\n",
                           str(tmp_path / "m.yaml"))
    assert str(exc.value).startswith(f"{tmp_path / 'other.yaml'}: expected a vehicle file")
    assert "found a mission file" in str(exc.value)


def test_a_bare_airframe_name_reads_the_bundled_airframe_file(tmp_path):
    # GIVEN a mission in an arbitrary directory naming the bundled x500 by name
    m = tmp_path / "m.yaml"
    m.write_text(BASE.replace("vehicle: {mass_kg: 2.0, hover_thrust: 0.5}", "vehicle: {airframe: x500}"))
    mission = load_mission(str(m))
    # THEN the values come from the controller's examples/vehicles/x500.yaml (mass 2.0 kg,
    # hover 0.60, g 9.81, the plant file's values)
    assert mission.vehicle.airframe_path.endswith(os.path.join("vehicles", "x500.yaml"))
    assert (mission.vehicle.mass_kg, mission.vehicle.hover_thrust, mission.vehicle.g_m_s2) == (2.0, 0.6, 9.81)
    # AND an unknown name is a clean error naming the file it looked for
    m.write_text(BASE.replace("vehicle: {mass_kg: 2.0, hover_thrust: 0.5}", "vehicle: {airframe: x501}"))
    with pytest.raises(ConfigError, match="x501"):
        load_mission(str(m))


@pytest.mark.parametrize("geofence", ["", "  geofence: {type: box, min_m: [-9, -9, -5], max_m: [9, 9, 9]}\n"])
def test_a_point_below_the_take_off_ground_is_refused_with_or_without_a_geofence(geofence, tmp_path):
    """GIVEN a goto to z = -3 m (below the arming position, the take-off ground), with no
    geofence or with one that reaches below the ground
    THEN loading with limit checks refuses it in one line naming the segment and the point
    (before: accepted without a geofence, while a take-off to -2 m was refused)."""
    text = ("name: low\nvehicle: {mass_kg: 2.0, hover_thrust: 0.5}\nsafety:\n" + (geofence or "  max_speed_m_s: 2.0\n")
            + "segments:\n  - {type: takeoff, height_m: 1.0}\n  - {type: goto, point_m: [1, 0, -3], speed_m_s: 0.5}\n"
            "  - {type: land}\n")
    m = _load(text, "low.yaml")
    s = summarize(m)
    ground = [v for v in s.violations if v.field == "ground"]
    # (the goto, and the land segment that starts down there)
    assert [v.where for v in ground] == ["line 7: segments[1] (goto)", "line 8: segments[2] (land)"]
    assert "goes below the take-off ground: point [1.00, 0.00, -3.00] m" in ground[0].message
    assert s.lowest_z_m == pytest.approx(-3.0)
    path = tmp_path / "low.yaml"
    path.write_text(text)
    with pytest.raises(ConfigError, match=r"segments\[1\] \(goto\): goes below the take-off ground"):
        load_mission(str(path))


def test_the_ground_limit_is_the_arming_height():
    """The lowest height allowed, asserted exactly: 0 m relative to the arming position."""
    from offboard_fxt.mission.check import GROUND_Z_M

    assert GROUND_Z_M == 0.0
    # AND every shipped mission keeps to it (its lowest point is the ground itself)
    for p in EXAMPLES:
        assert summarize(load_mission(p)).lowest_z_m == pytest.approx(0.0, abs=1e-9), p


def test_gains_auto_follow_the_vehicle_file_and_explicit_gains_stay_as_written(tmp_path):
    """GIVEN a mission with ``gains: auto`` / ``observer: auto`` naming a vehicle file in the
    identify format (lag 40 ms, attitude 0.2 s, noise 0.03 m/s, prediction off with a stated
    40 ms setpoint delay), and the same mission with explicit gains
    THEN auto resolves to flight_gains of those numbers with the delay in tau_eff
    (0.55 / 0.28 s = 1.9643 1/s, eps_o 2.5 x 0.03 = 0.075 m/s), records what it came from, and
    explicit gains are taken as written; a plant airframe file still reads as before."""
    import math

    from offboard_fxt.control.tuning import flight_gains

    vf = tmp_path / "vehicle.yaml"
    vf.write_text("# identified\nvehicle: {mass_kg: 1.5, g_m_s2: 9.81, hover_thrust: 0.5, "
                  "max_tilt_deg: 35.0, thrust_lag_s: 0.04, attitude_tau_s: 0.2, "
                  "velocity_noise_m_s: 0.03}\ncontroller: {name: fxt, gains: {c1: 1.0}}\n")
    body = ("vehicle: {file: vehicle.yaml}\nloop: {predict: false, setpoint_delay_s: 0.04}\n"
            "segments:\n  - {type: takeoff, height_m: 1.0}\n  - {type: land}\n")
    m = tmp_path / "m.yaml"
    m.write_text("controller: {name: fxt, gains: auto}\nobserver: auto\n" + body)
    mission = load_mission(str(m))
    d = mission.controller.derived
    assert (mission.vehicle.mass_kg, mission.vehicle.thrust_lag_s) == (1.5, 0.04)
    assert (d.thrust_lag_s, d.attitude_tau_s, d.delay_s, d.velocity_noise_m_s) == (0.04, 0.2, 0.04, 0.03)
    # a velocity noise without a position noise (nothing that moves like the vehicle) leaves the
    # pole where the lags put it
    assert d.alpha == 0.55 and math.isclose(d.omega_rad_s, 0.55 / 0.28) and round(d.omega_rad_s, 4) == 1.9643
    fg = flight_gains(0.04, 0.2, delay_s=0.04, velocity_noise_m_s=0.03, g_m_s2=9.81)
    assert mission.controller.gains == fg.gains and mission.observer == fg.observer
    assert mission.observer.eps_o == 0.075 and math.isclose(d.theorem6_bound_s, fg.theorem6_bound_s)
    m.write_text("controller: {name: fxt, gains: {c1: 1.0, c2: 1.0, k1: 1.0, k2: 1.0, eps: 0.2}}\n" + body)
    explicit = load_mission(str(m))
    assert explicit.controller.derived is None and explicit.controller.gains == FxtGains(
        c1=1.0, c2=1.0, k1=1.0, k2=1.0, eps=0.2)
    # a plant airframe file (no vehicle: section) keeps today's reading: motor lag mean
    af = os.path.join(ROOT, "sitl_plant", "airframes", "sih_quadx.yaml")
    m.write_text(f"vehicle: {{airframe: {af}}}\n" + "segments:\n  - {type: takeoff, height_m: 1.0}\n")
    plant = load_mission(str(m))
    assert (plant.vehicle.thrust_lag_s, plant.vehicle.velocity_noise_m_s) == (0.05, 0.021)


def test_a_lands_ground_search_below_the_take_off_ground_is_no_violation_and_is_validated(tmp_path):
    """GIVEN the shipped helix's geofence (floor 0.5 m below the arming height) and a land with
    the default 1 m ground search, which goes on 1 m below the arming height
    THEN no ground or geofence violation (the search is flown only where the estimated height is
    off, and the ground stops the vehicle on the way), the lowest point reported is the arming
    height; AND a negative search is refused naming the field."""
    head = ("name: low\nvehicle: {mass_kg: 2.0, hover_thrust: 0.5}\nsafety:\n"
            "  geofence: {type: cylinder, centre_m: [0.0, 0.0], radius_m: 4.0, min_z_m: -0.5, max_z_m: 8.0}\n"
            "segments:\n  - {type: takeoff, height_m: 1.0}\n")
    s = summarize(_load(head + "  - {type: land, speed_m_s: 0.5}\n", "low.yaml"))
    assert [v for v in s.violations if v.field in ("ground", "safety.geofence")] == []
    assert s.lowest_z_m == pytest.approx(0.0, abs=1e-9)
    path = tmp_path / "neg.yaml"
    path.write_text(head + "  - {type: land, ground_search_m: -0.1}\n")
    with pytest.raises(ConfigError, match=r"ground_search_m"):
        load_mission(str(path))
