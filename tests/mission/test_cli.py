"""``offboard-fxt mission check|plot|convert`` as a user runs them (subprocesses)."""

from __future__ import annotations

import os
import subprocess
import sys

import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))


def _run(*args, cwd=ROOT):
    """The real console entry point in a subprocess (what a user types)."""
    env = dict(os.environ, MPLBACKEND="Agg", COLUMNS="160")
    return subprocess.run(
        [sys.executable, "-m", "offboard_fxt.cli", "mission", *args],
        cwd=cwd,
        capture_output=True,
        text=True,
        timeout=180,
        env=env,
    )


def _main(capsys, monkeypatch, *args):
    """The same entry point in-process (each subprocess costs seconds of imports)."""
    from offboard_fxt.cli import main

    monkeypatch.chdir(ROOT)
    rc = main(["mission", *args])
    out = capsys.readouterr()
    return subprocess.CompletedProcess(args, rc, out.out, out.err)


def test_check_paper_helix_prints_the_summary_table_and_exits_0():
    r = _run("check", "missions/paper_helix.yaml")
    assert r.returncode == 0, r.stderr
    for word in ("takeoff", "helix", "land", "total", "max tilt deg", "limits: speed 2 m/s"):
        assert word in r.stdout
    assert r.stderr == ""


def test_plot_figure8_writes_the_two_pngs(tmp_path, capsys, monkeypatch):
    out = tmp_path / "runs" / "f8"
    r = _main(capsys, monkeypatch, "plot", "missions/figure8.yaml", "--out", str(out))
    assert r.returncode == 0, r.stderr
    for name in ("path3d.png", "timeseries.png"):
        data = (out / name).read_bytes()
        assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 20_000  # a real figure


def test_convert_plan_then_check_the_yaml(tmp_path, capsys, monkeypatch):
    out = tmp_path / "survey.yaml"
    r = _main(capsys, monkeypatch, "convert", "missions/survey_box.plan", "-o", str(out))
    assert r.returncode == 0, r.stderr
    assert r.stdout.startswith(f"wrote {out}: 7 segments")
    assert "DO_SET_CAM_TRIGG_DIST ignored" in r.stderr
    r2 = _main(capsys, monkeypatch, "check", str(out))
    assert r2.returncode == 0, r2.stderr
    assert "waypoints" in r2.stdout


def test_check_refuses_a_mission_over_its_speed_limit_with_exit_2_and_one_line(tmp_path):
    src = open(os.path.join(ROOT, "missions", "square.yaml"), encoding="utf-8").read()
    bad = tmp_path / "fast.yaml"
    bad.write_text(src.replace("max_speed_m_s: 2.0", "max_speed_m_s: 0.8"))
    r = _run("check", str(bad))
    assert r.returncode == 2
    assert "EXCEEDED" in r.stdout  # the table still shows which segment
    last = r.stderr.strip().splitlines()[-1]
    # the line of segments[1], the first goto, in the file as shipped
    line = 1 + src.splitlines().index("  - {type: goto, point_m: [2.0, 0.0, 1.5], speed_m_s: 1.0}")
    assert last.startswith(
        f"offboard-fxt: error: {bad}: line {line}: segments[1] (goto): needs a speed of 1 m/s"
    )
    assert "Traceback" not in r.stderr


@pytest.mark.parametrize(
    "args,frag",
    [
        (("check", "missing.yaml"), "missing.yaml: cannot read the file"),
        (("convert", "missions/square.yaml", "-o", "x.yaml"), "expected a QGroundControl .plan"),
        (("check", "missions/square.yaml", "--speed", "-1"), "expected a number 0.01 <= value <= 100 [m/s]"),
    ],
)
def test_user_mistakes_are_one_line_with_exit_2(args, frag, capsys, monkeypatch):
    try:
        r = _main(capsys, monkeypatch, *args)
    except SystemExit as exc:  # argparse rejects a bad flag value itself
        r = subprocess.CompletedProcess(args, exc.code, "", capsys.readouterr().err)
    assert r.returncode == 2 and frag in r.stderr and len(r.stderr.strip().splitlines()) == 1


def test_check_prints_the_lowest_point_and_refuses_a_path_into_the_ground(tmp_path, capsys, monkeypatch):
    """GIVEN a mission without a geofence whose goto reaches z = -3 m
    WHEN checked THEN the summary shows the lowest point and the check fails (exit 2) naming the
    segment (before: ``ok``, exit 0)."""
    bad = tmp_path / "low.yaml"
    bad.write_text("name: low\nvehicle: {mass_kg: 2.0, hover_thrust: 0.5}\nsegments:\n"
                   "  - {type: takeoff, height_m: 1.0}\n  - {type: goto, point_m: [1, 0, -3], speed_m_s: 0.5}\n"
                   "  - {type: land}\n")
    r = _main(capsys, monkeypatch, "check", str(bad))
    assert r.returncode == 2
    assert "lowest point: z = -3.00 m" in r.stdout
    assert "segments[1] (goto): goes below the take-off ground" in r.stderr


def test_convert_refuses_a_plan_whose_waypoint_is_below_home(tmp_path, capsys, monkeypatch):
    """GIVEN a QGroundControl plan with a waypoint 2 m below home (relative altitude -2)
    WHEN converted THEN nothing is written and the error names the plan item (exit 2)."""
    import json

    items = [{"type": "SimpleItem", "command": 22, "frame": 3, "params": [0, 0, 0, None, 0, 0, 5.0],
              "autoContinue": True, "doJumpId": 1},
             {"type": "SimpleItem", "command": 16, "frame": 3, "params": [0, 0, 0, None, 0.0, 0.0001, -2.0],
              "autoContinue": True, "doJumpId": 2}]
    plan = tmp_path / "low.plan"
    plan.write_text(json.dumps({"fileType": "Plan", "version": 1, "groundStation": "QGroundControl",
                                "mission": {"version": 2, "hoverSpeed": 1.0,
                                            "plannedHomePosition": [0.0, 0.0, 100.0], "items": items}}))
    out = tmp_path / "low.yaml"
    r = _main(capsys, monkeypatch, "convert", str(plan), "-o", str(out))
    assert r.returncode == 2, r.stdout
    assert not out.exists()
    assert "mission.items[1]: goes below the take-off ground" in r.stderr


def test_check_prints_the_largest_deviation_of_a_waypoint_path(capsys, monkeypatch):
    """GIVEN the shipped waypoints mission WHEN checked THEN the summary names, for its
    waypoints segment, the path kind, the largest deviation from the straight lines and the bound."""
    r = _main(capsys, monkeypatch, "check", "missions/waypoints.yaml")
    assert r.returncode == 0, r.stderr
    line = [ln for ln in r.stdout.splitlines() if "largest deviation" in ln]
    assert len(line) == 1 and line[0].startswith("segment 1 (waypoints, path smooth)"), r.stdout
    assert line[0].endswith("(bound 0.5 m)")


@pytest.mark.parametrize("autopilot, names", [
    ("px4", ("vehicle.hover_thrust = 0.6", "mass cancels", "implied hover thrust", "MPC_THR_HOVER",
             "MPC_TILTMAX_AIR", "MPC_THR_MIN", "COM_OF_LOSS_T")),
    ("ardupilot", ("vehicle.hover_thrust = 0.6", "mass cancels", "MOT_THST_HOVER", "0.36-0.37",
                   "ANGLE_MAX", "GUID_OPTIONS bit 3")),
])
def test_check_names_the_fields_that_matter_for_the_autopilot(capsys, monkeypatch, autopilot, names):
    """GIVEN ``mission check --autopilot px4|ardupilot`` THEN it names the mission fields that
    matter on that autopilot and the parameters they must agree with (before: nothing; a user
    had to read the code to learn that only hover_thrust matters for the thrust conversion)."""
    r = _main(capsys, monkeypatch, "check", "missions/paper_helix.yaml", "--autopilot", autopilot)
    assert r.returncode == 0, r.stderr
    block = r.stdout.split(f"fields that matter on {autopilot}:")[1]
    for n in names:
        assert n in block, n
