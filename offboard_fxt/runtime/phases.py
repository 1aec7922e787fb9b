"""The flight-phase state machine: explicit phases, allowed transitions, a logged history.

Sequence (issue: flight sequence): CONNECTING -> WAIT_READY -> STREAMING (>= 1 s of setpoints)
-> OFFBOARD (request, confirmed by the final ACK and the heartbeat) -> ARMING -> TAKEOFF ->
TRACKING -> LANDING (our controller flies the mission's land segment) -> AUTOLAND (the
autopilot's landing, stream stopped) -> DONE. Faults go to HOLD (stream stopped, hold
commanded) and from there to AUTOLAND or FAILED.
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass


class Phase(enum.Enum):
    """Flight phases."""

    CONNECTING = "connecting"
    WAIT_READY = "wait_ready"
    STREAMING = "streaming"
    OFFBOARD = "offboard"
    ARMING = "arming"
    TAKEOFF = "takeoff"
    TRACKING = "tracking"
    LANDING = "landing"
    AUTOLAND = "autoland"
    HOLD = "hold"
    DONE = "done"
    FAILED = "failed"


class Event(enum.Enum):
    """What happened, as the flight loop reports it to the phase machine."""

    HEARTBEAT = "heartbeat"  # connected: the vehicle's first heartbeat
    ESTIMATE_VALID = "estimate_valid"  # the vehicle's estimate is valid; streaming starts
    STREAMED = "streamed"  # streamed long enough; offboard requested
    OFFBOARD_CONFIRMED = "offboard_confirmed"  # ACK and heartbeat agree; arming requested
    SEGMENT_TAKEOFF = "segment_takeoff"  # armed, or the mission entered a take-off segment
    SEGMENT_TRACK = "segment_track"  # ... any other flying segment
    SEGMENT_LAND = "segment_land"  # ... the mission's land segment
    LAND = "land"  # the autopilot's landing commanded (mission end, interrupt, fault)
    DISARMED = "disarmed"  # landed and disarmed
    FAULT = "fault"  # the supervisor or the loop found a fault; hold commanded
    FAIL = "fail"  # the flight ends unsuccessfully


_FLYING = {Phase.TAKEOFF, Phase.TRACKING, Phase.LANDING}
_TERMINAL = {Phase.DONE, Phase.FAILED}
_SEGMENT = {Event.SEGMENT_TAKEOFF: Phase.TAKEOFF, Event.SEGMENT_TRACK: Phase.TRACKING,
            Event.SEGMENT_LAND: Phase.LANDING}


def _table() -> dict[tuple[Phase, Event], Phase]:
    t: dict[tuple[Phase, Event], Phase] = {
        (Phase.CONNECTING, Event.HEARTBEAT): Phase.WAIT_READY,
        (Phase.WAIT_READY, Event.ESTIMATE_VALID): Phase.STREAMING,
        (Phase.STREAMING, Event.STREAMED): Phase.OFFBOARD,
        (Phase.OFFBOARD, Event.OFFBOARD_CONFIRMED): Phase.ARMING,
        (Phase.AUTOLAND, Event.DISARMED): Phase.DONE,
        (Phase.HOLD, Event.LAND): Phase.AUTOLAND,
    }
    for src in {Phase.ARMING} | _FLYING:
        for ev, dst in _SEGMENT.items():
            t[(src, ev)] = dst
    for src in _FLYING:
        t[(src, Event.LAND)] = Phase.AUTOLAND
    for src in Phase:
        if src not in _TERMINAL:
            t[(src, Event.FAULT)] = Phase.HOLD  # a second fault while holding stays in HOLD
            t[(src, Event.FAIL)] = Phase.FAILED
    return t


TRANSITIONS: dict[tuple[Phase, Event], Phase] = _table()
"""The phase machine as a pure table: (phase, event) -> next phase; a pair not in it is refused."""

ALLOWED: dict[Phase, set[Phase]] = {
    ph: {dst for (src, _), dst in TRANSITIONS.items() if src is ph and dst is not ph} for ph in Phase
}
"""Allowed phase changes, derived from :data:`TRANSITIONS`; anything else is a programming error."""


def next_phase(phase: Phase, event: Event) -> Phase:
    """The phase after ``event`` in ``phase``.

    Raises
    ------
    RuntimeError
        If ``event`` is not allowed in ``phase``.
    """
    try:
        return TRANSITIONS[(phase, event)]
    except KeyError:
        raise RuntimeError(f"event {event.value} is not allowed in phase {phase.value}") from None


def segment_event(kind: str) -> Event:
    """Event of entering a mission segment of kind ``kind`` (``takeoff``, ``land``, anything else)."""
    if kind == "takeoff":
        return Event.SEGMENT_TAKEOFF
    if kind == "land":
        return Event.SEGMENT_LAND
    return Event.SEGMENT_TRACK


def phase_for_segment(kind: str) -> Phase:
    """Flying phase of a mission segment kind (``takeoff``, ``land``, anything else)."""
    return _SEGMENT[segment_event(kind)]


@dataclass(frozen=True)
class Transition:
    """One logged phase change."""

    phase: str
    t_vehicle_s: float
    t_wall_s: float
    reason: str


class PhaseMachine:
    """Current phase, its entry times and the transition history.

    Parameters
    ----------
    t_wall_s : float
        Wall time at creation [s].
    """

    def __init__(self, t_wall_s: float) -> None:
        self.phase = Phase.CONNECTING
        self.entered_wall_s = t_wall_s
        self.entered_vehicle_s = math.nan
        self.history: list[Transition] = [Transition(Phase.CONNECTING.value, math.nan, t_wall_s, "start")]

    @property
    def flying(self) -> bool:
        """True while our controller flies the vehicle."""
        return self.phase in _FLYING

    @property
    def finished(self) -> bool:
        """True in DONE or FAILED."""
        return self.phase in (Phase.DONE, Phase.FAILED)

    def go(self, phase: Phase, t_vehicle_s: float, t_wall_s: float, reason: str = "") -> None:
        """Enter ``phase``.

        Raises
        ------
        RuntimeError
            If the transition is not in :data:`ALLOWED`.
        """
        if phase == self.phase:
            return
        if phase not in ALLOWED[self.phase]:
            raise RuntimeError(f"phase transition {self.phase.value} -> {phase.value} is not allowed")
        self.phase = phase
        self.entered_wall_s, self.entered_vehicle_s = t_wall_s, t_vehicle_s
        self.history.append(Transition(phase.value, t_vehicle_s, t_wall_s, reason))

    def fire(self, event: Event, t_vehicle_s: float, t_wall_s: float, reason: str = "") -> Phase:
        """Apply ``event`` (:func:`next_phase`) and return the new phase; a self-transition is not
        logged and does not restart the phase's clock.

        Raises
        ------
        RuntimeError
            If ``event`` is not allowed in the current phase.
        """
        self.go(next_phase(self.phase, event), t_vehicle_s, t_wall_s, reason)
        return self.phase

    def elapsed_s(self, t_vehicle_s: float, t_wall_s: float) -> float:
        """Time in the current phase: the larger of vehicle and wall time [s]."""
        wall = t_wall_s - self.entered_wall_s
        veh = t_vehicle_s - self.entered_vehicle_s
        return max(wall, veh) if math.isfinite(veh) else wall
