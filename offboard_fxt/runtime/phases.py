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


_FLYING = {Phase.TAKEOFF, Phase.TRACKING, Phase.LANDING}
_ANY_FAULT = {Phase.HOLD, Phase.FAILED}

ALLOWED: dict[Phase, set[Phase]] = {
    Phase.CONNECTING: {Phase.WAIT_READY} | _ANY_FAULT,
    Phase.WAIT_READY: {Phase.STREAMING} | _ANY_FAULT,
    Phase.STREAMING: {Phase.OFFBOARD} | _ANY_FAULT,
    Phase.OFFBOARD: {Phase.ARMING} | _ANY_FAULT,
    Phase.ARMING: {Phase.TAKEOFF, Phase.TRACKING, Phase.AUTOLAND} | _ANY_FAULT,
    Phase.TAKEOFF: {Phase.TRACKING, Phase.LANDING, Phase.AUTOLAND} | _ANY_FAULT,
    Phase.TRACKING: {Phase.TAKEOFF, Phase.LANDING, Phase.AUTOLAND} | _ANY_FAULT,
    Phase.LANDING: {Phase.TRACKING, Phase.TAKEOFF, Phase.AUTOLAND} | _ANY_FAULT,
    Phase.AUTOLAND: {Phase.DONE} | _ANY_FAULT,
    Phase.HOLD: {Phase.AUTOLAND, Phase.FAILED, Phase.DONE},
    Phase.DONE: set(),
    Phase.FAILED: set(),
}
"""Allowed transitions; anything else is a programming error."""


def phase_for_segment(kind: str) -> Phase:
    """Flying phase of a mission segment kind (``takeoff``, ``land``, anything else)."""
    if kind == "takeoff":
        return Phase.TAKEOFF
    if kind == "land":
        return Phase.LANDING
    return Phase.TRACKING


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

    def elapsed_s(self, t_vehicle_s: float, t_wall_s: float) -> float:
        """Time in the current phase: the larger of vehicle and wall time [s]."""
        wall = t_wall_s - self.entered_wall_s
        veh = t_vehicle_s - self.entered_vehicle_s
        return max(wall, veh) if math.isfinite(veh) else wall
