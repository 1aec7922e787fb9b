"""Flight sequence timing, deterministic: the real Flight loop on a fake clock against a scripted
vehicle (tests/runtime/scripted_link.py) decoded by the real Telemetry.

Every bound here is the loop's own resolution, not a load margin: the loop checks once per tick
and a tick ends at the next message or after ``poll_period_s`` (10 ms), whichever is first, so an
event that becomes due at t is acted on in (t, t + 10 ms]. Timestamps are whole milliseconds
(MAVLink ``time_boot_ms``), hence the 1 ms terms.
"""

from __future__ import annotations

import dataclasses
import logging
from pathlib import Path

import numpy as np
import pytest
from pymavlink.dialects.v20 import ardupilotmega as mavlink

from offboard_fxt.errors import FlightError
from offboard_fxt.mission.loader import load_mission
from offboard_fxt.runtime.config import RuntimeConfig
from offboard_fxt.runtime.flight import Flight
from offboard_fxt.runtime.phases import Phase
from offboard_fxt.runtime.plan import plan_from_mission

from .scripted_link import FakeClock, ScriptedLink, first

HOP = Path(__file__).parent / "missions" / "hop.yaml"
TICK_S = RuntimeConfig().poll_period_s
MS = 1e-3


@pytest.fixture(scope="module")
def hop_plan():
    return plan_from_mission(load_mission(str(HOP)))


def _fly(plan, tmp_path, link, clock, expect_error: str | None = None):
    flight = Flight(link, plan, tmp_path, clock=clock)
    link.flight = flight
    if expect_error is None:
        return flight, flight.run()
    with pytest.raises(FlightError, match=expect_error):
        flight.run()
    return flight, None


def _entered(flight, phase: Phase) -> float:
    return next(h.t_wall_s for h in flight.sm.history if h.phase == phase.value)


def _when(phase: Phase, action):
    """Hook: run ``action(link, wall)`` once, at the first delivery after the flight enters ``phase``."""
    done = []

    def hook(link, wall):
        if not done and link.flight.sm.phase == phase:
            done.append(wall)
            action(link, wall)
    return hook, done


def test_a_scripted_hop_flies_the_whole_sequence_and_lands(hop_plan, tmp_path):
    """GIVEN a vehicle that accepts every command WHEN the hop is flown THEN the phases come in the
    documented order and the flight ends DONE (the harness itself is sound)."""
    clock = FakeClock()
    link = ScriptedLink(clock)
    flight, summary = _fly(hop_plan, tmp_path, link, clock)
    assert summary["ok"] and summary["final_phase"] == "done"
    assert [h.phase for h in flight.sm.history] == [
        "connecting", "wait_ready", "streaming", "offboard", "arming", "takeoff", "tracking", "landing",
        "autoland", "done"]
    # offboard is requested after exactly stream_before_offboard_s of streaming (vehicle time)
    veh = {h.phase: h.t_vehicle_s for h in flight.sm.history}
    dt = veh["offboard"] - veh["streaming"]
    limit = hop_plan.runtime.stream_before_offboard_s
    assert limit - 1e-9 <= dt <= limit + TICK_S + MS


@pytest.mark.parametrize("speed", [1.0, 4.0])
def test_stale_telemetry_by_wall_time_holds_at_exactly_the_configured_age(hop_plan, tmp_path, speed):
    """GIVEN tracking, WHEN everything from the vehicle stops (no newer timestamp ever comes)
    THEN HOLD is entered in the first tick after the wall-time age, scaled to vehicle time by the
    plant's speed factor, exceeds telemetry_timeout_s; not before."""
    clock = FakeClock()
    link = ScriptedLink(clock, speed=speed)
    hook, stopped = _when(Phase.TRACKING, lambda lk, w: setattr(lk, "silent", True))
    link.hooks.append(hook)
    flight, _ = _fly(hop_plan, tmp_path, link, clock, expect_error="link lost")
    last_state = max(t for t, n in link.delivered if n == "LOCAL_POSITION_NED")
    assert last_state < stopped[0]
    speed_est = link.telemetry.clock.speed
    age_at_hold = (_entered(flight, Phase.HOLD) - last_state) * speed_est
    limit = hop_plan.safety.telemetry_timeout_s
    assert limit < age_at_hold <= limit + TICK_S * speed + MS
    assert flight.fault.kind == "stale"


def test_stale_position_by_vehicle_time_holds_while_messages_still_arrive_fresh(hop_plan, tmp_path):
    """GIVEN the take-off, WHEN the position estimate falls behind the attitude stream by half a
    second per second (positions keep arriving every 20 ms, fresh by wall time)
    THEN HOLD is entered when the vehicle-time age (newest timestamp minus the state's) first
    exceeds telemetry_timeout_s: at 2x the limit after the lag began, within one state period.
    (The lag starts with the take-off so that the hold comes before the land segment: the
    scripted vehicle does not move, and in the land segment it stands at its arming height,
    which is a touchdown.)"""
    clock = FakeClock()
    link = ScriptedLink(clock)

    def start_lag(lk, wall):
        lk.position_lag_s = lambda w: 0.5 * (w - wall)
    hook, started = _when(Phase.TAKEOFF, start_lag)
    link.hooks.append(hook)
    flight, _ = _fly(hop_plan, tmp_path, link, clock, expect_error="telemetry")
    limit = hop_plan.safety.telemetry_timeout_s
    age_at_hold = 0.5 * (_entered(flight, Phase.HOLD) - started[0])
    # the age grows 10 ms per 20 ms state; judged at the state's arrival
    assert limit < age_at_hold <= limit + 0.5 * 0.02 + MS
    assert flight.fault.kind == "stale"
    # AND positions kept arriving every state period up to the hold: by wall time none was stale
    t_hold = _entered(flight, Phase.HOLD)
    arrivals = [t for t, n in link.delivered if n == "LOCAL_POSITION_NED" and t <= t_hold]
    assert float(np.max(np.diff(arrivals))) <= 0.02 + MS


def test_offboard_not_confirmed_by_the_heartbeat_fails_at_the_timeout_without_arming(hop_plan, tmp_path):
    """GIVEN a vehicle that ACKs OFFBOARD but whose heartbeat never shows it
    WHEN offboard_timeout_s passes THEN the flight fails naming the timeout, in the first tick
    after it, with no ARM command sent and no setpoint after the failure."""
    clock = FakeClock()
    link = ScriptedLink(clock)
    link.ignore_modes = {"OFFBOARD"}
    flight, _ = _fly(hop_plan, tmp_path, link, clock, expect_error="OFFBOARD not confirmed within 5 s")
    t_fail = _entered(flight, Phase.FAILED)
    dt = t_fail - _entered(flight, Phase.OFFBOARD)
    assert hop_plan.runtime.offboard_timeout_s < dt <= hop_plan.runtime.offboard_timeout_s + TICK_S + MS
    assert [n for _, n in link.commands] == ["SET_MODE OFFBOARD"]
    assert all(t <= t_fail for t, _ in link.setpoints)


def test_after_touchdown_disarm_is_sent_at_exactly_the_configured_time_and_the_flight_ends_done(
        hop_plan, tmp_path):
    """GIVEN the mission ends and the autopilot lands but does not disarm by itself
    WHEN the vehicle has reported ON_GROUND for disarm_after_landed_s THEN DISARM is sent (once),
    in the first tick after; the vehicle disarms and the flight ends DONE."""
    clock = FakeClock()
    link = ScriptedLink(clock)
    flight, summary = _fly(hop_plan, tmp_path, link, clock)
    t_land = first(link.commands, "LAND")
    # the first EXTENDED_SYS_STATE after the landing took effect reports ON_GROUND
    t_ground = first(link.delivered, "EXTENDED_SYS_STATE", after_s=t_land + 0.02)
    t_disarm = first(link.commands, "DISARM")
    limit = hop_plan.runtime.disarm_after_landed_s
    assert limit < t_disarm - t_ground <= limit + TICK_S + MS
    assert [n for _, n in link.commands].count("DISARM") == 1
    assert summary["final_phase"] == "done"


def test_a_vehicle_that_refuses_to_disarm_fails_at_the_land_timeout(hop_plan, tmp_path):
    """GIVEN a landed vehicle that refuses DISARM and never disarms, and land_timeout_s = 8 s
    WHEN 8 s pass after the landing command THEN the flight fails naming the timeout."""
    plan = dataclasses.replace(hop_plan, runtime=RuntimeConfig(land_timeout_s=8.0))
    clock = FakeClock()
    link = ScriptedLink(clock)
    link.refuse = {"DISARM": mavlink.MAV_RESULT_DENIED}
    flight, _ = _fly(plan, tmp_path, link, clock, expect_error="not disarmed within 8 s")
    dt = _entered(flight, Phase.FAILED) - _entered(flight, Phase.AUTOLAND)
    assert 8.0 < dt <= 8.0 + TICK_S + MS


def test_a_link_that_dies_during_the_landing_ends_the_flight_at_link_lost_s(hop_plan, tmp_path):
    """GIVEN the autopilot's landing under way WHEN the vehicle goes silent (no heartbeat, no state)
    THEN the flight fails as link lost in autoland, in the first tick after link_lost_s of silence."""
    clock = FakeClock()
    link = ScriptedLink(clock)
    hook, _ = _when(Phase.AUTOLAND, lambda lk, w: setattr(lk, "silent", True))
    link.hooks.append(hook)
    flight, _ = _fly(hop_plan, tmp_path, link, clock, expect_error="link lost in autoland")
    last = max(t for t, _ in link.delivered)
    dt = _entered(flight, Phase.FAILED) - last
    assert hop_plan.runtime.link_lost_s < dt <= hop_plan.runtime.link_lost_s + TICK_S + MS
    assert "DISARM" not in [n for _, n in link.commands]


def test_phase_changes_and_the_stale_state_are_reported_through_logging(hop_plan, tmp_path, caplog):
    """GIVEN the wall-time stale case WHEN flown with the runtime's loggers at INFO
    THEN every phase change is an INFO record of ``offboard_fxt.runtime.flight`` naming both
    phases, and the stale state is one WARNING giving its vehicle-time and wall-time ages."""
    caplog.set_level(logging.INFO, logger="offboard_fxt.runtime")
    clock = FakeClock()
    link = ScriptedLink(clock)
    hook, _ = _when(Phase.TRACKING, lambda lk, w: setattr(lk, "silent", True))
    link.hooks.append(hook)
    flight, _ = _fly(hop_plan, tmp_path, link, clock, expect_error="link lost")
    recs = [r for r in caplog.records if r.name == "offboard_fxt.runtime.flight"]
    changes = [r.getMessage() for r in recs if r.levelno == logging.INFO and " -> " in r.getMessage()]
    assert [m.split(" at ")[0] for m in changes] == [
        f"{a.phase} -> {b.phase}" for a, b in zip(flight.sm.history[:-1], flight.sm.history[1:], strict=True)]
    stale = [r.getMessage() for r in recs if r.levelno == logging.WARNING and "state stale" in r.getMessage()]
    assert len(stale) == 1 and "by vehicle time" in stale[0] and "by wall time" in stale[0]


def test_the_loop_delay_handed_to_the_step_counts_the_link_both_ways(hop_plan, tmp_path, monkeypatch):
    """GIVEN a link whose TIMESYNC round trip is 40 ms (20 ms each way) WHEN the hop is flown
    THEN every control step is told a delay of the state's local age plus 40 ms: the sample was
    already half a round trip old when it arrived, and the setpoint takes the other half (before:
    only the setpoint's 20 ms, so a prediction left the downlink's latency in the loop)."""
    from offboard_fxt.control.step import ControlStep

    delays = []
    orig = ControlStep.update

    def update(step, state, ref, **kw):
        delays.append(kw.get("delay_s"))
        return orig(step, state, ref, **kw)

    monkeypatch.setattr(ControlStep, "update", update)
    clock = FakeClock()
    link = ScriptedLink(clock)
    link.stats.rtt_s.append(0.040)
    flight, summary = _fly(hop_plan, tmp_path, link, clock)
    assert summary["ok"] and len(delays) > 100
    # the local age is at most one tick (the fake clock moves in ticks), so the link's 40 ms is
    # the whole of the rest
    assert np.all(np.asarray(delays) >= 0.040 - 1e-9)
    assert np.all(np.asarray(delays) <= 0.040 + TICK_S + MS)


def test_with_prediction_the_logged_error_is_against_the_reference_of_the_states_own_time(tmp_path):
    """GIVEN the hop with delay compensation on (``loop.predict``) WHEN it is flown over a link
    with no delay and over one with a 0.2 s round trip THEN the logged reference (and so the
    logged error and the tracking metrics) is the same function of the state's time in both:
    the step is handed the reference 0.2 s ahead (where its command acts), the error is not
    measured against it (before: against it, a 0.1 m error during the 0.5 m/s take-off of a
    motionless vehicle that was not there)."""
    from offboard_fxt.mission.loader import parse_mission_text
    from offboard_fxt.runtime.flightlog import read_log

    text = HOP.read_text().replace("segments:", "loop: {predict: true}\nsegments:")
    plan = plan_from_mission(parse_mission_text(text, str(HOP)))
    zd = {}
    for rtt in (0.0, 0.2):
        clock = FakeClock()
        link = ScriptedLink(clock)
        if rtt:
            link.stats.rtt_s.append(rtt)
        d = tmp_path / f"rtt{rtt}"
        _, summary = _fly(plan, d, link, clock)
        assert summary["ok"]
        _, c = read_log(d)
        take = np.array([s.endswith(":takeoff") for s in c["segment"]])
        t, z_ref, ez = c["t_s"][take], c["zd_m"][take], c["ez_m"][take]
        assert np.allclose(ez, c["z_m"][take] - z_ref, atol=1e-6)
        zd[rtt] = (t - t[0], z_ref)
    (t0, z0), (t1, z1) = zd[0.0], zd[0.2]
    n = min(t0.size, t1.size)
    # the same reference at the same time since take-off began (one 20 ms sample of slack)
    assert np.max(np.abs(np.interp(t1[:n], t0, z0) - z1[:n])) < 0.5 * 0.02 + 1e-6


def _delete_log(link, wall):
    link.flight.log.csv_path.unlink()


def test_a_flight_log_deleted_in_the_take_off_lands_at_once_and_fails(hop_plan, tmp_path):
    """GIVEN the flight log deleted in the take-off (its writes then go into a file nobody can read)
    THEN the next flush (at most 50 ticks later) sees it, the landing is commanded in that tick,
    and the flight ends FAILED naming the log; the summary says so."""
    clock = FakeClock()
    link = ScriptedLink(clock)
    hook, done = _when(Phase.TAKEOFF, _delete_log)
    link.hooks.append(hook)
    flight, _ = _fly(hop_plan, tmp_path, link, clock,
                     expect_error="flight log .*flight.csv: the file was deleted; logging stopped; landed and disarmed")
    phases = [h.phase for h in flight.sm.history]
    assert phases[-3:] == ["takeoff", "autoland", "failed"], phases
    t_land = first(link.commands, "LAND")
    # detection within one flush period of 50 states (20 ms apart at x1) plus a tick
    assert done and 0.0 < t_land - done[0] <= 50 * 0.02 + TICK_S + MS
    assert flight.last_summary["ok"] is False and "deleted" in flight.last_summary["error"]


def test_a_flight_log_lost_before_arming_stops_without_arming(hop_plan, tmp_path):
    clock = FakeClock()
    link = ScriptedLink(clock)
    hook, _ = _when(Phase.STREAMING, _delete_log)
    link.hooks.append(hook)
    flight, _ = _fly(hop_plan, tmp_path, link, clock,
                     expect_error="the file was deleted; logging stopped; the vehicle was not armed")
    assert "ARM" not in [n for _, n in link.commands] and not link.armed
