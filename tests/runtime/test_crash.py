"""A flight that tips over ends as crashed: its own exit code and one line, never OK, the flight
log and summary kept; the crash is judged from what the vehicle reports."""

from __future__ import annotations

import json
import math
import pickle
import subprocess
import sys
from pathlib import Path

import pytest

from offboard_fxt.errors import FlightCrashed, FlightError
from offboard_fxt.mission.loader import load_mission
from offboard_fxt.runtime.crash import (
    CRASH_TEXTS,
    CRASH_TILT_HOLD_S,
    CRASH_TILT_RAD,
    NEAR_GROUND_M,
    CrashMonitor,
)
from offboard_fxt.runtime.inprocess import fly_in_process
from offboard_fxt.runtime.plan import plan_from_mission

ROOT = Path(__file__).resolve().parents[2]
SIH = ROOT / "sitl_plant" / "airframes" / "sih_quadx.yaml"
# A side wind that blows a vehicle on stilts over: 3 m/s through SIH's 1 N/(m/s) drag is 0.3 g
# at the centre of mass, against the 0.03 g that feet 1 cm either side of it, 0.3 m below,
# can hold (tan 1.9 deg).
WIND = "wind:0,3,0"


@pytest.fixture(scope="module")
def stilts(tmp_path_factory) -> Path:
    """sih_quadx on stilts: tip angle atan(0.01 / 0.3) = 1.9 deg."""
    text = SIH.read_text()
    text = text[:text.index("landing_gear:")] + (
        "landing_gear: {foot_x_m: 0.01, foot_y_m: 0.01, foot_z_m: 0.3, friction_static: 0.6, "
        "friction_kinetic: 0.45}\n")
    path = tmp_path_factory.mktemp("af") / "stilts.yaml"
    path.write_text(text.replace("name: sih_quadx", "name: stilts"))
    return path


# ---------------------------------------------------------------------------------- the monitor
def test_crash_limits_have_their_documented_values():
    assert CRASH_TILT_RAD == math.radians(60.0)
    assert CRASH_TILT_HOLD_S == 0.3
    assert NEAR_GROUND_M == 1.0
    assert CRASH_TEXTS == ("Critical failure detected", "Crash: Disarming", "Crash: ")


def _feed(mon: CrashMonitor, tilt_deg: float, height_m: float, seconds: float, t0: float = 0.0,
          armed: bool = True):
    out = None
    for k in range(int(round(seconds / 0.02)) + 1):
        out = mon.update(t0 + 0.02 * k, math.radians(tilt_deg), height_m, armed) or out
    return out


def test_tilt_beyond_60_deg_near_the_ground_for_0_3_s_is_a_crash_not_a_moment_of_it():
    # a single 0.28 s excursion to 70 deg is not a crash; 0.3 s of it is
    mon = CrashMonitor()
    assert _feed(mon, 70.0, 0.05, 0.28) is None
    assert _feed(mon, 10.0, 0.05, 0.1, t0=0.3) is None
    crash = _feed(mon, 70.0, 0.05, 0.3, t0=0.5)
    assert crash is not None and crash.source == "attitude" and "tipped over" in crash.message
    assert crash.message.startswith("crashed: tilted 70 deg at 0.05 m")
    # just below 60 deg, or high up, is not a crash
    assert _feed(CrashMonitor(), 59.9, 0.05, 2.0) is None
    assert _feed(CrashMonitor(), 80.0, 1.2, 2.0) is None


@pytest.mark.parametrize("text", ["Critical failure detected: lockdown",
                                  "Critical failure detected: terminate flight",
                                  "Crash: Disarming: AngErr=145>30, Accel=0.0<3.0"])
def test_the_autopilots_crash_messages_are_a_crash(text):
    crash = CrashMonitor().update(1.0, 0.0, 0.0, True, [text])
    assert crash is not None and crash.source == "statustext" and text in crash.message


def test_a_disarm_while_flying_is_a_crash_and_after_the_landing_is_not():
    mon = CrashMonitor()
    assert mon.update(1.0, 0.1, 2.0, True) is None
    crash = mon.update(1.1, 0.1, 1.5, False, flying=True)
    assert crash is not None and crash.source == "disarm"
    mon = CrashMonitor()
    assert mon.update(1.0, 0.1, 0.0, True, flying=False) is None
    assert mon.update(1.1, 0.1, 0.0, False, flying=False) is None


def test_a_crashed_flight_has_exit_code_4_and_survives_pickling():
    exc = FlightCrashed("crashed: tilted 90 deg at 0.05 m for 0.3 s (tipped over)", metrics={"rmse_m": 0.1})
    assert isinstance(exc, FlightError) and exc.exit_code == 4
    back = pickle.loads(pickle.dumps(exc))
    assert str(back) == str(exc) and back.metrics == {"rmse_m": 0.1}


# ---------------------------------------------------------------------------------- flights
def test_an_in_process_flight_that_tips_over_raises_crashed_with_its_metrics(stilts):
    plan = plan_from_mission(load_mission(str(ROOT / "missions" / "paper_helix.yaml"), vehicle="sih_quadx"))
    with pytest.raises(FlightCrashed) as info:
        fly_in_process(plan, disturbance=WIND, airframe=str(stilts), seed=1)
    m = info.value.metrics
    assert str(info.value).startswith("crashed: ")
    assert m["result"] == "crashed" and m["crash"].source in ("statustext", "attitude")
    assert len(m["t_s"]) > 0 and m["t_s"][-1] - m["t_s"][0] < 3.0  # it ended at the take-off


def test_demo_that_tips_over_exits_4_with_one_line_and_keeps_log_and_summary(stilts, tmp_path):
    # GIVEN the demo on the stilted airframe in a side wind, flown as sih_quadx
    out = tmp_path / "run"
    p = subprocess.run(
        [sys.executable, "-m", "offboard_fxt.cli", "demo", "--airframe", str(stilts), "--vehicle", "sih_quadx",
         "--disturbance", WIND, "--speed", "2", "--quiet", "--out", str(out)],
        capture_output=True, text=True, timeout=240, cwd=ROOT)
    # THEN it exits 4 with one error line naming the crash, the table says CRASHED, and the log
    # and the summary are there with the result "crashed"
    assert p.returncode == 4, p.stderr
    errors = [ln for ln in p.stderr.splitlines() if ln.startswith("offboard-fxt: error:")]
    assert len(errors) == 1 and "crashed:" in errors[0], p.stderr
    assert "Traceback" not in p.stderr
    assert "CRASHED" in p.stdout
    summary = json.loads((out / "summary.json").read_text())
    assert summary["result"] == "crashed" and summary["ok"] is False
    assert summary["crash"]["source"] in ("statustext", "attitude", "disarm")
    assert (out / "flight.csv").stat().st_size > 0
