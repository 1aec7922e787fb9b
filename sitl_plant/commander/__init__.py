"""Flight modes, arming and offboard rules of the plant, as PX4 v1.16 (and ArduCopter) behave.

The commander sits between the MAVLink server and :class:`~sitl_plant.vehicle.SimVehicle`: the
server hands it decoded commands and setpoints, it answers with MAV_RESULT codes and flies the
vehicle in plant time. No sockets, no clocks: every time here is plant time.

PX4 rules implemented (mavlink.md section 8.1, measured on PX4 v1.16):

* arming is refused (TEMPORARILY_REJECTED) until the estimator is ready (``ready_after_s``);
* disarmed, OFFBOARD is accepted even without setpoints; arming in OFFBOARD needs a setpoint
  newer than ``COM_OF_LOSS_T``; armed in another mode, OFFBOARD without a fresh setpoint is
  TEMPORARILY_REJECTED and not remembered;
* SET_ATTITUDE_TARGET with thrust and SET_POSITION_TARGET_LOCAL_NED are proof of life; an
  attitude setpoint with THROTTLE_IGNORE and no thrust_body is not;
* in OFFBOARD, no setpoint for ``COM_OF_LOSS_T`` -> failsafe ``COM_OBL_RC_ACT`` (0: Position,
  which holds position);
* auto-disarm ``COM_DISARM_LAND`` after landing and ``COM_DISARM_PRFLT`` without takeoff;
* Position, Hold, Land and Takeoff fly with the built-in position controller.

The PX4 behaviour is :mod:`sitl_plant.commander.px4` (:class:`Commander`), ArduCopter's
:mod:`sitl_plant.commander.ardupilot` (:class:`ArduCommander`, which derives from it and
overrides what ArduCopter does differently); :mod:`sitl_plant.commander.base` holds what both
share.
"""

from sitl_plant.commander.ardupilot import APM_MODES, ArduCommander
from sitl_plant.commander.base import (
    ACCEPTED,
    DENIED,
    FAILED,
    FORCE_MAGIC,
    IN_AIR,
    LANDING_STATE,
    ON_GROUND,
    TAKEOFF_STATE,
    TEMPORARILY_REJECTED,
    UNDEFINED,
    UNSUPPORTED,
    OffboardSetpoint,
)
from sitl_plant.commander.px4 import PX4_MODES, Commander, px4_custom_mode

__all__ = [
    "ACCEPTED", "APM_MODES", "DENIED", "FAILED", "FORCE_MAGIC", "IN_AIR", "LANDING_STATE",
    "ON_GROUND", "PX4_MODES", "TAKEOFF_STATE", "TEMPORARILY_REJECTED", "UNDEFINED", "UNSUPPORTED",
    "ArduCommander", "Commander", "OffboardSetpoint", "px4_custom_mode",
]
