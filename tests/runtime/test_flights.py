"""End-to-end flights against ``sitl-plant`` subprocesses (real sockets, real plant, real MAVSDK).

Tracking bounds are measured: each flight below was flown three times at its test speed (--speed
5) on the shared 2-core machine while other work ran (``python -m pytest -s -p no:randomly
tests/runtime/test_flights.py``, three runs; the printed ``tracking`` line). RMSE [m], worst of
three and the bound (3x the worst):

    short helix, PX4, case-1 disturbance     0.0117 0.0111 0.0112 -> 0.035
    short helix, ArduPilot dialect           0.0112 0.0111 0.0113 -> 0.035 (same mission, same bound)
    short helix, MAVSDK backend              0.0875 0.0121 0.0118 -> 0.26
    short helix, 20 ms latency, jitter, loss 0.214  0.134  0.091  -> 0.65
    hop (tcp, serial, signed)                0.0011-0.0013 -> 0.085, from the signed test's
                                             first attempt: 0.015, 0.028, 0.015 in three of four
                                             file runs (that attempt then failed and its rerun
                                             flew 0.0011; the cause is not yet found)

Why 3x: the floor (0.010 m in-process for the helix, no delay) is the control law's; what moves
the RMSE is the effective loop delay, and in-process with an injected setpoint delay the same
mission gives 0.05 m at 34 ms and 0.41 m at 100 ms of delay: RMSE grows faster than linearly with
delay, so 3x the worst is about 1.5x the worst effective delay seen (at --speed 5, 34 ms of plant
time is 7 ms of wall time). A scheduling stall beyond that shows as stale telemetry and HOLD; the
test then fails by the machine's load and gets its one rerun (tests/conftest.py). The missions'
abort limit (2 m) and geofence (4 m) stay active.
"""

import json

import pytest

from offboard_fxt.runtime.flightlog import read_log

pytestmark = [pytest.mark.network, pytest.mark.timeout(180)]

RMSE_BOUND_HELIX_M = 0.035
RMSE_BOUND_HELIX_MAVSDK_M = 0.26
RMSE_BOUND_IMPAIRED_M = 0.65
RMSE_BOUND_HOP_M = 0.085


def _assert_full_flight(summary, err, bound):
    print("tracking", summary["tracking"], "link", summary["link"]["state_age_ms"], summary["link"]["compute_ms"])
    assert err is None, err
    assert summary["ok"] and summary["final_phase"] == "done"
    phases = [p["phase"] for p in summary["phases"]]
    # the sequence of the issue, in order: ready, stream, offboard, arm, fly, land, disarmed
    order = ["wait_ready", "streaming", "offboard", "arming", "takeoff", "tracking", "landing",
             "autoland", "done"]
    seen = [p for p in phases if p in order]
    assert [p for i, p in enumerate(seen) if i == 0 or p != seen[i - 1]] == order, phases
    assert summary["tracking"]["rmse_m"] < bound
    # 50 Hz asked in vehicle time; at 5x that is 250 Hz of wall time, which a loaded 2-core
    # machine does not always give: at least half of it on average, and never a gap near PX4's
    # 1 s offboard-loss timeout (the runtime's own floor is 10 Hz: 0.1 s plus scheduling)
    assert summary["link"]["setpoint_rate_hz_vehicle_time"] >= 25.0
    assert summary["link"]["setpoint_max_gap_s_vehicle_time"] < 0.5


def test_px4_loopback_flight_takes_off_tracks_lands_and_disarms(fly_plant, tmp_path):
    # GIVEN a PX4-like plant at 5x with case-1 disturbance / WHEN the short helix is flown
    summary, err = fly_plant(plant_args=["--disturbance", "case1"])
    # THEN the whole sequence ran, tracking is within bound, and the log is complete
    _assert_full_flight(summary, err, RMSE_BOUND_HELIX_M)
    cfg, cols = read_log(tmp_path / "log")
    assert cfg["autopilot"] == "px4" and cfg["controller"]["name"] == "fxt"
    assert {"tracking", "landing"} <= set(cols["phase"])
    stored = json.loads((tmp_path / "log" / "summary.json").read_text())
    assert stored["tracking"]["rmse_m"] == pytest.approx(summary["tracking"]["rmse_m"])


def test_px4_flight_with_latency_jitter_and_loss_still_completes(fly_plant):
    # GIVEN 20 ms one-way latency, 5 ms jitter and 2 % loss in both directions
    summary, err = fly_plant(plant_args=["--disturbance", "case1", "--latency-ms", "20",
                                         "--jitter-ms", "5", "--loss", "0.02"])
    # THEN it still completes within the looser bound
    _assert_full_flight(summary, err, RMSE_BOUND_IMPAIRED_M)
    # AND the measured TIMESYNC round trip, in plant time, shows the 2 x 20 ms of latency
    # (the plant delays in plant time; 10 % allowance for the speed estimate)
    link = summary["link"]
    assert link["rtt_ms_p50"] * link["speed_factor"] >= 0.9 * 40.0


def test_ardupilot_dialect_flies_guided_nogps_with_thrust_as_thrust(fly_plant):
    # GIVEN an ArduCopter-like plant (GUID_OPTIONS 0 at boot)
    summary, err = fly_plant(plant_args=["--autopilot", "ardupilot", "--disturbance", "case1"])
    # THEN the flight completes; the dialect was chosen from the heartbeat
    assert summary["link"]["autopilot"] == "ardupilot"
    _assert_full_flight(summary, err, RMSE_BOUND_HELIX_M)


def test_tcp_link_flies(fly_plant):
    # GIVEN the plant as a TCP server (ArduPilot SITL style) and the runtime as client
    summary, err = fly_plant("hop.yaml", transport="tcp")
    _assert_full_flight(summary, err, RMSE_BOUND_HOP_M)


def test_serial_link_over_a_pseudo_terminal_pair_flies(fly_plant):
    # GIVEN plant and runtime on the two ends of a pty pair at 921600 baud
    summary, err = fly_plant("hop.yaml", transport="serial")
    _assert_full_flight(summary, err, RMSE_BOUND_HOP_M)


@pytest.mark.mavsdk
def test_mavsdk_backend_flies_the_same_mission(fly_plant):
    # GIVEN the real MAVSDK 4.x library as the MAVLink client
    summary, err = fly_plant(backend="mavsdk", plant_args=["--disturbance", "case1"])
    _assert_full_flight(summary, err, RMSE_BOUND_HELIX_MAVSDK_M)


def test_signed_link_flies_and_an_unsigned_runtime_cannot_take_control(fly_plant, tmp_path):
    # GIVEN a plant that requires MAVLink 2 signing with a 32-byte key
    key = bytes(range(100, 132))
    (tmp_path / "key").write_bytes(key)
    (tmp_path / "key").chmod(0o600)  # a key readable by others is refused
    # WHEN the runtime signs with the same key / THEN the flight completes
    summary, err = fly_plant("hop.yaml", plant_args=["--signing-key", str(tmp_path / "key")],
                             signing_key=key)
    _assert_full_flight(summary, err, RMSE_BOUND_HOP_M)
    # AND without the key its commands are dropped: it never gets OFFBOARD and never arms
    summary, err = fly_plant("hop.yaml", plant_args=["--signing-key", str(tmp_path / "key")])
    assert err is not None and "not armed" in err and "OFFBOARD" in err, err
