"""Autopilot dialects: how PX4 and ArduPilot Copter encode modes and what "offboard" means.

Chosen from the ``autopilot`` field of the first autopilot HEARTBEAT (mavlink.md sections 1.3
and 3). A dialect is pure data plus decoding functions; the backends send the commands.
"""

from __future__ import annotations

from dataclasses import dataclass

from pymavlink.dialects.v20 import ardupilotmega as mavlink

# SYS_STATUS sensor bit meaning "ready to arm" (mavlink.md 1.4)
SENSOR_PREARM_CHECK = mavlink.MAV_SYS_STATUS_PREARM_CHECK
# ESTIMATOR_STATUS flags PX4 sets once the estimate is valid (mavlink.md 8.1)
PX4_ESTIMATOR_READY = (mavlink.ESTIMATOR_POS_HORIZ_REL | mavlink.ESTIMATOR_POS_HORIZ_ABS
                       | mavlink.ESTIMATOR_POS_VERT_ABS)
# EKF_STATUS_REPORT flags (ArduPilot): relative horizontal position and absolute vertical
ARDUPILOT_EKF_READY = mavlink.EKF_POS_HORIZ_REL | mavlink.EKF_POS_VERT_ABS

GUID_OPTIONS_THRUST_IS_THRUST = 8
"""ArduPilot ``GUID_OPTIONS`` bit 3: SET_ATTITUDE_TARGET thrust means thrust, not climb rate."""


def px4_custom_mode(main: int, sub: int = 0) -> int:
    """PX4 ``custom_mode`` word: ``(sub << 24) | (main << 16)`` (px4_custom_mode.h)."""
    return (sub << 24) | (main << 16)


@dataclass(frozen=True)
class ModeRequest:
    """Parameters of ``MAV_CMD_DO_SET_MODE`` for one mode, and its HEARTBEAT signature.

    Attributes
    ----------
    name : str
        Human name (``OFFBOARD``, ``HOLD``, ``LAND``, ``GUIDED_NOGPS``, ``BRAKE``).
    param2, param3 : float
        PX4 main and sub mode, or ArduPilot mode number and 0.
    custom_mode : int
        The HEARTBEAT ``custom_mode`` that confirms the mode.
    """

    name: str
    param2: float
    param3: float
    custom_mode: int


@dataclass(frozen=True)
class Dialect:
    """What differs between PX4 and ArduPilot for an offboard attitude controller.

    Attributes
    ----------
    name : str
        ``px4`` or ``ardupilot``.
    autopilot : int
        HEARTBEAT ``autopilot`` value.
    offboard, hold, land : ModeRequest
        The attitude-offboard mode (PX4 OFFBOARD, ArduPilot GUIDED_NOGPS), the safe hold mode
        (PX4 AUTO.LOITER "Hold", ArduPilot BRAKE) and the landing mode.
    set_mode_acks : int
        COMMAND_ACKs one DO_SET_MODE produces (PX4 v1.16 sends two, mavlink.md 8.1: the first
        from the receiver, the second the commander's real result).
    """

    name: str
    autopilot: int
    offboard: ModeRequest
    hold: ModeRequest
    land: ModeRequest
    set_mode_acks: int

    def mode_name(self, custom_mode: int) -> str:
        """Readable name of a HEARTBEAT ``custom_mode``."""
        for m in (self.offboard, self.hold, self.land):
            if m.custom_mode == custom_mode:
                return m.name
        names = _PX4_NAMES if self.name == "px4" else _APM_NAMES
        return names.get(custom_mode, f"MODE_{custom_mode}")


PX4 = Dialect(
    name="px4",
    autopilot=mavlink.MAV_AUTOPILOT_PX4,
    offboard=ModeRequest("OFFBOARD", 6, 0, px4_custom_mode(6)),
    hold=ModeRequest("HOLD", 4, 3, px4_custom_mode(4, 3)),
    land=ModeRequest("LAND", 4, 6, px4_custom_mode(4, 6)),
    set_mode_acks=2,
)

ARDUPILOT = Dialect(
    name="ardupilot",
    autopilot=mavlink.MAV_AUTOPILOT_ARDUPILOTMEGA,
    offboard=ModeRequest("GUIDED_NOGPS", mavlink.COPTER_MODE_GUIDED_NOGPS, 0,
                         mavlink.COPTER_MODE_GUIDED_NOGPS),
    hold=ModeRequest("BRAKE", mavlink.COPTER_MODE_BRAKE, 0, mavlink.COPTER_MODE_BRAKE),
    land=ModeRequest("LAND", mavlink.COPTER_MODE_LAND, 0, mavlink.COPTER_MODE_LAND),
    set_mode_acks=1,
)

_PX4_NAMES = {
    px4_custom_mode(1): "MANUAL",
    px4_custom_mode(2): "ALTCTL",
    px4_custom_mode(3): "POSCTL",
    px4_custom_mode(4, 1): "READY",
    px4_custom_mode(4, 2): "TAKEOFF",
    px4_custom_mode(4, 4): "MISSION",
    px4_custom_mode(4, 5): "RTL",
    px4_custom_mode(5): "ACRO",
    px4_custom_mode(7): "STABILIZED",
}
_APM_NAMES = {v: e.name.removeprefix("COPTER_MODE_") for v, e in mavlink.enums["COPTER_MODE"].items()
              if not e.name.endswith("ENUM_END")}


def dialect_for(autopilot: int) -> Dialect | None:
    """Dialect of a HEARTBEAT ``autopilot`` value, or None if neither PX4 nor ArduPilot."""
    if autopilot == mavlink.MAV_AUTOPILOT_PX4:
        return PX4
    if autopilot == mavlink.MAV_AUTOPILOT_ARDUPILOTMEGA:
        return ARDUPILOT
    return None
