"""What the PX4 and ArduCopter commanders share: MAV_RESULT codes, landed states, the offboard
setpoint record (values from pymavlink's enums)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from pymavlink.dialects.v20 import ardupilotmega as M

# MAV_RESULT
ACCEPTED = M.MAV_RESULT_ACCEPTED
TEMPORARILY_REJECTED = M.MAV_RESULT_TEMPORARILY_REJECTED
DENIED = M.MAV_RESULT_DENIED
UNSUPPORTED = M.MAV_RESULT_UNSUPPORTED
FAILED = M.MAV_RESULT_FAILED
# COMPONENT_ARM_DISARM param2 that forces arming/disarming (PX4 and ArduPilot)
FORCE_MAGIC = 21196

# SET_ATTITUDE_TARGET type_mask bit 5: thrust_body is set (common.xml's
# ATTITUDE_TARGET_TYPEMASK_THRUST_BODY_SET, which pymavlink 2.4's dialects do not have yet)
THRUST_BODY_SET = 32

# MAV_LANDED_STATE
UNDEFINED = M.MAV_LANDED_STATE_UNDEFINED
ON_GROUND = M.MAV_LANDED_STATE_ON_GROUND
IN_AIR = M.MAV_LANDED_STATE_IN_AIR
TAKEOFF_STATE = M.MAV_LANDED_STATE_TAKEOFF
LANDING_STATE = M.MAV_LANDED_STATE_LANDING


@dataclass
class OffboardSetpoint:
    """Latest offboard setpoint (NED/FRD) and its plant receive time [s]."""

    t_s: float
    kind: str  # "attitude", "rates" or "position"
    q_wxyz: np.ndarray | None = None
    rates_frd_rad_s: np.ndarray | None = None
    thrust: float = 0.0
    pos_ned_m: np.ndarray | None = None
    vel_ned_m_s: np.ndarray | None = None
    yaw_rad: float = math.nan
    yaw_rate_rad_s: float = 0.0
