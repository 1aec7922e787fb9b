"""PX4-like flight control inside the plant: attitude P -> body-rate PID -> mixer, and a simple
position controller for the Position, Hold, Land and Takeoff modes.

These follow PX4 v1.16's multicopter controllers (``mc_att_control/AttitudeControl``,
``mc_rate_control/RateControl``, ``control_allocator`` with roll/pitch/yaw normalisation,
``mc_pos_control/PositionControl``) closely enough that an attitude setpoint is flown the way
PX4 flies it; they are not a line-by-line port. Everything is NED/FRD, gains come from the
parameter table (``sitl_plant.params``) so PARAM_SET changes them in flight.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from sitl_plant._kernels import attitude_rate_setpoint, mixer_allocate, rate_update
from sitl_plant.airframe import Airframe
from sitl_plant.params import ParamStore
from sitl_plant.rotations import rotmat_to_quat

_D2R = math.pi / 180.0


def _canonical(q: np.ndarray) -> np.ndarray:
    return -q if q[0] < 0 else q


def _body_z(q) -> tuple[float, float, float]:
    """Third column of the rotation matrix of ``q`` (body z axis in the world frame)."""
    w, x, y, z = q
    return (2 * (x * z + w * y), 2 * (y * z - w * x), 1 - 2 * (x * x + y * y))


def _quat_between(a, b) -> tuple[float, float, float, float]:
    """Shortest rotation taking unit vector ``a`` to unit vector ``b`` (PX4 ``Quatf(a, b)``)."""
    ax, ay, az = a
    bx, by, bz = b
    cx, cy, cz = ay * bz - az * by, az * bx - ax * bz, ax * by - ay * bx
    dt = ax * bx + ay * by + az * bz
    if dt < -1.0 + 1e-5:
        # Opposite vectors: rotate half a turn about an axis perpendicular to a.
        px, py, pz = (1.0, 0.0, 0.0) if abs(ax) < abs(ay) else (0.0, 1.0, 0.0)
        q = (0.0, ay * pz - az * py, az * px - ax * pz, ax * py - ay * px)
    else:
        q = (dt + 1.0, cx, cy, cz)  # |a| = |b| = 1
    n = math.sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3])
    return (q[0] / n, q[1] / n, q[2] / n, q[3] / n)


class AttitudeControl:
    """Quaternion attitude P controller with yaw de-prioritisation (PX4 ``AttitudeControl``).

    The tilt (thrust direction) error is corrected first; yaw is blended in with weight
    ``MC_YAW_WEIGHT``. Output: body-rate setpoint FRD [rad/s], clipped to ``MC_*RATE_MAX``.
    """

    def __init__(self, params: ParamStore) -> None:
        self.params = params

    def update(self, q: np.ndarray, qd: np.ndarray, yawspeed_ff_rad_s: float = 0.0) -> np.ndarray:
        """Rate setpoint [rad/s] for attitude ``q`` and setpoint ``qd`` (both FRD -> NED).

        The arithmetic is :func:`sitl_plant._kernels.attitude_rate_setpoint`.
        """
        p = self.params
        ap = np.array([p["MC_ROLL_P"], p["MC_PITCH_P"], p["MC_YAW_P"], p["MC_YAW_WEIGHT"],
                       p["MC_ROLLRATE_MAX"] * _D2R, p["MC_PITCHRATE_MAX"] * _D2R, p["MC_YAWRATE_MAX"] * _D2R])
        ff = float(yawspeed_ff_rad_s) if yawspeed_ff_rad_s else 0.0
        out = np.empty(3)
        attitude_rate_setpoint(np.asarray(q, dtype=float), np.asarray(qd, dtype=float), ff, ap, out)
        return out


class RateControl:
    """Body-rate PID with integrator limits and anti-windup (PX4 ``RateControl``).

    Output: normalised torque setpoint in [-1, 1] per axis (FRD). The arithmetic is
    :func:`sitl_plant._kernels.rate_update`.
    """

    def __init__(self, params: ParamStore) -> None:
        self.params = params
        self.state = np.zeros(10)  # integral, previous rate, filtered accel, started flag
        self._gains_version = -1
        self._gains = np.zeros((3, 5))

    @property
    def integral(self) -> np.ndarray:
        """Integrator state per axis [-]."""
        return self.state[0:3]

    def reset(self) -> None:
        """Zero the integrators (PX4 does so while landed)."""
        self.state[0:3] = 0.0

    def gains(self) -> np.ndarray:
        """(3, 5) P, I, D, K, integrator limit per axis, from the parameters."""
        p = self.params
        if self._gains_version != p.version:
            self._gains = np.array([[p[n] for n in ax] for ax in _AXES])
            self._gains_version = p.version
        return self._gains

    def update(
        self, rate: np.ndarray, rate_sp: np.ndarray, dt_s: float, landed: bool, saturated=None
    ) -> np.ndarray:
        """Torque setpoint for measured ``rate`` and ``rate_sp`` [rad/s] over ``dt_s`` [s].

        ``saturated`` (3,) holds +1/-1 where the mixer could not deliver more torque in that
        direction; the integrator does not grow further that way (anti-windup).
        """
        sat = np.zeros(3) if saturated is None else np.asarray(saturated, dtype=float)
        out = np.empty(3)
        rate_update(np.asarray(rate, dtype=float), np.asarray(rate_sp, dtype=float), dt_s, bool(landed),
                    sat, self.gains(), self.state, out)
        return out


_AXES = (
    ("MC_ROLLRATE_P", "MC_ROLLRATE_I", "MC_ROLLRATE_D", "MC_ROLLRATE_K", "MC_RR_INT_LIM"),
    ("MC_PITCHRATE_P", "MC_PITCHRATE_I", "MC_PITCHRATE_D", "MC_PITCHRATE_K", "MC_PR_INT_LIM"),
    ("MC_YAWRATE_P", "MC_YAWRATE_I", "MC_YAWRATE_D", "MC_YAWRATE_K", "MC_YR_INT_LIM"),
)


class Mixer:
    """Control allocation: collective thrust and normalised torques -> rotor commands in [0, 1].

    The pseudo-inverse of the effectiveness matrix is normalised as PX4's allocator does
    (``normalize_rpy``: each torque column scaled to RMS ``sqrt(2 / n_nonzero)`` of unit, roll
    and pitch equally), and PX4's thrust model ``THR_MDL_FAC`` is inverted per rotor.
    Desaturation without air mode: yaw gives way first, then collective thrust is lowered,
    then roll/pitch are scaled down.
    """

    def __init__(self, airframe: Airframe, params: ParamStore) -> None:
        self.params = params
        b = airframe.effectiveness()[1:] * airframe.rotor_max_thrust_n  # torque per unit c_i
        mix = np.linalg.pinv(b)  # (n, 3)
        for j in range(3):
            col = mix[:, j]
            peak = float(np.max(np.abs(col)))
            if not (peak > 0.0 and math.isfinite(peak)):
                raise ValueError(f"airframe {airframe.name!r}: its rotors give no "
                                 f"{('roll', 'pitch', 'yaw')[j]} authority")
            # relative threshold: the column's scale follows the rotor thrust, any units
            nz = int(np.sum(np.abs(col) > 1e-6 * peak))
            mix[:, j] = col / math.sqrt(float(col @ col) / (nz / 2.0))
        rp = max(float(np.max(np.abs(mix[:, 0]))), float(np.max(np.abs(mix[:, 1]))))
        mix[:, 0] *= rp / float(np.max(np.abs(mix[:, 0])))
        mix[:, 1] *= rp / float(np.max(np.abs(mix[:, 1])))
        self.mix = np.ascontiguousarray(mix)
        self.saturation = np.zeros(3)

    def allocate(self, thrust_norm: float, torque_norm: np.ndarray) -> np.ndarray:
        """Rotor commands ``u`` in [0, 1] for collective ``thrust_norm`` and torques in [-1, 1]."""
        u = np.empty(self.mix.shape[0])
        mixer_allocate(float(thrust_norm), np.asarray(torque_norm, dtype=float), self.mix,
                       self.params.get("THR_MDL_FAC", 0.0), u, self.saturation)
        return u


@dataclass
class PositionSetpoint:
    """Setpoint of the built-in position controller (NED); NaN components are not controlled."""

    pos_ned_m: np.ndarray
    vel_ff_ned_m_s: np.ndarray
    yaw_rad: float
    vz_override_m_s: float = math.nan


class PositionControl:
    """Cascaded P position / PID velocity controller (PX4 ``PositionControl``).

    Produces an attitude setpoint and a collective thrust using PX4's thrust model
    (``MPC_THR_HOVER`` is 1 g), tilt limit ``MPC_TILTMAX_AIR`` and thrust limits
    ``MPC_THR_MIN`` / ``MPC_THR_MAX``.
    """

    def __init__(self, params: ParamStore, g_m_s2: float = 9.81) -> None:
        self.params = params
        self.g = g_m_s2
        self.vel_int = np.zeros(3)

    def reset(self) -> None:
        """Zero the velocity integrators."""
        self.vel_int = np.zeros(3)

    def update(
        self, pos: np.ndarray, vel: np.ndarray, sp: PositionSetpoint, dt_s: float
    ) -> tuple[np.ndarray, float]:
        """Attitude setpoint (FRD -> NED) and collective thrust for the current state."""
        p = self.params
        kp = np.array([p["MPC_XY_P"], p["MPC_XY_P"], p["MPC_Z_P"]])
        err = sp.pos_ned_m - pos
        err[np.isnan(err)] = 0.0
        ff = np.where(np.isnan(sp.vel_ff_ned_m_s), 0.0, sp.vel_ff_ned_m_s)
        vel_sp = kp * err + ff
        xy = math.hypot(vel_sp[0], vel_sp[1])
        vmax = p["MPC_XY_CRUISE"]
        if xy > vmax:
            vel_sp[:2] *= vmax / xy
        if math.isfinite(sp.vz_override_m_s):
            vel_sp[2] = sp.vz_override_m_s
        vel_sp[2] = min(max(vel_sp[2], -p["MPC_Z_VEL_MAX_UP"]), p["MPC_Z_VEL_MAX_DN"])
        kv = np.array([p["MPC_XY_VEL_P_ACC"], p["MPC_XY_VEL_P_ACC"], p["MPC_Z_VEL_P_ACC"]])
        ki = np.array([p["MPC_XY_VEL_I_ACC"], p["MPC_XY_VEL_I_ACC"], p["MPC_Z_VEL_I_ACC"]])
        verr = vel_sp - vel
        acc_sp = kv * verr + self.vel_int
        self.vel_int = np.clip(self.vel_int + ki * verr * dt_s, -self.g, self.g)
        hover = p["MPC_THR_HOVER"]
        body_z = np.array([-acc_sp[0], -acc_sp[1], self.g])
        body_z = body_z / np.linalg.norm(body_z)
        tilt_max = p["MPC_TILTMAX_AIR"] * _D2R
        tilt = math.acos(min(1.0, body_z[2]))
        if tilt > tilt_max:
            h = math.hypot(body_z[0], body_z[1])
            body_z = np.array(
                [body_z[0] / h * math.sin(tilt_max), body_z[1] / h * math.sin(tilt_max), math.cos(tilt_max)]
            )
        thrust_z = acc_sp[2] * (hover / self.g) - hover
        collective = -thrust_z / max(body_z[2], 1e-3)
        collective = min(max(collective, p["MPC_THR_MIN"]), p["MPC_THR_MAX"])
        return attitude_from_body_z(body_z, sp.yaw_rad), collective


def attitude_from_body_z(z_b_ned, yaw_rad: float) -> np.ndarray:
    """Attitude (FRD -> NED) whose body z axis is the unit vector ``z_b_ned`` with heading ``yaw_rad``.

    PX4 ``bodyzToAttitude``: body x is perpendicular to body z and to the heading's y axis.
    """
    zx, zy, zz = (float(c) for c in z_b_ned)
    n = math.sqrt(zx * zx + zy * zy + zz * zz)
    zx, zy, zz = zx / n, zy / n, zz / n
    yx, yy = -math.sin(yaw_rad), math.cos(yaw_rad)
    # x = y_c cross z
    xx, xy, xz = yy * zz, -yx * zz, yx * zy - yy * zx
    if zz < 0:
        xx, xy, xz = -xx, -xy, -xz
    n = math.sqrt(xx * xx + xy * xy + xz * xz)
    if n > 1e-6:
        xx, xy, xz = xx / n, xy / n, xz / n
    else:
        xx, xy, xz = 0.0, 0.0, 1.0
    # y = z cross x
    bx, by, bz = zy * xz - zz * xy, zz * xx - zx * xz, zx * xy - zy * xx
    return rotmat_to_quat(np.array([[xx, bx, zx], [xy, by, zy], [xz, bz, zz]]))
