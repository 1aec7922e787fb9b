"""The phase table, exhaustively, and the exact default of every flight-sequence timeout."""

import pytest

from offboard_fxt.runtime.config import RuntimeConfig
from offboard_fxt.runtime.phases import (
    ALLOWED,
    TRANSITIONS,
    Event,
    Phase,
    PhaseMachine,
    next_phase,
    segment_event,
)

P, E = Phase, Event
FLYING = (P.TAKEOFF, P.TRACKING, P.LANDING)
EXPECTED = {
    (P.CONNECTING, E.HEARTBEAT): P.WAIT_READY,
    (P.WAIT_READY, E.ESTIMATE_VALID): P.STREAMING,
    (P.STREAMING, E.STREAMED): P.OFFBOARD,
    (P.OFFBOARD, E.OFFBOARD_CONFIRMED): P.ARMING,
    (P.AUTOLAND, E.DISARMED): P.DONE,
    (P.HOLD, E.LAND): P.AUTOLAND,
    **{(src, E.LAND): P.AUTOLAND for src in FLYING},
    **{(src, ev): dst for src in (P.ARMING, *FLYING)
       for ev, dst in ((E.SEGMENT_TAKEOFF, P.TAKEOFF), (E.SEGMENT_TRACK, P.TRACKING),
                       (E.SEGMENT_LAND, P.LANDING))},
    **{(src, E.FAULT): P.HOLD for src in Phase if src not in (P.DONE, P.FAILED)},
    **{(src, E.FAIL): P.FAILED for src in Phase if src not in (P.DONE, P.FAILED)},
}
"""The sequence written out by hand from the module docstring, independent of the table's code."""

PAIRS = [(ph, ev) for ph in Phase for ev in Event]


def test_the_table_is_exactly_the_documented_sequence():
    """GIVEN the hand-written sequence WHEN compared with the module's table THEN they are equal."""
    assert TRANSITIONS == EXPECTED


@pytest.mark.parametrize("phase,event", PAIRS, ids=[f"{p.value}-{e.value}" for p, e in PAIRS])
def test_every_phase_event_pair_is_either_the_documented_transition_or_refused(phase, event):
    """GIVEN any phase and any event
    WHEN the event is applied (pure function and machine)
    THEN the result is the documented next phase, or the pair is refused and the phase kept."""
    sm = PhaseMachine(0.0)
    sm.phase = phase
    if (phase, event) in EXPECTED:
        assert next_phase(phase, event) is EXPECTED[(phase, event)]
        assert sm.fire(event, 1.0, 2.0, "x") is EXPECTED[(phase, event)]
    else:
        with pytest.raises(RuntimeError, match="not allowed"):
            next_phase(phase, event)
        with pytest.raises(RuntimeError, match="not allowed"):
            sm.fire(event, 1.0, 2.0)
        assert sm.phase is phase


def test_terminal_phases_accept_no_event_and_self_transitions_are_not_logged():
    """GIVEN DONE or FAILED THEN no event leaves them; GIVEN HOLD WHEN a second fault comes THEN the
    phase, its entry time and the history are unchanged (a fault while holding keeps holding)."""
    assert ALLOWED[P.DONE] == set() and ALLOWED[P.FAILED] == set()
    sm = PhaseMachine(0.0)
    sm.fire(E.FAULT, 1.0, 1.0, "first")
    sm.fire(E.FAULT, 5.0, 5.0, "second")
    assert sm.phase is P.HOLD and sm.entered_wall_s == 1.0
    assert [h.reason for h in sm.history] == ["start", "first"]


def test_segment_kinds_map_to_segment_events():
    assert segment_event("takeoff") is E.SEGMENT_TAKEOFF
    assert segment_event("land") is E.SEGMENT_LAND
    assert segment_event("lemniscate") is E.SEGMENT_TRACK


DEFAULTS = {
    "setpoint_rate_hz": 50.0, "stream_before_offboard_s": 1.0, "connect_timeout_s": 15.0,
    "ready_timeout_s": 60.0, "offboard_timeout_s": 5.0, "arm_timeout_s": 5.0, "land_timeout_s": 60.0,
    "link_lost_s": 3.0, "settle_band_m": 0.1, "status_period_s": 0.25, "prepare_timeout_s": 5.0,
    "poll_period_s": 0.01, "retry_period_s": 1.0, "hold_confirm_s": 1.0, "hold_fresh_s": 1.0,
    "hold_retry_window_s": 10.0, "hold_timeout_s": 15.0, "disarm_after_landed_s": 5.0,
    "touchdown_thrust": 0.05,
}


@pytest.mark.parametrize("name,value", sorted(DEFAULTS.items()))
def test_runtime_timeout_has_its_exact_default(name, value):
    """GIVEN the default RuntimeConfig THEN each timing field has exactly its documented value."""
    assert getattr(RuntimeConfig(), name) == value


def test_every_float_field_of_runtime_config_is_pinned_by_a_default_test():
    """GIVEN RuntimeConfig's fields THEN each numeric one is in DEFAULTS (a new timeout needs a test)."""
    numeric = {k for k, v in RuntimeConfig().as_dict().items() if isinstance(v, float)}
    assert numeric == set(DEFAULTS)


@pytest.mark.parametrize("name", [k for k in DEFAULTS if k not in ("setpoint_rate_hz", "stream_before_offboard_s",
                                                                    "touchdown_thrust")])
@pytest.mark.parametrize("bad", [0.0, -1.0, float("nan"), float("inf")])
def test_non_positive_or_non_finite_timeouts_are_refused(name, bad):
    with pytest.raises(ValueError, match=name):
        RuntimeConfig(**{name: bad})


@pytest.mark.parametrize("bad", [-0.01, 0.081, float("nan")])
def test_touchdown_thrust_outside_0_to_0_08_is_refused(bad):
    """GIVEN a touchdown thrust below zero or above 0.08 (PX4's MPC_MANTHR_MIN: the land
    detector would no longer see low thrust) THEN RuntimeConfig refuses it."""
    with pytest.raises(ValueError, match="touchdown_thrust"):
        RuntimeConfig(touchdown_thrust=bad)
