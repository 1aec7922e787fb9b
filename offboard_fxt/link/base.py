"""What every link backend offers the runtime, and the non-blocking command handle.

The runtime owns a single loop: it polls the link, feeds telemetry to the controller, streams
setpoints and steps the flight state machine. Nothing here blocks for longer than the poll
timeout, so a command waiting for its ACK never stops the setpoint stream.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass, field
from typing import Protocol

import numpy as np
from pymavlink.dialects.v20 import ardupilotmega as mavlink

from offboard_fxt.link.dialects import Dialect, ModeRequest
from offboard_fxt.link.setpoint import AttitudeSetpoint
from offboard_fxt.link.telemetry import Telemetry

RESULT_TIMEOUT = -1
"""``CommandHandle.result`` of a command that got no final ACK after its last try."""


def _result_names() -> dict[int, str]:
    names = {v: e.name.removeprefix("MAV_RESULT_") for v, e in mavlink.enums["MAV_RESULT"].items()
             if not e.name.endswith("ENUM_END")}
    names.setdefault(6, "CANCELLED")  # MAV_RESULT_CANCELLED: newer than some pymavlink releases
    names[RESULT_TIMEOUT] = "TIMEOUT"
    return names


RESULT_NAMES: dict[int, str] = _result_names()
"""Readable name of each MAV_RESULT (pymavlink's enum without the prefix) and of a timeout."""

_log = logging.getLogger(__name__)

ARM_FORCE_MAGIC = 21196.0
"""param2 of COMPONENT_ARM_DISARM that forces (skip checks / in-air disarm), mavlink.md 2.2."""


@dataclass
class CommandHandle:
    """A COMMAND_LONG in flight; the link updates it as ACKs arrive.

    Attributes
    ----------
    name : str
        Readable name for messages (``ARM``, ``SET_MODE OFFBOARD``...).
    command : int
        MAV_CMD id.
    done : bool
        True when a final result is known (or it timed out).
    result : int
        MAV_RESULT of the final ACK, -1 for timeout, None while pending.
    acks : list of int
        Every result received, in order.
    """

    name: str
    command: int
    params: tuple[float, ...]
    expect_acks: int = 1
    tries: int = 0
    max_tries: int = 4
    retry_s: float = 0.5
    sent_wall_s: float = math.nan
    first_ack_wall_s: float = math.nan
    done: bool = False
    result: int | None = None
    acks: list[int] = field(default_factory=list)

    @property
    def accepted(self) -> bool:
        """True when the final result is ACCEPTED."""
        return self.done and self.result == mavlink.MAV_RESULT_ACCEPTED

    def describe(self) -> str:
        """One-line outcome (``ARM: TEMPORARILY_REJECTED``)."""
        r = "pending" if self.result is None else RESULT_NAMES.get(self.result, str(self.result))
        return f"{self.name}: {r}"

    def on_ack(self, result: int, wall_s: float) -> None:
        """Account for one COMMAND_ACK of this command."""
        if self.done:
            return
        if result == mavlink.MAV_RESULT_IN_PROGRESS:
            return
        self.acks.append(result)
        if math.isnan(self.first_ack_wall_s):
            self.first_ack_wall_s = wall_s
        # a refusal is final at once; an ACCEPTED waits for the dialect's last ACK
        if result != mavlink.MAV_RESULT_ACCEPTED or len(self.acks) >= self.expect_acks:
            self.done, self.result = True, result
            _log.info("%s after %d tries", self.describe(), self.tries)
        else:
            _log.debug("%s: ACK %d/%d", self.name, len(self.acks), self.expect_acks)

    def on_time(self, wall_s: float) -> bool:
        """Advance timers; return True when the command must be (re)sent now."""
        if self.done:
            return False
        if self.acks:
            # PX4's second ACK did not come: the first (ACCEPTED) stands; the heartbeat confirms
            if wall_s - self.first_ack_wall_s > self.retry_s:
                self.done, self.result = True, self.acks[-1]
                _log.info("%s (%d of %d ACKs; the first stands)", self.describe(), len(self.acks),
                          self.expect_acks)
            return False
        if self.tries == 0 or wall_s - self.sent_wall_s >= self.retry_s:
            if self.tries >= self.max_tries:
                self.done, self.result = True, RESULT_TIMEOUT
                _log.info("%s: no ACK after %d tries %.1f s apart", self.name, self.tries,
                          self.retry_s)
                return False
            if self.tries:
                _log.debug("%s: no ACK yet, try %d of %d", self.name, self.tries + 1, self.max_tries)
            self.tries += 1
            self.sent_wall_s = wall_s
            return True
        return False


@dataclass
class LinkStats:
    """Counters a backend keeps for the flight summary."""

    setpoints_sent: int = 0
    setpoints_refused: int = 0
    commands_sent: int = 0
    foreign_messages: int = 0
    bad_signature: int = 0
    rtt_s: list[float] = field(default_factory=list)

    def rtt_p50_s(self) -> float:
        """Median round-trip time [s] (NaN when never measured)."""
        return float(np.median(self.rtt_s)) if self.rtt_s else math.nan


class Link(Protocol):
    """A connection to one autopilot (pymavlink or MAVSDK backend)."""

    telemetry: Telemetry
    dialect: Dialect
    stats: LinkStats

    def connect(self, timeout_s: float) -> None:
        """Wait for the first autopilot HEARTBEAT and lock on its system/component."""
        ...

    def poll(self, timeout_s: float) -> int:
        """Receive and decode what has arrived (waits at most ``timeout_s``); return the count."""
        ...

    def send_setpoint(self, sp: AttitudeSetpoint) -> None:
        """Send one SET_ATTITUDE_TARGET (already checked)."""
        ...

    def set_mode(self, mode: ModeRequest) -> CommandHandle:
        """Request a mode (non-blocking)."""
        ...

    def arm(self, arm: bool, force: bool = False) -> CommandHandle:
        """Arm or disarm (non-blocking)."""
        ...

    def land(self) -> CommandHandle:
        """Command a landing at the current position (non-blocking)."""
        ...

    def prepare(self, timeout_s: float) -> None:
        """Dialect set-up before flight (stream requests; ArduPilot GUID_OPTIONS bit 3)."""
        ...

    def close(self) -> None:
        """Release the connection."""
        ...
