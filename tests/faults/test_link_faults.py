"""Link faults flown against ``sitl-plant``: latency, jitter, loss, bursts, blackouts, one-way
outages, duplicated and reordered packets. Expected outcomes are checked on the plant's truth log.

Timeline of the hover mission at the plant's ``--ready-after 1``: estimate valid at 1 s, offboard
at ~2 s, armed at ~3 s, 1 m reached at ~5.5 s, hover until ~9 s, landed and disarmed by ~16 s
(plant seconds). Faults start at plant time 7 s, in the hover.
"""

import numpy as np
import pytest

from .harness import (
    FAULT_AFTER_ARM_S,
    assert_safe_outcome,
    fly_inprocess,
    hold_time_after,
    in_fault_window,
)

pytestmark = [pytest.mark.faults, pytest.mark.network, pytest.mark.timeout(120)]

FAULT_T_S = 7.0


def _completed(res):
    assert res.error is None, res.error
    assert res.summary["final_phase"] == "done"
    # landed and disarmed at the end of the plant log
    assert res.truth["armed"][-1] == 0 and res.truth["on_ground"][-1] == 1


def _drop_in_fault_window(duration_s, t_fault):
    """Proxy hook dropping every message in the fault window of ``duration_s`` [s]; it notes the
    window's start (plant time) in ``t_fault["t"]``."""
    def hook(tap):
        if in_fault_window(tap, duration_s):
            t_fault.setdefault("t", tap.t_armed_s + FAULT_AFTER_ARM_S)
            return []
        return None

    return hook


@pytest.mark.parametrize(
    "args",
    [
        pytest.param(["--latency-ms", "20", "--jitter-ms", "5"], id="latency20ms-jitter5ms"),
        pytest.param(["--loss", "0.1"], id="loss10pct"),
        pytest.param(["--outage", "6:0.25", "--outage", "7:0.25", "--outage", "8:0.25"], id="bursts3x0.25s"),
        pytest.param(["--jitter-ms", "10", "--reorder"], id="reordered-jitter10ms"),
    ],
)
def test_moderate_link_impairments_are_flown_through_to_landing(tmp_path, args):
    # GIVEN a link with moderate impairments (each below the 0.5 s telemetry timeout: a 0.25 s
    # burst leaves the newest state at most ~0.28 s old at 30 Hz)
    # WHEN the hover mission is flown
    res = fly_inprocess(tmp_path, plant_args=args)
    # THEN it completes (takeoff, hover, landing, disarm) and everything stayed safe
    _completed(res)
    assert_safe_outcome(res)


def test_duplicated_packets_both_ways_are_harmless(tmp_path):
    # GIVEN a proxy that sends every packet twice in both directions
    res = fly_inprocess(tmp_path, down=lambda tap: [tap.raw, tap.raw], up=lambda tap: [tap.raw, tap.raw])
    # THEN duplicates are ignored (states need increasing time; ACKs match pending commands)
    _completed(res)
    assert_safe_outcome(res)
    assert res.summary["link"]["setpoints_sent"] > 0


@pytest.mark.parametrize("duration_s", [0.5, 2.0, 10.0])
def test_telemetry_blackout_ends_in_hold_without_flyaway(tmp_path, duration_s):
    # GIVEN a blackout of both directions during the hover
    res = fly_inprocess(tmp_path, plant_args=["--outage", f"{FAULT_T_S}:{duration_s}"])
    # (precondition: armed and through the take-off before the blackout began)
    t_armed = res.first_time(0.0, lambda i: res.truth["armed"][i] == 1)
    assert t_armed <= FAULT_T_S - 3.0, f"armed only at {t_armed:.1f} s"
    # THEN the runtime stops the controller (stale telemetry) and the vehicle ends held
    assert res.error is not None and "telemetry" in res.error, res.error
    assert res.summary["fault"]["kind"] == "stale"
    assert_safe_outcome(res)
    # AND the vehicle was holding soon after the fault: the runtime's hold command, or PX4's own
    # offboard-loss failsafe (COM_OF_LOSS_T 1 s) when the hold command is itself blacked out;
    # 0.5 s telemetry timeout + 1 s failsafe + a 0.1 s commander step is the bound
    dt = hold_time_after(res, FAULT_T_S)
    assert dt <= 1.6, f"held {dt:.2f} s after the blackout began"
    assert res.truth["mode"][-1] in ("HOLD", "POSCTL")


def test_setpoints_lost_telemetry_fine_hands_over_to_px4_failsafe(tmp_path):
    # GIVEN the uplink drops everything from the runtime for 3 s (telemetry keeps flowing)
    t_fault = {}
    res = fly_inprocess(tmp_path, up=_drop_in_fault_window(3.0, t_fault))
    t0 = t_fault["t"]
    # THEN PX4 switches to its failsafe (POSCTL) after COM_OF_LOSS_T = 1 s, and the runtime sees
    # the mode change, stops and reports it without re-requesting offboard
    assert res.error is not None and "left OFFBOARD" in res.error, res.error
    t_fs = res.first_time(t0, lambda i: res.truth["mode"][i] == "POSCTL")
    assert 0.9 <= t_fs - t0 <= 1.2  # COM_OF_LOSS_T plus one 100 Hz commander step
    assert "OFFBOARD" not in res.modes_after(t_fs)
    assert_safe_outcome(res)


def test_telemetry_lost_setpoints_fine_holds(tmp_path):
    # GIVEN the downlink drops everything for 3 s while the runtime can still send
    t_fault = {}
    res = fly_inprocess(tmp_path, down=_drop_in_fault_window(3.0, t_fault))
    # THEN the runtime detects stale telemetry, stops streaming and commands HOLD, which the
    # vehicle receives at once (the uplink works): HOLD within the 0.5 s timeout + one tick
    assert res.error is not None and "telemetry" in res.error, res.error
    dt = hold_time_after(res, t_fault["t"])
    assert dt <= 0.75, f"HOLD {dt:.2f} s after telemetry stopped"
    assert res.truth["mode"][-1] == "HOLD"
    assert_safe_outcome(res)


def test_blackout_in_the_spiral_keeps_the_vehicle_within_1m_of_where_it_was(tmp_path):
    # GIVEN a 0.5 s blackout of both directions in the spiral (plant time 9 s), flown with the
    # softer gains, as the shipped missions use. (With the paper's gains, helix.yaml, the output chatters
    # between thrust 0.12 and 1.0 near the 35 deg tilt limit; the last setpoint PX4 keeps flying
    # for COM_OF_LOSS_T is then an extreme one: 2.1-5.1 m of drift measured, see
    # docs/reliability.md.)
    t0 = 9.0
    res = fly_inprocess(tmp_path, "helix_soft.yaml", plant_args=["--outage", f"{t0}:0.5"])
    tr = res.truth
    i0 = int(np.searchsorted(tr["t_s"], t0))
    p = np.column_stack([tr["x_ned_m"], tr["y_ned_m"], tr["z_ned_m"]])
    drift = float(np.max(np.linalg.norm(p[i0:] - p[i0], axis=1)))
    # THEN the vehicle stays within 1 m: a sane hover setpoint (tilt <= 5 deg, 0.86 m/s^2) held
    # for the 1 s failsafe delay moves it 0.43 m, and POSCTL brakes from < 1 m/s
    assert drift <= 1.0, f"drifted {drift:.2f} m after the blackout began"
