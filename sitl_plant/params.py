"""Autopilot parameters exposed over MAVLink (PX4 and ArduPilot names, PX4 defaults).

PX4 sends parameters with the *bytewise* encoding: an INT32 parameter travels as its 4 raw bytes
reinterpreted as the float ``param_value`` field. ArduPilot casts integers to float instead.
"""

from __future__ import annotations

import math
import struct
from dataclasses import dataclass

INT32 = 6  # MAV_PARAM_TYPE_INT32
REAL32 = 9  # MAV_PARAM_TYPE_REAL32


@dataclass
class Param:
    """One parameter: MAVLink type and current value."""

    name: str
    type: int
    value: float


# name, type, default. Defaults are PX4 v1.16's (commander, mc_att_control, mc_rate_control,
# mc_pos_control, navigator); MPC_THR_HOVER and THR_MDL_FAC come from the airframe at boot.
PX4_DEFAULTS: tuple[tuple[str, int, float], ...] = (
    ("MAV_SYS_ID", INT32, 1),
    ("MAV_TYPE", INT32, 2),
    ("SYS_AUTOSTART", INT32, 4001),
    ("COM_OF_LOSS_T", REAL32, 1.0),
    ("COM_OBL_RC_ACT", INT32, 0),
    ("COM_DISARM_LAND", REAL32, 2.0),
    ("COM_DISARM_PRFLT", REAL32, 10.0),
    ("COM_SPOOLUP_TIME", REAL32, 1.0),
    ("COM_LKDOWN_TKO", REAL32, 3.0),
    ("COM_KILL_DISARM", REAL32, 5.0),
    ("CBRK_FLIGHTTERM", INT32, 121212),
    ("FD_FAIL_R", INT32, 60),
    ("FD_FAIL_P", INT32, 60),
    ("FD_FAIL_R_TTRI", REAL32, 0.3),
    ("FD_FAIL_P_TTRI", REAL32, 0.3),
    ("LNDMC_TRIG_TIME", REAL32, 1.0),
    ("MPC_MANTHR_MIN", REAL32, 0.08),
    ("COM_RC_IN_MODE", INT32, 4),
    ("MIS_TAKEOFF_ALT", REAL32, 2.5),
    ("MPC_THR_HOVER", REAL32, 0.5),
    ("MPC_THR_MIN", REAL32, 0.12),
    ("MPC_THR_MAX", REAL32, 1.0),
    ("MPC_TILTMAX_AIR", REAL32, 45.0),
    ("MPC_XY_P", REAL32, 0.95),
    ("MPC_Z_P", REAL32, 1.0),
    ("MPC_XY_VEL_P_ACC", REAL32, 1.8),
    ("MPC_XY_VEL_I_ACC", REAL32, 0.4),
    ("MPC_XY_VEL_D_ACC", REAL32, 0.2),
    ("MPC_Z_VEL_P_ACC", REAL32, 4.0),
    ("MPC_Z_VEL_I_ACC", REAL32, 2.0),
    ("MPC_XY_VEL_MAX", REAL32, 12.0),
    ("MPC_XY_CRUISE", REAL32, 5.0),
    ("MPC_Z_VEL_MAX_UP", REAL32, 3.0),
    ("MPC_Z_VEL_MAX_DN", REAL32, 1.5),
    ("MPC_LAND_SPEED", REAL32, 0.7),
    ("MPC_TKO_SPEED", REAL32, 1.5),
    ("MC_ROLL_P", REAL32, 6.5),
    ("MC_PITCH_P", REAL32, 6.5),
    ("MC_YAW_P", REAL32, 2.8),
    ("MC_YAW_WEIGHT", REAL32, 0.4),
    ("MC_ROLLRATE_MAX", REAL32, 220.0),
    ("MC_PITCHRATE_MAX", REAL32, 220.0),
    ("MC_YAWRATE_MAX", REAL32, 200.0),
    ("MC_ROLLRATE_P", REAL32, 0.15),
    ("MC_ROLLRATE_I", REAL32, 0.2),
    ("MC_ROLLRATE_D", REAL32, 0.003),
    ("MC_ROLLRATE_K", REAL32, 1.0),
    ("MC_RR_INT_LIM", REAL32, 0.3),
    ("MC_PITCHRATE_P", REAL32, 0.15),
    ("MC_PITCHRATE_I", REAL32, 0.2),
    ("MC_PITCHRATE_D", REAL32, 0.003),
    ("MC_PITCHRATE_K", REAL32, 1.0),
    ("MC_PR_INT_LIM", REAL32, 0.3),
    ("MC_YAWRATE_P", REAL32, 0.2),
    ("MC_YAWRATE_I", REAL32, 0.1),
    ("MC_YAWRATE_D", REAL32, 0.0),
    ("MC_YAWRATE_K", REAL32, 1.0),
    ("MC_YR_INT_LIM", REAL32, 0.3),
    ("THR_MDL_FAC", REAL32, 0.0),
)

# ArduCopter names used by the GUIDED attitude path; the inner loop reuses the MC_* gains.
ARDUPILOT_DEFAULTS: tuple[tuple[str, int, float], ...] = (
    ("SYSID_THISMAV", INT32, 1),
    ("FRAME_CLASS", INT32, 1),
    ("GUID_OPTIONS", INT32, 0),
    ("ATC_ANGLE_BOOST", INT32, 1),
    ("GUID_TIMEOUT", REAL32, 3.0),
    ("WPNAV_SPEED_UP", REAL32, 250.0),
    ("WPNAV_SPEED_DN", REAL32, 150.0),
    ("MOT_THST_HOVER", REAL32, 0.35),
    ("DISARM_DELAY", INT32, 10),
    ("LAND_SPEED", REAL32, 50.0),
    ("PILOT_TKOFF_ALT", REAL32, 0.0),
    ("FS_CRASH_CHECK", INT32, 1),
)


def float_bits_of_int(value: int) -> float:
    """PX4 bytewise encoding: the raw bytes of an int32 read as a float32."""
    return struct.unpack("<f", struct.pack("<i", int(value)))[0]


def int_of_float_bits(value: float) -> int:
    """Inverse of :func:`float_bits_of_int`."""
    return struct.unpack("<i", struct.pack("<f", float(value)))[0]


class ParamStore:
    """Ordered parameter table with MAVLink encoding.

    Parameters
    ----------
    defaults : sequence of (name, type, value)
        Table in index order.
    bytewise : bool
        PX4's bytewise INT32 encoding (True) or ArduPilot's float cast (False).
    """

    def __init__(self, defaults, bytewise: bool = True) -> None:
        self._params = {n: Param(n, t, float(v)) for n, t, v in defaults}
        self._names = list(self._params)
        self.bytewise = bytewise
        self.version = 0  # bumped on every change, so controllers can cache their gains

    def __contains__(self, name: str) -> bool:
        return name in self._params

    def __len__(self) -> int:
        return len(self._names)

    def __getitem__(self, name: str) -> float:
        return self._params[name].value

    def get(self, name: str, default: float | None = None) -> float | None:
        """Value of ``name`` or ``default``."""
        p = self._params.get(name)
        return default if p is None else p.value

    def set(self, name: str, value: float) -> None:
        """Set a value (integers rounded); raises KeyError for an unknown name, ValueError for NaN."""
        p = self._params[name]
        if not math.isfinite(value):
            raise ValueError(f"{name}: value must be finite, got {value!r}")
        p.value = float(round(value)) if p.type == INT32 else float(value)
        self.version += 1

    def index(self, name: str) -> int:
        """Index of ``name`` in the table."""
        return self._names.index(name)

    def by_index(self, i: int) -> Param:
        """Parameter at index ``i``."""
        return self._params[self._names[i]]

    def by_name(self, name: str) -> Param | None:
        """Parameter called ``name``."""
        return self._params.get(name)

    def encode(self, p: Param) -> float:
        """``param_value`` field for ``p`` on the wire."""
        if p.type == INT32 and self.bytewise:
            return float_bits_of_int(int(p.value))
        return p.value

    def decode(self, name: str, wire_value: float, wire_type: int) -> float:
        """Value carried by a PARAM_SET for ``name``."""
        p = self._params[name]
        if p.type == INT32 and self.bytewise and wire_type in (INT32, 5, 4, 3, 2, 1):
            return float(int_of_float_bits(wire_value))
        return float(wire_value)
