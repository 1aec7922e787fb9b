"""PX4's cascaded multicopter position controller, transcribed to the internal ENU frame.

The structure follows PX4's ``PositionControl`` library
(PX4-Autopilot ``src/modules/mc_pos_control/PositionControl/PositionControl.cpp`` and
``ControlMath.cpp``) and the defaults follow its parameter files
(``multicopter_position_control_gain_params.yaml``, ``..._limits_params.yaml``,
``multicopter_position_control_params.yaml``):

1. position P:      ``v_sp = v_ff + K_p (p_d - p)``, horizontal norm limited with priority to the
   position term (``ControlMath::constrainXY``), vertical limited to ``[-v_dn, v_up]``;
2. velocity PID:    ``a_sp = a_ff + K_vp (v_sp - v) + i - K_vd v_dot`` (the D term acts on the
   measured, low-passed acceleration, not on the error);
3. acceleration -> thrust: direction ``normalize(a_x, a_y, g)``, tilt-limited; magnitude
   ``(a_z + g) * hover / g`` projected on the body z axis (hover-thrust normalization), at least
   ``thr_min``; vertical thrust has priority, a horizontal margin is kept; total at most ``thr_max``;
4. anti-windup: vertical integrator frozen while the thrust is saturated in the error's direction;
   horizontal tracking anti-windup (Rundqwist 1990) with gain ``2 / K_vp``; ``|i_z| <= g``.

PX4 works in NED with normalized thrust. Here everything is ENU (z up) and the command leaves the
controller in newtons: ``thrust_n = |thr_norm| * m g / hover`` (the same linear thrust model PX4
assumes, mavlink.md section 2.4), so the link's ``u = F / (m g) * hover`` maps it back exactly.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from offboard_fxt.control.base import Diagnostics
from offboard_fxt.control.baselines._params import load_gains
from offboard_fxt.control.config import gain_field, validate_fields
from offboard_fxt.frames import rotmat_to_quat
from offboard_fxt.types import AttitudeThrustCommand, Reference, VehicleState

_E3 = np.array([0.0, 0.0, 1.0])

#: PX4 parameter name of every gain (PX4-Autopilot ``src/modules/mc_pos_control/*_params.yaml``);
#: :meth:`PidGains.from_mapping` accepts either name.
PX4_NAMES: dict[str, str] = {
    "xy_p": "MPC_XY_P",
    "z_p": "MPC_Z_P",
    "xy_vel_p": "MPC_XY_VEL_P_ACC",
    "xy_vel_i": "MPC_XY_VEL_I_ACC",
    "xy_vel_d": "MPC_XY_VEL_D_ACC",
    "z_vel_p": "MPC_Z_VEL_P_ACC",
    "z_vel_i": "MPC_Z_VEL_I_ACC",
    "z_vel_d": "MPC_Z_VEL_D_ACC",
    "xy_vel_max_m_s": "MPC_XY_VEL_MAX",
    "z_vel_max_up_m_s": "MPC_Z_VEL_MAX_UP",
    "z_vel_max_dn_m_s": "MPC_Z_VEL_MAX_DN",
    "tilt_max_deg": "MPC_TILTMAX_AIR",
    "thr_min": "MPC_THR_MIN",
    "thr_max": "MPC_THR_MAX",
    "thr_hover": "MPC_THR_HOVER",
    "thr_xy_marg": "MPC_THR_XY_MARG",
    "veld_lp_hz": "MPC_VELD_LP",
}


@dataclass(frozen=True)
class PidGains:
    """Gains and limits of the PX4-style cascade; defaults and ranges are PX4's (``MPC_*``).

    Attributes
    ----------
    xy_p, z_p : float
        Position P gains (MPC_XY_P 0.95, MPC_Z_P 1.0) [1/s].
    xy_vel_p, z_vel_p : float
        Velocity P gains (MPC_XY_VEL_P_ACC 1.8, MPC_Z_VEL_P_ACC 4.0) [1/s].
    xy_vel_i, z_vel_i : float
        Velocity I gains (MPC_XY_VEL_I_ACC 0.4, MPC_Z_VEL_I_ACC 2.0) [1/s^2].
    xy_vel_d, z_vel_d : float
        Velocity D gains on the measured acceleration (MPC_XY_VEL_D_ACC 0.2, MPC_Z_VEL_D_ACC 0) [-].
    xy_vel_max_m_s : float
        Horizontal speed limit (MPC_XY_VEL_MAX 12) [m/s].
    z_vel_max_up_m_s, z_vel_max_dn_m_s : float
        Ascent / descent speed limits (MPC_Z_VEL_MAX_UP 3, MPC_Z_VEL_MAX_DN 1.5) [m/s].
    tilt_max_deg : float
        Tilt limit of the thrust direction (MPC_TILTMAX_AIR 45) [deg].
    thr_min, thr_max : float
        Collective thrust limits, normalized (MPC_THR_MIN 0.12, MPC_THR_MAX 1.0) [-].
    thr_hover : float
        Normalized thrust that produces 1 g (MPC_THR_HOVER 0.5) [-].
    thr_xy_marg : float
        Horizontal thrust kept when vertical thrust saturates (MPC_THR_XY_MARG 0.3) [-].
    veld_lp_hz : float
        Cut-off of the first-order low-pass on the velocity derivative (MPC_VELD_LP 5; 0 = off) [Hz].
    """

    xy_p: float = gain_field(0.95, "1/s", "Horizontal position P gain (MPC_XY_P).", min=0.0, max=2.0)
    z_p: float = gain_field(1.0, "1/s", "Vertical position P gain (MPC_Z_P).", min=0.1, max=1.5)
    xy_vel_p: float = gain_field(1.8, "1/s", "Horizontal velocity P gain (MPC_XY_VEL_P_ACC).",
                                 min=1.2, max=5.0)
    xy_vel_i: float = gain_field(0.4, "1/s^2", "Horizontal velocity I gain (MPC_XY_VEL_I_ACC).",
                                 min=0.0, max=60.0)
    xy_vel_d: float = gain_field(0.2, "-", "Horizontal velocity D gain (MPC_XY_VEL_D_ACC).",
                                 min=0.1, max=2.0)
    z_vel_p: float = gain_field(4.0, "1/s", "Vertical velocity P gain (MPC_Z_VEL_P_ACC).",
                                min=2.0, max=15.0)
    z_vel_i: float = gain_field(2.0, "1/s^2", "Vertical velocity I gain (MPC_Z_VEL_I_ACC).",
                                min=0.2, max=3.0)
    z_vel_d: float = gain_field(0.0, "-", "Vertical velocity D gain (MPC_Z_VEL_D_ACC).",
                                min=0.0, max=2.0)
    xy_vel_max_m_s: float = gain_field(12.0, "m/s", "Horizontal speed limit (MPC_XY_VEL_MAX).",
                                       min=0.0, max=20.0)
    z_vel_max_up_m_s: float = gain_field(3.0, "m/s", "Ascent speed limit (MPC_Z_VEL_MAX_UP).",
                                         min=0.5, max=8.0)
    z_vel_max_dn_m_s: float = gain_field(1.5, "m/s", "Descent speed limit (MPC_Z_VEL_MAX_DN).",
                                         min=0.5, max=4.0)
    tilt_max_deg: float = gain_field(45.0, "deg", "Tilt limit in air (MPC_TILTMAX_AIR).",
                                     min=20.0, max=89.0)
    thr_min: float = gain_field(0.12, "norm", "Minimum collective thrust (MPC_THR_MIN).",
                                min=0.05, max=0.5)
    thr_max: float = gain_field(1.0, "norm", "Maximum collective thrust (MPC_THR_MAX).",
                                min=0.0, max=1.0)
    thr_hover: float = gain_field(0.5, "norm", "Thrust that produces 1 g (MPC_THR_HOVER).",
                                  min=0.1, max=0.8)
    thr_xy_marg: float = gain_field(0.3, "norm", "Horizontal thrust margin (MPC_THR_XY_MARG).",
                                    min=0.0, max=0.5)
    veld_lp_hz: float = gain_field(5.0, "Hz", "Velocity-derivative low-pass (MPC_VELD_LP).",
                                   min=0.0, max=50.0)

    def __post_init__(self) -> None:
        validate_fields(self)
        if self.thr_min >= self.thr_max:
            raise ValueError(f"thr_min: {self.thr_min!r} must be below thr_max {self.thr_max!r}")

    @classmethod
    def from_mapping(cls, data: Mapping[str, Any] | None, file: str = "<gains>") -> PidGains:
        """Build from a mapping (e.g. a YAML ``gains:`` block) of field or PX4 names.

        Raises
        ------
        offboard_fxt.errors.ConfigError
            Naming the file, the field and the bad value.
        """
        by_px4 = {v: k for k, v in PX4_NAMES.items()}
        return load_gains(cls, data, file, aliases=by_px4)


def _constrain_xy(v0: np.ndarray, v1: np.ndarray, vmax: float) -> np.ndarray:
    """``v0 + v1`` limited to norm ``vmax`` keeping as much of ``v0`` as possible
    (PX4 ``ControlMath::constrainXY``)."""
    s = v0 + v1
    if float(np.linalg.norm(s)) <= vmax:
        return s
    n0 = float(np.linalg.norm(v0))
    if n0 >= vmax:
        return v0 / n0 * vmax
    if float(np.linalg.norm(v1 - v0)) < 1e-3:
        return v0 / n0 * vmax
    if n0 < 1e-3:
        return v1 / float(np.linalg.norm(v1)) * vmax
    u1 = v1 / float(np.linalg.norm(v1))
    m = float(u1 @ v0)
    c = float(v0 @ v0) - vmax * vmax
    return v0 + u1 * (-m + math.sqrt(m * m - c))


def limit_tilt(body_z: np.ndarray, max_angle_rad: float) -> np.ndarray:
    """Rotate unit vector ``body_z`` towards ``+z`` so its angle from ``+z`` is at most
    ``max_angle_rad`` (PX4 ``ControlMath::limitTilt``, ENU up instead of NED down).

    Parameters
    ----------
    body_z : ndarray (3,)
        Unit thrust direction, world ENU.
    max_angle_rad : float
        Largest allowed tilt [rad].

    Returns
    -------
    ndarray (3,)
        Unit vector, tilt ``min(tilt(body_z), max_angle_rad)``, same azimuth.
    """
    dot = float(np.clip(body_z @ _E3, -1.0, 1.0))
    angle = min(math.acos(dot), max_angle_rad)
    rej = body_z - dot * _E3
    nr = float(np.linalg.norm(rej))
    if nr * nr < 1e-12:
        rej, nr = np.array([1.0, 0.0, 0.0]), 1.0
    return math.cos(angle) * _E3 + math.sin(angle) * rej / nr


def thrust_yaw_to_rotmat(body_z: np.ndarray, yaw_rad: float) -> np.ndarray:
    """Rotation body FLU -> world ENU whose z axis is ``body_z`` and whose heading is ``yaw_rad``
    (PX4 ``ControlMath::bodyzToAttitude`` with the ENU/FLU axes).

    Parameters
    ----------
    body_z : ndarray (3,)
        Desired body z axis in ENU (normalised here; zero -> straight up).
    yaw_rad : float
        Desired ENU yaw [rad].

    Returns
    -------
    ndarray (3, 3)
        ``R = [b1 b2 b3]``.
    """
    b3 = np.asarray(body_z, dtype=float)
    n = float(np.linalg.norm(b3))
    b3 = _E3.copy() if n * n < 1e-12 else b3 / n
    y_c = np.array([-math.sin(yaw_rad), math.cos(yaw_rad), 0.0])
    b1 = np.cross(y_c, b3)
    if b3[2] < 0.0:  # keep the nose forward while inverted (PX4 does the same)
        b1 = -b1
    nb1 = float(np.linalg.norm(b1))
    if nb1 < 1e-6:
        b1, nb1 = np.array([0.0, 0.0, -1.0]), 1.0
    b1 = b1 / nb1
    b2 = np.cross(b3, b1)
    return np.column_stack([b1, b2, b3])


class PidPositionController:
    """PX4's cascaded P / PID multicopter position controller (see the module docstring).

    Not one of the paper's equations: the baseline of issue "honest comparison". The output goes
    through the same command interface as eq. (3) (attitude quaternion + collective thrust [N]);
    the thrust direction is PX4's ``normalize(a_x, a_y, g)``, not eq. (3)'s ``(U + g e3)``, exactly
    as PX4 does it (PX4's default ``MPC_ACC_DECOUPLE``-free attitude generation).

    Parameters
    ----------
    mass_kg : float
        Vehicle mass ``m`` [kg].
    g_m_s2 : float
        Gravity [m/s^2].
    gains : PidGains, optional
        Gains and limits (PX4 defaults).
    observer : optional
        Not used: PX4's position controller has no disturbance observer; accepted so that every
        controller has the same constructor. Must be None.
    limits : optional
        Not used: PX4's own limits (tilt, thrust, speed) are part of ``gains``.
    """

    name = "pid"
    uses_observer = False  # the factory then passes observer=None

    def __init__(
        self,
        *,
        mass_kg: float,
        g_m_s2: float,
        gains: PidGains | None = None,
        observer: Any = None,
        limits: Any = None,
    ) -> None:
        if observer is not None:
            raise ValueError("the pid controller has no disturbance observer; pass observer=None")
        self.mass_kg = float(mass_kg)
        self.g_m_s2 = float(g_m_s2)
        self.gains = gains if gains is not None else PidGains()
        g = self.gains
        self._kp = np.array([g.xy_p, g.xy_p, g.z_p])
        self._kvp = np.array([g.xy_vel_p, g.xy_vel_p, g.z_vel_p])
        self._kvi = np.array([g.xy_vel_i, g.xy_vel_i, g.z_vel_i])
        self._kvd = np.array([g.xy_vel_d, g.xy_vel_d, g.z_vel_d])
        self._tilt_max_rad = math.radians(g.tilt_max_deg)
        # Newtons per unit of normalized thrust, from "hover thrust produces m g".
        self._n_per_norm = self.mass_kg * self.g_m_s2 / g.thr_hover
        self._vel_int = np.zeros(3)
        self._vel_sp = np.zeros(3)
        self._vel_prev: np.ndarray | None = None
        self._vel_dot = np.zeros(3)
        self._t_prev: float | None = None
        self._diag = Diagnostics()

    # ------------------------------------------------------------------ interface
    @property
    def diagnostics(self) -> Diagnostics:
        """Diagnostics of the last update (no sliding variable, no estimate: zeros)."""
        return self._diag

    @property
    def thrust_max_n(self) -> float:
        """Collective thrust limit ``thr_max * m g / hover`` [N]."""
        return self.gains.thr_max * self._n_per_norm

    @property
    def thrust_min_n(self) -> float:
        """Collective thrust floor ``thr_min * m g / hover`` [N]."""
        return self.gains.thr_min * self._n_per_norm

    @property
    def integrator_enu_m_s2(self) -> np.ndarray:
        """Velocity integrator (acceleration units) [m/s^2]; a copy."""
        return self._vel_int.copy()

    @property
    def velocity_setpoint_enu_m_s(self) -> np.ndarray:
        """Velocity setpoint of the last update, after the speed limits [m/s]; a copy."""
        return self._vel_sp.copy()

    def reset(self, state: VehicleState, ref: Reference) -> None:
        """Zero the integrator and restart the velocity-derivative filter at ``state``."""
        self._vel_int = np.zeros(3)
        self._vel_sp = np.zeros(3)
        self._vel_prev = np.array(state.vel_enu_m_s, dtype=float) if state.is_finite() else None
        self._vel_dot = np.zeros(3)
        self._t_prev = state.t_s if np.isfinite(state.t_s) else None
        self._diag = Diagnostics()

    def update(self, t_s: float, state: VehicleState, ref: Reference) -> AttitudeThrustCommand:
        """One step of the cascade at time ``t_s`` [s].

        Returns an invalid (``valid=False``) but finite command, and leaves every internal state
        untouched, when the state or the reference is not finite (PX4 ``_inputValid``).
        """
        if not (np.isfinite(t_s) and state.is_finite() and _ref_finite(ref)):
            return self._invalid(t_s, ref)
        g = self.gains
        dt = 0.0 if self._t_prev is None else max(float(t_s) - self._t_prev, 0.0)
        vel = np.asarray(state.vel_enu_m_s, dtype=float)
        self._update_vel_dot(vel, dt)

        # 1. position P with speed limits
        vel_sp_pos = self._kp * (ref.pos_enu_m - state.pos_enu_m)
        vel_ff = np.asarray(ref.vel_enu_m_s, dtype=float)
        vel_sp = np.empty(3)
        vel_sp[:2] = _constrain_xy(vel_sp_pos[:2], vel_ff[:2], g.xy_vel_max_m_s)
        vel_sp[2] = min(max(vel_sp_pos[2] + vel_ff[2], -g.z_vel_max_dn_m_s), g.z_vel_max_up_m_s)

        # 2. velocity PID with acceleration feed-forward
        self._vel_sp = vel_sp
        vel_err = vel_sp - vel
        acc_sp = ref.acc_enu_m_s2 + self._kvp * vel_err + self._vel_int - self._kvd * self._vel_dot

        # 3. acceleration -> normalized thrust vector
        thr_sp, tilt_limited = self._acceleration_control(acc_sp)

        # 4a. vertical anti-windup: freeze while saturated in the error's direction
        thr_min, thr_max = g.thr_min, g.thr_max
        if (thr_sp[2] <= thr_min and vel_err[2] <= 0.0) or (thr_sp[2] >= thr_max and vel_err[2] >= 0.0):
            vel_err[2] = 0.0

        # 4b. vertical priority, keep a horizontal margin, total <= thr_max
        thr_xy = thr_sp[:2].copy()
        thr_xy_norm = float(np.linalg.norm(thr_xy))
        alloc_xy = min(thr_xy_norm, g.thr_xy_marg)
        thr_z_max = math.sqrt(max(thr_max * thr_max - alloc_xy * alloc_xy, 0.0))
        thr_sp[2] = min(thr_sp[2], thr_z_max)
        thr_xy_max = math.sqrt(max(thr_max * thr_max - thr_sp[2] * thr_sp[2], 0.0))
        thrust_limited = False
        if thr_xy_norm > thr_xy_max:
            thr_sp[:2] = thr_xy / thr_xy_norm * thr_xy_max
            thrust_limited = True

        # 4c. horizontal tracking anti-windup (Rundqwist 1990), only while saturated
        acc_xy_produced = thr_sp[:2] * (self.g_m_s2 / g.thr_hover)
        acc_xy = acc_sp[:2]
        acc_xy_limited = acc_xy_produced if (acc_xy @ acc_xy) > (acc_xy_produced @ acc_xy_produced) else acc_xy
        vel_err[:2] -= (2.0 / self._kvp[0]) * (acc_xy - acc_xy_limited)

        self._vel_int = self._vel_int + vel_err * self._kvi * dt
        self._vel_int[2] = math.copysign(min(abs(self._vel_int[2]), self.g_m_s2), self._vel_int[2])
        self._t_prev = float(t_s)

        thr_norm = float(np.linalg.norm(thr_sp))
        thrust_n = thr_norm * self._n_per_norm
        R = thrust_yaw_to_rotmat(thr_sp, ref.yaw_rad)
        q = rotmat_to_quat(R)
        # what the command produces, with the limits applied: F/m - g e3
        accel_cmd = thr_sp * (self.g_m_s2 / g.thr_hover) - self.g_m_s2 * _E3
        saturated = bool(
            tilt_limited
            or thrust_limited
            or thr_norm >= thr_max - 1e-12
            or thr_norm <= thr_min + 1e-12
        )
        self._diag = Diagnostics(
            err_pos_enu_m=state.pos_enu_m - ref.pos_enu_m,
            err_vel_enu_m_s=state.vel_enu_m_s - ref.vel_enu_m_s,
            accel_cmd_enu_m_s2=accel_cmd,
        )
        cmd = AttitudeThrustCommand(
            t_s=t_s,
            q_wxyz=q,
            thrust_n=thrust_n,
            body_rate_flu_rad_s=np.array([0.0, 0.0, ref.yaw_rate_rad_s]),
            accel_cmd_enu_m_s2=accel_cmd,
            valid=True,
            saturated=saturated,
        )
        if not cmd.is_finite():  # cannot happen with finite inputs; never hand out a NaN
            return self._invalid(t_s, ref)
        return cmd

    # ------------------------------------------------------------------ internals
    def _update_vel_dot(self, vel: np.ndarray, dt: float) -> None:
        if self._vel_prev is not None and dt > 0.0:
            raw = (vel - self._vel_prev) / dt
            fc = self.gains.veld_lp_hz
            if fc > 0.0:
                # first-order low-pass, exact discretisation for a step dt
                alpha = 1.0 - math.exp(-2.0 * math.pi * fc * dt)
                self._vel_dot = self._vel_dot + alpha * (raw - self._vel_dot)
            else:
                self._vel_dot = raw
        self._vel_prev = vel.copy()

    def _acceleration_control(self, acc_sp: np.ndarray) -> tuple[np.ndarray, bool]:
        g0 = self.g_m_s2
        g = self.gains
        body_z = np.array([acc_sp[0], acc_sp[1], g0])
        body_z /= float(np.linalg.norm(body_z))
        tilt = math.acos(min(1.0, float(body_z[2])))
        tilt_limited = tilt > self._tilt_max_rad
        if tilt_limited:
            body_z = limit_tilt(body_z, self._tilt_max_rad)
        collective = (acc_sp[2] + g0) * (g.thr_hover / g0)
        collective /= float(body_z[2])
        collective = max(collective, g.thr_min)
        return body_z * collective, tilt_limited

    def _invalid(self, t_s: float, ref: Reference) -> AttitudeThrustCommand:
        yaw = ref.yaw_rad if math.isfinite(ref.yaw_rad) else 0.0
        t = float(t_s) if math.isfinite(t_s) else 0.0
        q = rotmat_to_quat(thrust_yaw_to_rotmat(_E3, yaw))
        self._diag = Diagnostics()
        return AttitudeThrustCommand(
            t_s=t,
            q_wxyz=q,
            thrust_n=self.mass_kg * self.g_m_s2,
            valid=False,
            saturated=False,
        )


def _ref_finite(ref: Reference) -> bool:
    return bool(
        np.all(np.isfinite(ref.pos_enu_m))
        and np.all(np.isfinite(ref.vel_enu_m_s))
        and np.all(np.isfinite(ref.acc_enu_m_s2))
        and math.isfinite(ref.yaw_rad)
        and math.isfinite(ref.yaw_rate_rad_s)
    )


__all__ = [
    "PX4_NAMES",
    "PidGains",
    "PidPositionController",
    "limit_tilt",
    "thrust_yaw_to_rotmat",
]
