"""MAVSDK 4.x backend (PX4 only): Action for arm/disarm/land, MavlinkDirect for the rest.

* Discovery is MAVSDK's (``first_autopilot``: a HEARTBEAT from component 1).
* Telemetry arrives through MavlinkDirect subscriptions to the raw messages the runtime reads
  (HEARTBEAT, ATTITUDE_QUATERNION, LOCAL_POSITION_NED, SYS_STATUS, ESTIMATOR_STATUS,
  EXTENDED_SYS_STATE, STATUSTEXT, ATTITUDE), decoded by the same :class:`Telemetry` as the
  pymavlink backend. MAVSDK's Telemetry plugin is not used for the state because its
  ``position_velocity_ned`` carries no vehicle timestamp, which the controller's ``dt`` needs.
* SET_ATTITUDE_TARGET (quaternion + thrust, type_mask 7) goes out through
  ``MavlinkDirect.send_message``: MAVSDK's Offboard plugin only takes Euler angles and re-sends
  the last setpoint by itself at 20 Hz, which would outlive a stalled controller.
* DO_SET_MODE is sent with ``MavlinkDirect.send_command_async`` (MAVSDK retries and waits for
  the ACK); arm, disarm and land use the Action plugin's asynchronous calls.

What MAVSDK cannot do here: MAVLink 2 signing (no support in MAVSDK), ArduPilot's GUIDED_NOGPS
(MAVSDK decodes it as an unknown mode) and the GUID_OPTIONS parameter check; use the pymavlink
backend for those. All MAVSDK callbacks run on MAVSDK's threads and only enqueue; the runtime
thread drains the queue in :meth:`poll`, so nothing in MAVSDK sends setpoints on its own.
"""

from __future__ import annotations

import json
import logging
import math
import queue
import time

from pymavlink.dialects.v20 import ardupilotmega as mavlink

from offboard_fxt.errors import FlightError, UserError
from offboard_fxt.link.base import RESULT_TIMEOUT, CommandHandle, LinkStats
from offboard_fxt.link.dialects import PX4, ModeRequest
from offboard_fxt.link.setpoint import AttitudeSetpoint, check_setpoint
from offboard_fxt.link.telemetry import Telemetry
from offboard_fxt.link.urls import LinkUrl, parse_url
from offboard_fxt.ports import check_udp_free

_log = logging.getLogger(__name__)
_mavsdk_log = logging.getLogger(__name__ + ".mavsdk")
_MAVSDK_LEVELS = {"DEBUG": logging.DEBUG, "INFO": logging.INFO, "WARN": logging.WARNING,
                  "WARNING": logging.WARNING, "ERR": logging.ERROR, "ERROR": logging.ERROR}

_SUBSCRIBED = (
    "HEARTBEAT", "ATTITUDE_QUATERNION", "LOCAL_POSITION_NED", "SYS_STATUS", "ESTIMATOR_STATUS",
    "EXTENDED_SYS_STATE", "STATUSTEXT", "ATTITUDE", "HOME_POSITION",
)


class _Msg:
    """A MavlinkDirect message with pymavlink's attribute access (what :class:`Telemetry` reads)."""

    __slots__ = ("_type", "_sys", "_comp", "__dict__")

    def __init__(self, m) -> None:
        self._type = m.message_name
        self._sys = m.system_id
        self._comp = m.component_id
        self.__dict__.update(json.loads(m.fields_json or "{}"))

    def get_type(self) -> str:
        return self._type

    def get_srcSystem(self) -> int:  # noqa: N802 - pymavlink's name
        return self._sys

    def get_srcComponent(self) -> int:  # noqa: N802 - pymavlink's name
        return self._comp


def _quiet_log(level, message, file=None, line=0) -> bool:
    """Route MAVSDK's own log lines (from its threads) to the ``offboard_fxt.link.mavsdk_link.mavsdk``
    logger at their level; returns True so MAVSDK does not also print them."""
    name = getattr(level, "name", str(level)).upper()
    _mavsdk_log.log(_MAVSDK_LEVELS.get(name, logging.WARNING), "%s", message)
    return True


class MavsdkLink:
    """Connection to a PX4 autopilot through MAVSDK 4.x.

    Parameters
    ----------
    url : str or LinkUrl
        Connection URL (either style; rendered in MAVSDK's).
    """

    def __init__(self, url: str | LinkUrl) -> None:
        self.url = url if isinstance(url, LinkUrl) else parse_url(url)
        self.stats = LinkStats()
        self.dialect = PX4
        self.telemetry: Telemetry | None = None
        self.target_system = 0
        self.target_component = 1
        self._q: queue.SimpleQueue = queue.SimpleQueue()
        self._handles: list[tuple[CommandHandle, object]] = []
        self._t0 = time.monotonic()
        try:
            from mavsdk import ComponentType, Configuration, Mavsdk
            from mavsdk.connection_result import ConnectionResult
            from mavsdk.logging import log_subscribe
        except ImportError as exc:  # pragma: no cover - mavsdk is a dependency
            raise UserError(f"--backend mavsdk needs the mavsdk package: {exc}") from exc
        if self.url.kind == "udpin":
            # MAVSDK binds with SO_REUSEADDR and would share a port another program listens on:
            # refuse one that is held (an exclusive probe, released just before MAVSDK binds)
            check_udp_free(self.url.host, self.url.port, self.url.text or self.url.mavsdk())
        log_subscribe(_quiet_log)
        self._mav = Mavsdk(Configuration.create_with_component_type(ComponentType.COMPANION_COMPUTER))
        result = self._mav.add_any_connection(self.url.mavsdk())
        if result != ConnectionResult.SUCCESS:
            self._mav.destroy()
            raise UserError(f"MAVSDK cannot open {self.url.mavsdk()}: {getattr(result, 'name', result)}")
        self._system = None

    def connect(self, timeout_s: float = 15.0) -> None:
        """Wait for MAVSDK to discover an autopilot; PX4 only.

        Raises
        ------
        FlightError
            No autopilot within ``timeout_s``, or an autopilot that is not PX4.
        """
        from mavsdk.plugins.action import Action
        from mavsdk.plugins.mavlink_direct import MavlinkDirect

        system = self._mav.first_autopilot(float(timeout_s))
        if system is None:
            raise FlightError(f"MAVSDK found no autopilot on {self.url.mavsdk()} within {timeout_s:.0f} s")
        ap = getattr(system.autopilot_type(), "name", str(system.autopilot_type()))
        if ap != "PX4":
            raise FlightError(f"--backend mavsdk supports PX4 only (found {ap}); use --backend pymavlink")
        self._system = system
        _log.info("%s: MAVSDK found a PX4 autopilot", self.url.mavsdk())
        self._act = Action(system)
        self._direct = MavlinkDirect(system)
        self.telemetry = Telemetry(PX4)
        for name in _SUBSCRIBED:
            self._direct.subscribe_message(name, self._on_message)
        deadline = time.monotonic() + timeout_s
        while self.target_system == 0 and time.monotonic() < deadline:
            self.poll(0.02)
        if self.target_system == 0:
            raise FlightError("MAVSDK reported an autopilot but no HEARTBEAT reached the subscription")

    # ------------------------------------------------------------------ receiving
    def _on_message(self, m, _ud=None) -> None:
        self._q.put((time.monotonic(), m))

    def poll(self, timeout_s: float) -> int:
        """Drain what MAVSDK delivered, waiting at most ``timeout_s`` for the first item."""
        n = 0
        try:
            item = self._q.get(timeout=max(timeout_s, 0.0)) if timeout_s > 0 else self._q.get_nowait()
        except queue.Empty:
            item = None
        while item is not None:
            wall, m = item
            if isinstance(m, tuple):  # a command result from a MAVSDK thread
                h, result = m
                h.on_ack(result, wall)
                if not h.done:  # the dialect expects more ACKs; MAVSDK reports only the final
                    h.done, h.result = True, result
            else:
                msg = _Msg(m)
                if self.target_system == 0 and msg.get_type() == "HEARTBEAT" and msg.get_srcComponent() == 1:
                    self.target_system = msg.get_srcSystem()
                if msg.get_srcSystem() != self.target_system:
                    self.stats.foreign_messages += 1
                elif not (msg.get_type() == "HEARTBEAT" and msg.get_srcComponent() != 1):
                    self.telemetry.handle(msg, wall)
                    n += 1
            try:
                item = self._q.get_nowait()
            except queue.Empty:
                item = None
        return n

    # ------------------------------------------------------------------ sending
    def send_setpoint(self, sp: AttitudeSetpoint) -> None:
        """SET_ATTITUDE_TARGET through MavlinkDirect after the final finiteness/range check."""
        from mavsdk.plugins.mavlink_direct import MavlinkMessage

        try:
            check_setpoint(sp)
        except Exception:
            self.stats.setpoints_refused += 1
            raise
        fields = {
            "time_boot_ms": int((time.monotonic() - self._t0) * 1000) & 0xFFFFFFFF,
            "target_system": self.target_system,
            "target_component": self.target_component,
            "type_mask": int(sp.type_mask),
            "q": [float(x) for x in sp.q_wxyz_ned_frd],
            "body_roll_rate": float(sp.body_rate_frd_rad_s[0]),
            "body_pitch_rate": float(sp.body_rate_frd_rad_s[1]),
            "body_yaw_rate": float(sp.body_rate_frd_rad_s[2]),
            "thrust": float(sp.thrust_norm),
        }
        self._direct.send_message(MavlinkMessage("SET_ATTITUDE_TARGET", 0, 0, self.target_system,
                                                 self.target_component, json.dumps(fields)))
        self.stats.setpoints_sent += 1

    def _action_cb(self, h: CommandHandle):
        def cb(result, _ud=None):
            name = getattr(result, "name", str(result))
            code = (mavlink.MAV_RESULT_ACCEPTED if name == "SUCCESS"
                    else RESULT_TIMEOUT if name == "TIMEOUT" else mavlink.MAV_RESULT_DENIED)
            self._q.put((time.monotonic(), (h, code)))
        return cb

    def set_mode(self, mode: ModeRequest) -> CommandHandle:
        """DO_SET_MODE through MavlinkDirect.send_command_async (MAVSDK retries and waits)."""
        from mavsdk.plugins.mavlink_direct import MavlinkMessage

        h = CommandHandle(name=f"SET_MODE {mode.name}", command=mavlink.MAV_CMD_DO_SET_MODE, params=(),
                          expect_acks=1, max_tries=1, retry_s=math.inf)
        h.tries, h.sent_wall_s = 1, time.monotonic()
        fields = {"target_system": self.target_system, "target_component": self.target_component,
                  "command": mavlink.MAV_CMD_DO_SET_MODE, "confirmation": 0,
                  "param1": float(mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED),
                  "param2": float(mode.param2),
                  "param3": float(mode.param3), "param4": 0.0, "param5": 0.0, "param6": 0.0,
                  "param7": 0.0}

        def cb(result, ack, _ud=None):
            code = RESULT_TIMEOUT
            if getattr(result, "name", "") == "SUCCESS":
                try:
                    code = int(json.loads(ack.fields_json).get("result", RESULT_TIMEOUT))
                except (ValueError, TypeError):
                    code = RESULT_TIMEOUT
            self._q.put((time.monotonic(), (h, code)))

        self._direct.send_command_async(
            MavlinkMessage("COMMAND_LONG", 0, 0, self.target_system, self.target_component, json.dumps(fields)), cb
        )
        self.stats.commands_sent += 1
        return h

    def _call(self, name: str, command: int, call) -> CommandHandle:
        h = CommandHandle(name=name, command=command, params=(), max_tries=1, retry_s=math.inf)
        h.tries, h.sent_wall_s = 1, time.monotonic()
        call(self._action_cb(h))
        self.stats.commands_sent += 1
        return h

    def arm(self, arm: bool, force: bool = False) -> CommandHandle:
        """Action.arm_async / disarm_async (force uses arm_force_async; MAVSDK has no force disarm)."""
        if arm:
            return self._call("ARM", mavlink.MAV_CMD_COMPONENT_ARM_DISARM,
                              self._act.arm_force_async if force else self._act.arm_async)
        return self._call("DISARM", mavlink.MAV_CMD_COMPONENT_ARM_DISARM, self._act.disarm_async)

    def land(self) -> CommandHandle:
        """Action.land_async (NAV_LAND)."""
        return self._call("LAND", mavlink.MAV_CMD_NAV_LAND, self._act.land_async)

    def prepare(self, timeout_s: float = 5.0) -> None:
        """Nothing to prepare for PX4."""

    def close(self) -> None:
        """Destroy the MAVSDK instance (stops anything it would send)."""
        mav, self._mav = getattr(self, "_mav", None), None
        if mav is not None:
            try:
                mav.destroy()
            except Exception:  # noqa: BLE001 - destroying twice or after a failed start
                pass
