"""A scripted vehicle behind the link interface, on a fake clock, for exact-timing flight tests.

It stands for a vehicle whose timing must be exact to the millisecond (a real-socket plant on a
shared 2-core machine cannot promise that); the real-socket tests in test_flights.py,
test_failsafes.py and test_interrupts.py keep covering the link itself. The vehicle sits still at
the origin (ENU), and answers like PX4 (mavlink.md 8.1): heartbeat at 1 Hz, SYS_STATUS and
EXTENDED_SYS_STATE at 5 Hz, ATTITUDE_QUATERNION + LOCAL_POSITION_NED at 50 Hz of vehicle time,
two ACKs per mode change. Messages go through the real :class:`Telemetry` decoder.
"""

from __future__ import annotations

import math
from collections.abc import Callable

from pymavlink.dialects.v20 import ardupilotmega as mavlink

from offboard_fxt.link.base import CommandHandle, LinkStats
from offboard_fxt.link.dialects import PX4, SENSOR_PREARM_CHECK
from offboard_fxt.link.telemetry import Telemetry


class FakeClock:
    """A wall clock that moves only when the scripted link waits [s]."""

    def __init__(self, t_s: float = 100.0) -> None:
        self.t_s = t_s

    def __call__(self) -> float:
        return self.t_s


class ScriptedLink:
    """Link interface (offboard_fxt.link.base.Link) over a scripted, motionless PX4-like vehicle.

    Script it with the attributes below and with ``hooks``: callables ``(link, wall_s)`` run
    before each delivery, which may change anything (stop streams, go silent).

    Attributes
    ----------
    speed : float
        Vehicle seconds per wall second.
    ignore_modes : set of str
        Mode names the vehicle ACKs as accepted but never enters (its heartbeat keeps the old mode).
    refuse : dict str -> int
        Command name -> MAV_RESULT to answer instead of ACCEPTED.
    send_states, silent : bool
        Position/attitude stream on; everything off (a dead link).
    position_lag_s : callable (wall_s) -> float, or None
        Extra age of the position estimate [vehicle s] (an estimator falling behind).
    """

    def __init__(self, clock: FakeClock, speed: float = 1.0) -> None:
        self.clock = clock
        self.speed = speed
        self.dialect = PX4
        self.telemetry = Telemetry(PX4)
        self.stats = LinkStats()
        self.target_system = 1
        self.target_component = 1
        self.custom_mode = PX4.hold.custom_mode
        self.armed = False
        self.landed = mavlink.MAV_LANDED_STATE_ON_GROUND
        self.ignore_modes: set[str] = set()
        self.refuse: dict[str, int] = {}
        self.send_states = True
        self.silent = False
        self.position_lag_s: Callable[[float], float] | None = None
        self.hooks: list[Callable[[ScriptedLink, float], None]] = []
        self.commands: list[tuple[float, str]] = []
        self.setpoints: list[tuple[float, object]] = []
        self.delivered: list[tuple[float, str]] = []
        self._pending: list[tuple[float, CommandHandle, Callable[[], None] | None]] = []
        self._wall0 = clock()
        self._next = {"hb": self._wall0, "status": self._wall0, "state": self._wall0}
        self._period = {"hb": 1.0, "status": 0.2, "state": 0.02 / speed}

    # ------------------------------------------------------------------ vehicle
    def vehicle_s(self, wall_s: float) -> float:
        """Vehicle time at wall time ``wall_s`` [s]."""
        return 10.0 + (wall_s - self._wall0) * self.speed

    def _messages(self, kind: str, wall: float) -> list:
        t_ms = int(round(self.vehicle_s(wall) * 1e3))
        if kind == "hb":
            base = mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED | (
                mavlink.MAV_MODE_FLAG_SAFETY_ARMED if self.armed else 0)
            return [mavlink.MAVLink_heartbeat_message(mavlink.MAV_TYPE_QUADROTOR, mavlink.MAV_AUTOPILOT_PX4,
                                                      base, self.custom_mode, mavlink.MAV_STATE_ACTIVE, 3)]
        if kind == "status":
            return [mavlink.MAVLink_sys_status_message(SENSOR_PREARM_CHECK, SENSOR_PREARM_CHECK,
                                                       SENSOR_PREARM_CHECK, 0, 12000, -1, -1, 0, 0, 0, 0, 0, 0),
                    mavlink.MAVLink_extended_sys_state_message(0, self.landed)]
        if not self.send_states:
            return []
        att = mavlink.MAVLink_attitude_quaternion_message(t_ms, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0,
                                                          [0.0, 0.0, 0.0, 0.0])
        lag_ms = int(round(self.position_lag_s(wall) * 1e3)) if self.position_lag_s else 0
        pos = mavlink.MAVLink_local_position_ned_message(t_ms - lag_ms, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
        return [att, pos]

    def _deliver_due(self) -> int:
        wall = self.clock()
        for hook in list(self.hooks):
            hook(self, wall)
        n = 0
        for due_wall, h, effect in list(self._pending):
            if due_wall <= wall:
                self._pending.remove((due_wall, h, effect))
                result = self.refuse.get(h.name, mavlink.MAV_RESULT_ACCEPTED)
                for _ in range(h.expect_acks):
                    h.on_ack(result, wall)
                if result == mavlink.MAV_RESULT_ACCEPTED and effect is not None:
                    effect()
        for kind, due in self._next.items():
            if due <= wall + 1e-12:
                self._next[kind] = due + self._period[kind]
                if self.silent:
                    continue
                for m in self._messages(kind, wall):
                    self.telemetry.handle(m, wall)
                    self.delivered.append((wall, m.get_type()))
                    n += 1
        return n

    # ------------------------------------------------------------------ link interface
    def connect(self, timeout_s: float) -> None:
        self._deliver_due()

    def prepare(self, timeout_s: float) -> None:
        pass

    def poll(self, timeout_s: float) -> int:
        """Wait until the next message is due or ``timeout_s`` passed (fake time), deliver."""
        now = self.clock()
        nxt = min([*self._next.values(), *(d for d, _, _ in self._pending)])
        self.clock.t_s = max(now + 1e-6, min(now + timeout_s, nxt))
        return self._deliver_due()

    def send_setpoint(self, sp) -> None:
        self.setpoints.append((self.clock(), sp))
        self.stats.setpoints_sent += 1

    def _command(self, name: str, expect_acks: int, effect) -> CommandHandle:
        h = CommandHandle(name, 0, (), expect_acks=expect_acks)
        self.commands.append((self.clock(), name))
        self._pending.append((self.clock() + 0.02, h, effect))
        return h

    def set_mode(self, mode) -> CommandHandle:
        def enter():
            if mode.name not in self.ignore_modes:
                self.custom_mode = mode.custom_mode
        return self._command(f"SET_MODE {mode.name}", self.dialect.set_mode_acks, enter)

    def arm(self, arm: bool, force: bool = False) -> CommandHandle:
        def effect():
            self.armed = arm
            self.landed = mavlink.MAV_LANDED_STATE_IN_AIR if arm else mavlink.MAV_LANDED_STATE_ON_GROUND
        return self._command("ARM" if arm else "DISARM", 1, effect)

    def land(self) -> CommandHandle:
        def effect():
            self.custom_mode = self.dialect.land.custom_mode
            self.landed = mavlink.MAV_LANDED_STATE_ON_GROUND
        return self._command("LAND", 1, effect)

    def close(self) -> None:
        pass


def first(events: list[tuple[float, str]], name: str, after_s: float = -math.inf) -> float:
    """Wall time of the first ``name`` in ``events`` after ``after_s`` (NaN if none)."""
    return next((t for t, n in events if n == name and t > after_s), math.nan)
