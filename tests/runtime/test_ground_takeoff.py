"""The take-off of the bundled sih_quadx as ``offboard-fxt demo --airframe sih_quadx`` flies it:
nothing that needs air while the vehicle stands on the ground.

On real PX4 v1.16 SIH (``docs/real-sitl/px4-v1.16-sih_takeoff_*.csv``) the landed state clears as
soon as the thrust leaves idle and EKF2's estimate drifts while the vehicle stands; released on
that, the loop commanded 29-35 deg of tilt on the ground before the vehicle really lifted off.
The plant models both (its land detector and its estimate's ground drift) and a vehicle on legs
that tips over. Target (the take-off work): at most 3 deg of tilt commanded between arming and
the true lift-off (plant truth), and no crash.
"""

from __future__ import annotations

import csv
import math
from pathlib import Path

import numpy as np
import pytest

from offboard_fxt.errors import FlightCrashed, FlightError
from offboard_fxt.link.pymavlink_link import PymavlinkLink
from offboard_fxt.mission.loader import load_mission
from offboard_fxt.runtime.flight import Flight
from offboard_fxt.runtime.inprocess import fly_in_process
from offboard_fxt.runtime.plan import plan_from_mission
from offboard_fxt.runtime.plant_process import PlantProcess, free_port

ROOT = Path(__file__).resolve().parents[2]
DEMO_MISSION = ROOT / "missions" / "paper_helix.yaml"
GROUND_TILT_MAX_DEG = 3.0
"""Largest tilt the loop may command before the true lift-off [deg] (the take-off target)."""
ROUND_DEG = 1e-9
"""The limit's own round trip (roll/pitch -> quaternion -> tilt) in float64 [deg]."""
WIRE_ROUND_DEG = 1e-4
"""The same over MAVLink, where the quaternion crosses as float32 (7 digits: a 3 deg tilt reads
back within 1e-5 deg) [deg]."""


def _demo_plan():
    # what `offboard-fxt demo --airframe sih_quadx` flies: the default mission with the bundled
    # sih_quadx vehicle (gains auto, observer auto, the shipped loop options)
    return plan_from_mission(load_mission(str(DEMO_MISSION), vehicle="sih_quadx"))


def _ground_tilt_deg(out: dict) -> float:
    """Largest commanded tilt from arming to the first tick the plant's truth is off the ground."""
    on = np.asarray(out["true_on_ground"], dtype=bool)
    n = int(np.argmax(~on)) if (~on).any() else on.size
    return float(np.degrees(np.max(out["tilt_cmd_rad"][:n]))) if n else 0.0


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_sih_quadx_commands_at_most_3_deg_on_the_ground_before_lift_off_in_process(seed):
    # GIVEN the demo's flight on sih_quadx in process, calm air (the real SITL had no wind)
    try:
        out = fly_in_process(_demo_plan(), disturbance="none", airframe="sih_quadx", seed=seed)
        crash = None
    except FlightCrashed as exc:
        out, crash = exc.metrics, str(exc)
    tilt = _ground_tilt_deg(out)
    # THEN no crash, and no more than 3 deg of tilt commanded while it stands on the ground
    assert crash is None, crash
    assert tilt <= GROUND_TILT_MAX_DEG + ROUND_DEG, f"{tilt:.1f} deg commanded on the ground before the true lift-off"


def _tilt_of(qw: float, qx: float, qy: float, qz: float) -> float:
    n = qw * qw + qx * qx + qy * qy + qz * qz
    return math.degrees(math.acos(max(-1.0, min(1.0, 1 - 2 * (qx * qx + qy * qy) / n))))


def _takeoff_plan(tmp_path: Path):
    """The demo's take-off segment, then a short hold and the landing, as the sih_quadx vehicle."""
    mission = tmp_path / "takeoff.yaml"
    head, _, _ = DEMO_MISSION.read_text().partition("segments:")
    mission.write_text(head + "segments:\n  - {type: takeoff, height_m: 1.0, speed_m_s: 0.5}\n"
                       "  - {type: hold, duration_s: 1.0}\n  - {type: land, speed_m_s: 0.5}\n")
    return plan_from_mission(load_mission(str(mission), vehicle="sih_quadx"))


def _fly_takeoff_over_mavlink(tmp_path, airframe: str, seed: int) -> tuple[float, bool, str | None]:
    """The demo's take-off (its take-off segment, then a short hold and the landing) flown as
    the ``sih_quadx`` vehicle over MAVLink against ``sitl-plant --airframe AIRFRAME`` (its truth
    log on), calm air: (largest tilt sent between arming and the true lift-off [deg], crashed,
    the flight's error or None)."""
    plan = _takeoff_plan(tmp_path)
    port, plant_port = free_port(), free_port()
    logs = tmp_path / "plant"
    args = ["--speed", "2", "--quiet", "--airframe", airframe, "--disturbance", "none",
            "--log", str(logs), "--seed", str(seed)]
    error = None
    with PlantProcess(f"udp:{plant_port}:127.0.0.1:{port}", args, log_file=tmp_path / "plant.log"):
        try:
            Flight(PymavlinkLink(f"udpin://127.0.0.1:{port}"), plan, tmp_path / "log").run()
        except FlightError as exc:
            error = str(exc)
    truth = list(csv.DictReader(open(logs / "truth.csv")))
    sent = [r for r in csv.DictReader(open(logs / "setpoints.csv")) if r["msg"] == "SET_ATTITUDE_TARGET"]
    t_arm = next(float(r["t_s"]) for r in truth if r["armed"] == "1")
    t_lift = next(float(r["t_s"]) for r in truth if float(r["t_s"]) > t_arm and r["on_ground"] == "0")
    tilt = max((_tilt_of(*(float(r[k]) for k in ("qw", "qx", "qy", "qz"))) for r in sent
                if t_arm <= float(r["t_s"]) < t_lift), default=0.0)
    return tilt, any(r["crashed"] == "1" for r in truth), error


def test_sih_quadx_commands_at_most_3_deg_on_the_ground_before_lift_off_over_mavlink(tmp_path):
    # GIVEN the same vehicle and loop over MAVLink against sitl-plant, sih_quadx on its legs
    tilt, crashed, error = _fly_takeoff_over_mavlink(tmp_path, "sih_quadx", seed=1)
    # THEN no crash, and no more than 3 deg of tilt sent while it stood on the ground
    assert not crashed and error is None, error
    assert tilt <= GROUND_TILT_MAX_DEG + WIRE_ROUND_DEG, f"{tilt:.1f} deg sent on the ground before the true lift-off"


def test_on_px4_sihs_own_ground_and_estimate_at_most_3_deg_before_lift_off_over_mavlink(tmp_path):
    # GIVEN PX4 SIH as the real take-offs flew it: sih_quadx_ekf2 (SIH's ground holds the
    # position and lets the attitude lean; EKF2's estimate, its velocity reading against the
    # lean), seed 4, whose estimate's height rises 0.22 m on the ground (the real take-offs:
    # 0.04-0.16 m; the loop reads it as a climb and holds the thrust low, so the vehicle stands
    # longer). The loop without the lift-off physics, the ground phase and the start-up blend
    # (the state the real logs were flown with) sent 35 deg here, the mission's tilt limit, as
    # on real PX4 (29-35 deg); on seeds 1-3 and 5-7, whose estimated height did not rise, 4-18.
    tilt, crashed, error = _fly_takeoff_over_mavlink(tmp_path, "sih_quadx_ekf2", seed=4)
    # THEN no crash, and no more than 3 deg of tilt sent while it stood on the ground
    assert not crashed and error is None, error
    assert tilt <= GROUND_TILT_MAX_DEG + WIRE_ROUND_DEG, f"{tilt:.1f} deg sent on the ground before the true lift-off"


def test_on_px4_sihs_ground_the_loops_own_touchdown_leaves_at_most_3_deg_in_process(tmp_path):
    # GIVEN the demo's take-off, hold and landing flown in process as the sih_quadx vehicle on
    # sih_quadx_ekf2 (SIH's ground lets the attitude lean), case 1, seed 2: the ground stops the
    # 0.5 m/s descent while the estimate still reads 0.17 m up. Before the impact criterion the
    # loop flew on for 0.5 s there and answered the stop with 35 deg, and after the touchdown
    # the vehicle stood at 34-44 deg
    plan = _takeoff_plan(tmp_path)
    out = fly_in_process(plan, disturbance="case1", airframe="sih_quadx_ekf2", seed=2)
    # THEN the touchdown was decided, and from the vehicle's first contact after it the vehicle
    # stood within 3 deg (the plant's truth), sent level at the touchdown thrust
    assert out["result"] == "ok" and math.isfinite(out["t_touchdown_s"])
    assert out["tilt_after_touchdown_deg"] <= GROUND_TILT_MAX_DEG, out["tilt_after_touchdown_deg"]


def test_a_landing_whose_estimate_reads_low_still_reaches_the_ground_before_its_touchdown():
    """GIVEN the shipped helix flown in process on sih_quadx (its vehicle section, gains and
    observer auto), calm, seed 3: by the end of the flight the estimate's height reads 0.8 m
    low (EKF2's wander on PX4 SIH, 0.2-0.8 m over a minute). Before, the landing took the
    estimate's 10 cm above the arming height for the ground and declared the touchdown with the
    vehicle 0.86 m up, which then fell at the touchdown thrust.
    THEN the touchdown is declared with the vehicle at most 5 cm up (the landing descended on
    through the estimated ground until the real one stopped it) and the vehicle stands within
    3 deg after it."""
    mission = load_mission(str(ROOT / "missions" / "paper_helix.yaml"), vehicle="sih_quadx")
    plan = plan_from_mission(mission)
    out = fly_in_process(plan, disturbance="none", airframe="sih_quadx", seed=3)
    assert out["result"] == "ok" and math.isfinite(out["t_touchdown_s"])
    assert out["pos_enu_m"][-1, 2] - out["true_height_m"][-1] < -0.5  # the estimate reads low
    i = min(int(np.searchsorted(out["t_s"], out["t_touchdown_s"])), len(out["t_s"]) - 1)
    assert out["true_height_m"][i] <= 0.05, out["true_height_m"][i]
    assert out["tilt_after_touchdown_deg"] <= GROUND_TILT_MAX_DEG


def test_the_tilt_from_contact_counts_the_setpoint_in_force_when_the_legs_touch():
    """GIVEN the shipped helix flown in process on x500 (its plant reports the truth) under
    case 1, whose 0.5 m/s^2 sideways force the vehicle leans against to the ground:
    asin(0.5 / 9.81) = 2.9 deg of tilt when its legs touch.
    THEN the flight reports its true contact, and the tilt counted from it is that lean (the
    setpoint in force at the contact, sent from the air, and the vehicle's own; 2.5-3.3 deg: the
    sine's phase at the contact and the feedback's share), more than the vehicle's own after the
    touchdown decision, which is levelled; the thrust in force at the contact is the descent's
    (0.8-1.1 hover), not the touchdown thrust."""
    mission = load_mission(str(ROOT / "missions" / "paper_helix.yaml"), vehicle="x500")
    plan = plan_from_mission(mission)
    out = fly_in_process(plan, disturbance="case1", airframe="x500", seed=1)
    assert out["result"] == "ok" and math.isfinite(out["t_touchdown_s"])
    assert out["t_true_touchdown_s"] <= out["t_touchdown_s"]
    assert 2.5 <= out["tilt_from_contact_deg"] <= 3.3, out["tilt_from_contact_deg"]
    assert out["tilt_from_contact_deg"] > out["tilt_after_touchdown_deg"] + 1.0
    assert 0.8 <= out["thrust_from_contact_norm"] / plan.thrust.hover_thrust <= 1.1


def test_the_error_logged_at_lift_off_is_against_the_reference_flown_over_mavlink(tmp_path):
    """GIVEN the demo's take-off over MAVLink as the sih_quadx vehicle on sitl-plant's
    sih_quadx, seed 3, whose estimate drifts sideways while the vehicle stands (the mission is
    then flown from where it lifts off). Before, the runtime read that shift before the lift-off
    tick's update had latched it, so that one tick's logged error and the take-off segment's
    peak error carried the whole drift (6 cm here, 13 cm in the helix's take-off on this seed;
    the vehicle did not move).
    THEN the logged horizontal error never steps more than 3 cm from one tick to the next in the
    take-off (a tick is 33 ms: the vehicle's sideways speed there, under 0.3 m/s, moves it 1 cm)
    and the take-off's peak error stays within its 0.10 m target."""
    from offboard_fxt.runtime.flightlog import read_log

    plan = _takeoff_plan(tmp_path)
    port, plant_port = free_port(), free_port()
    args = ["--speed", "2", "--quiet", "--airframe", "sih_quadx", "--disturbance", "none", "--seed", "3"]
    with PlantProcess(f"udp:{plant_port}:127.0.0.1:{port}", args, log_file=tmp_path / "plant.log"):
        summary = Flight(PymavlinkLink(f"udpin://127.0.0.1:{port}"), plan, tmp_path / "log").run()
    _, c = read_log(tmp_path / "log")
    takeoff = np.array([s.endswith(":takeoff") for s in c["segment"]]) & np.isfinite(c["ex_m"])
    exy = np.hypot(c["ex_m"][takeoff], c["ey_m"][takeoff])
    assert takeoff.sum() > 30
    assert np.max(np.abs(np.diff(exy))) < 0.03, np.max(np.abs(np.diff(exy)))
    assert summary["takeoff"]["peak_m"] <= 0.10, summary["takeoff"]


def test_the_summary_reports_the_hold_activity_and_the_touchdown_as_the_log_and_the_truth_show(tmp_path):
    """GIVEN the demo's take-off, a 1 s hold and the landing over MAVLink as the sih_quadx
    vehicle on sitl-plant's sih_quadx (calm air, its truth log on)
    THEN summary.json's ``activity`` is the hold's roll / pitch command std as the flight log
    gives it (one hold, the same function over the same ticks: equal to float rounding), and its
    ``ground`` section has, after the touchdown decision, the vehicle's own largest tilt (the
    reported attitude from the decision to the disarm, as the log's rows read it; within the
    touchdown target of 3 deg: the loop levels at the decision) and the time to the disarm as
    the autopilot's heartbeat shows it: not before the plant's truth log disarms and at most one
    heartbeat (1 s) and one state sample (33 ms) after."""
    from offboard_fxt.runtime.activity import hold_activity_from_log
    from offboard_fxt.runtime.flightlog import read_log

    plan = _takeoff_plan(tmp_path)
    port, plant_port = free_port(), free_port()
    logs = tmp_path / "plant"
    args = ["--speed", "2", "--quiet", "--airframe", "sih_quadx", "--disturbance", "none",
            "--log", str(logs), "--seed", "1"]
    with PlantProcess(f"udp:{plant_port}:127.0.0.1:{port}", args, log_file=tmp_path / "plant.log"):
        summary = Flight(PymavlinkLink(f"udpin://127.0.0.1:{port}"), plan, tmp_path / "log").run()
    _, c = read_log(tmp_path / "log")
    act = hold_activity_from_log(c)
    a = summary["activity"]
    assert a["holds"] == act.n_holds == 1
    assert a["hold_roll_std_deg"] == pytest.approx(act.roll_std_deg, rel=1e-9)
    assert a["hold_pitch_std_deg"] == pytest.approx(act.pitch_std_deg, rel=1e-9)
    assert 0.9 <= a["hold_s"] <= 1.0
    g = summary["ground"]
    t_td = _armed_at(summary) + g["touchdown_after_arming_s"]
    # the summary counts from the decision's state sample and its times from the state sample
    # at arming; the phases' vehicle times are the clock's estimate at the switch, up to a state
    # period after that sample, so the decision is one of the rows within a period before t_td
    # (missing it misses the tilt the vehicle arrived with, the largest: 0.72 against 0.41 deg)
    t = c["t_s"]
    period = float(np.median(np.diff(t)))
    tilt_all = np.degrees(np.arccos(np.clip(np.cos(c["roll_rad"]) * np.cos(c["pitch_rad"]), -1, 1)))
    starts = [float(x) for x in t[(t > t_td - 1.5 * period) & (t <= t_td + 1e-9)]] or [t_td]
    maxes = [float(tilt_all[t >= t0].max()) for t0 in starts if (t >= t0).any()]
    assert maxes
    assert g["max_tilt_after_touchdown_deg"] <= GROUND_TILT_MAX_DEG
    assert any(g["max_tilt_after_touchdown_deg"] == pytest.approx(m, abs=1e-6) for m in maxes), (
        g["max_tilt_after_touchdown_deg"], maxes)
    truth = list(csv.DictReader(open(logs / "truth.csv")))
    t_disarm = next(float(r["t_s"]) for r in truth if float(r["t_s"]) > t_td and r["armed"] == "0")
    assert t_disarm - t_td - 1e-6 <= g["disarm_after_touchdown_s"] <= t_disarm - t_td + 1.0 + 0.034


def _armed_at(summary: dict) -> float:
    """Vehicle time of arming (the take-off phase's start) from the summary's phases [s]."""
    return next(p["t_vehicle_s"] for p in summary["phases"] if p["phase"] == "takeoff")
