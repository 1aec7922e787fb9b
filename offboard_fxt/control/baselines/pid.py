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
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np

from offboard_fxt._jit import njit
from offboard_fxt.control.base import Diagnostics, valid_command
from offboard_fxt.control.base import ref_finite as _ref_finite
from offboard_fxt.control.base import state_finite as _state_finite
from offboard_fxt.control.config import THR_MIN_NORM, gain_field, validate_fields
from offboard_fxt.frames import rotmat_to_quat
from offboard_fxt.types import AttitudeThrustCommand, Reference, VehicleState

_E3 = np.array([0.0, 0.0, 1.0])

#: PX4 parameter name of every gain (PX4-Autopilot ``src/modules/mc_pos_control/*_params.yaml``);
#: a mission's ``gains:`` block may use either name (:attr:`PidGains.ALIASES`).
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
        Collective thrust limits, normalized (MPC_THR_MIN 0.12, MPC_THR_MAX 1.0) [-];
        ``ControlStep.for_vehicle`` and the flight set them to the vehicle's thrust model.
    thr_hover : float
        Normalized thrust that produces 1 g (MPC_THR_HOVER 0.5) [-], in (0, 1) and between the
        limits; ``ControlStep.for_vehicle`` and the flight set it to the vehicle's.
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
    thr_min: float = gain_field(THR_MIN_NORM, "norm", "Minimum collective thrust (MPC_THR_MIN).",
                                min=0.0, max=0.5)
    thr_max: float = gain_field(1.0, "norm", "Maximum collective thrust (MPC_THR_MAX).",
                                min=0.0, max=1.0)
    thr_hover: float = gain_field(0.5, "norm", "Thrust that produces 1 g (MPC_THR_HOVER); "
                                  "PX4 allows 0.1-0.8, a 27 g quad hovers at 0.066.",
                                  min=0.0, max=1.0, min_inclusive=False, max_inclusive=False)
    thr_xy_marg: float = gain_field(0.3, "norm", "Horizontal thrust margin (MPC_THR_XY_MARG).",
                                    min=0.0, max=0.5)
    veld_lp_hz: float = gain_field(5.0, "Hz", "Velocity-derivative low-pass (MPC_VELD_LP).",
                                   min=0.0, max=50.0)

    ALIASES: ClassVar[dict[str, str]] = {v: k for k, v in PX4_NAMES.items()}
    """PX4 parameter name -> field: :func:`~offboard_fxt.control.config.make_gains` accepts both."""

    def __post_init__(self) -> None:
        validate_fields(self)
        if self.thr_min >= self.thr_max:
            raise ValueError(f"thr_min: {self.thr_min!r} must be below thr_max {self.thr_max!r}")
        if not self.thr_min < self.thr_hover < self.thr_max:
            raise ValueError(f"thr_hover: {self.thr_hover!r} must lie between thr_min "
                             f"{self.thr_min!r} and thr_max {self.thr_max!r} (the vehicle could "
                             "not hold or leave hover)")


@njit(cache=True)
def constrain_xy(v0, v1, vmax):
    """``v0 + v1`` (2-vectors) limited to norm ``vmax``, keeping as much of ``v0`` as possible
    (PX4 ``ControlMath::constrainXY``).

    Parameters
    ----------
    v0 : ndarray (2,)
        Priority part (the position term) [m/s].
    v1 : ndarray (2,)
        Secondary part (the feed-forward) [m/s].
    vmax : float
        Largest norm [m/s].

    Returns
    -------
    ndarray (2,)
    """
    sx, sy = v0[0] + v1[0], v0[1] + v1[1]
    out = np.empty(2)
    if math.hypot(sx, sy) <= vmax:
        out[0], out[1] = sx, sy
        return out
    n0 = math.hypot(v0[0], v0[1])
    if n0 >= vmax or math.hypot(v1[0] - v0[0], v1[1] - v0[1]) < 1e-3:
        out[0], out[1] = v0[0] / n0 * vmax, v0[1] / n0 * vmax
        return out
    n1 = math.hypot(v1[0], v1[1])
    if n0 < 1e-3:
        out[0], out[1] = v1[0] / n1 * vmax, v1[1] / n1 * vmax
        return out
    ux, uy = v1[0] / n1, v1[1] / n1
    m = ux * v0[0] + uy * v0[1]
    c = v0[0] * v0[0] + v0[1] * v0[1] - vmax * vmax
    k = -m + math.sqrt(m * m - c)
    out[0], out[1] = v0[0] + ux * k, v0[1] + uy * k
    return out


@njit(cache=True)
def limit_tilt(body_z, max_angle_rad):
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
    dot = min(1.0, max(-1.0, body_z[2]))
    angle = min(math.acos(dot), max_angle_rad)
    rx, ry = body_z[0], body_z[1]
    nr = math.hypot(rx, ry)
    if nr * nr < 1e-12:
        rx, ry, nr = 1.0, 0.0, 1.0
    out = np.empty(3)
    sa = math.sin(angle)
    out[0] = sa * rx / nr
    out[1] = sa * ry / nr
    out[2] = math.cos(angle)
    return out


@njit(cache=True)
def thrust_yaw_to_rotmat(body_z, yaw_rad):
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
    b3 = np.empty(3)
    n = math.sqrt(body_z[0] ** 2 + body_z[1] ** 2 + body_z[2] ** 2)
    if n * n < 1e-12:
        b3[0], b3[1], b3[2] = 0.0, 0.0, 1.0
    else:
        b3[0], b3[1], b3[2] = body_z[0] / n, body_z[1] / n, body_z[2] / n
    yx, yy = -math.sin(yaw_rad), math.cos(yaw_rad)
    # b1 = y_c x b3
    b1 = np.array([yy * b3[2], -yx * b3[2], yx * b3[1] - yy * b3[0]])
    if b3[2] < 0.0:  # keep the nose forward while inverted (PX4 does the same)
        b1 = -b1
    nb1 = math.sqrt(b1[0] ** 2 + b1[1] ** 2 + b1[2] ** 2)
    if nb1 < 1e-6:
        b1[0], b1[1], b1[2], nb1 = 0.0, 0.0, -1.0, 1.0
    b1 = b1 / nb1
    R = np.empty((3, 3))
    R[:, 0] = b1
    R[0, 1] = b3[1] * b1[2] - b3[2] * b1[1]
    R[1, 1] = b3[2] * b1[0] - b3[0] * b1[2]
    R[2, 1] = b3[0] * b1[1] - b3[1] * b1[0]
    R[:, 2] = b3
    return R


# layout of the gain vector of pid_step
(_KP_XY, _KP_Z, _KVP_XY, _KVP_Z, _KVI_XY, _KVI_Z, _KVD_XY, _KVD_Z, _VXY_MAX, _VUP, _VDN,
 _TILT, _THR_MIN, _THR_MAX, _THR_HOVER, _THR_XY_MARG, _VELD_LP) = range(17)


def pid_gain_vector(g: PidGains) -> np.ndarray:
    """The gains in the layout of :func:`pid_step` (tilt in rad)."""
    return np.array([g.xy_p, g.z_p, g.xy_vel_p, g.z_vel_p, g.xy_vel_i, g.z_vel_i, g.xy_vel_d,
                     g.z_vel_d, g.xy_vel_max_m_s, g.z_vel_max_up_m_s, g.z_vel_max_dn_m_s,
                     math.radians(g.tilt_max_deg), g.thr_min, g.thr_max, g.thr_hover,
                     g.thr_xy_marg, g.veld_lp_hz])


@njit(cache=True)
def pid_step(gp, st, pos, vel, ref_pos, ref_vel, ref_acc, dt, g0, out):
    """One step of PX4's cascade (module docstring, steps 1-4), in place.

    Parameters
    ----------
    gp : ndarray (17,)
        Gains (:func:`pid_gain_vector`).
    st : ndarray (10,)
        State, updated: velocity integrator [m/s^2] (0:3), previous velocity (3:6), filtered
        velocity derivative (6:9), 1 when the previous velocity is set (9).
    pos, vel : ndarray (3,)
        Measured position [m] and velocity [m/s], ENU.
    ref_pos, ref_vel, ref_acc : ndarray (3,)
        Setpoint and feed-forwards [m], [m/s], [m/s^2].
    dt : float
        Time since the previous step [s] (0: nothing is integrated).
    g0 : float
        Gravity [m/s^2].
    out : ndarray (8,)
        Filled: normalized thrust vector (0:3), velocity setpoint (3:6), 1 if the tilt limit
        was active (6), 1 if the horizontal thrust was cut (7).
    """
    # velocity derivative, first-order low-pass (PX4 MPC_VELD_LP)
    if st[9] > 0.5 and dt > 0.0:
        fc = gp[_VELD_LP]
        alpha = 1.0 - math.exp(-2.0 * math.pi * fc * dt) if fc > 0.0 else 1.0
        for i in range(3):
            raw = (vel[i] - st[3 + i]) / dt
            st[6 + i] += alpha * (raw - st[6 + i])
    for i in range(3):
        st[3 + i] = vel[i]
    st[9] = 1.0

    # 1. position P, speed limits with priority to the position term
    kp = (gp[_KP_XY], gp[_KP_XY], gp[_KP_Z])
    vsp_pos = np.empty(3)
    for i in range(3):
        vsp_pos[i] = kp[i] * (ref_pos[i] - pos[i])
    vxy = constrain_xy(vsp_pos[:2], ref_vel[:2], gp[_VXY_MAX])
    vel_sp = np.empty(3)
    vel_sp[0], vel_sp[1] = vxy[0], vxy[1]
    vel_sp[2] = min(max(vsp_pos[2] + ref_vel[2], -gp[_VDN]), gp[_VUP])

    # 2. velocity PID (D on the measured acceleration) + acceleration feed-forward
    kvp = (gp[_KVP_XY], gp[_KVP_XY], gp[_KVP_Z])
    kvi = (gp[_KVI_XY], gp[_KVI_XY], gp[_KVI_Z])
    kvd = (gp[_KVD_XY], gp[_KVD_XY], gp[_KVD_Z])
    vel_err = np.empty(3)
    acc_sp = np.empty(3)
    for i in range(3):
        vel_err[i] = vel_sp[i] - vel[i]
        acc_sp[i] = ref_acc[i] + kvp[i] * vel_err[i] + st[i] - kvd[i] * st[6 + i]

    # 3. acceleration -> normalized thrust vector (hover thrust produces g)
    hover = gp[_THR_HOVER]
    n = math.sqrt(acc_sp[0] ** 2 + acc_sp[1] ** 2 + g0 * g0)
    bz = np.array([acc_sp[0] / n, acc_sp[1] / n, g0 / n])
    tilt_limited = math.acos(min(1.0, bz[2])) > gp[_TILT]
    if tilt_limited:
        bz = limit_tilt(bz, gp[_TILT])
    collective = (acc_sp[2] + g0) * (hover / g0) / bz[2]
    collective = max(collective, gp[_THR_MIN])
    thr = bz * collective

    # 4a. vertical anti-windup: no integration while saturated in the error's direction
    thr_min, thr_max = gp[_THR_MIN], gp[_THR_MAX]
    if (thr[2] <= thr_min and vel_err[2] <= 0.0) or (thr[2] >= thr_max and vel_err[2] >= 0.0):
        vel_err[2] = 0.0

    # 4b. vertical priority with a horizontal margin, total <= thr_max
    txy = math.hypot(thr[0], thr[1])
    alloc = min(txy, gp[_THR_XY_MARG])
    thr[2] = min(thr[2], math.sqrt(max(thr_max * thr_max - alloc * alloc, 0.0)))
    txy_max = math.sqrt(max(thr_max * thr_max - thr[2] * thr[2], 0.0))
    thrust_limited = txy > txy_max
    if thrust_limited:
        thr[0] *= txy_max / txy
        thr[1] *= txy_max / txy

    # 4c. horizontal tracking anti-windup (Rundqwist 1990), only while saturated
    ax_p, ay_p = thr[0] * (g0 / hover), thr[1] * (g0 / hover)
    if acc_sp[0] ** 2 + acc_sp[1] ** 2 > ax_p * ax_p + ay_p * ay_p:
        arw = 2.0 / kvp[0]
        vel_err[0] -= arw * (acc_sp[0] - ax_p)
        vel_err[1] -= arw * (acc_sp[1] - ay_p)
    for i in range(3):
        st[i] += vel_err[i] * kvi[i] * dt
    st[2] = min(abs(st[2]), g0) * (1.0 if st[2] >= 0.0 else -1.0)

    for i in range(3):
        out[i] = thr[i]
        out[3 + i] = vel_sp[i]
    out[6] = 1.0 if tilt_limited else 0.0
    out[7] = 1.0 if thrust_limited else 0.0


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
        self._gp = pid_gain_vector(g)
        # Newtons per unit of normalized thrust, from "hover thrust produces m g".
        self._n_per_norm = self.mass_kg * self.g_m_s2 / g.thr_hover
        self._st = np.zeros(10)
        self._out = np.zeros(8)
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
        return self._st[0:3].copy()

    @property
    def velocity_setpoint_enu_m_s(self) -> np.ndarray:
        """Velocity setpoint of the last update, after the speed limits [m/s]; a copy."""
        return self._out[3:6].copy()

    def reset(self, state: VehicleState, ref: Reference) -> None:
        """Zero the integrator and restart the velocity-derivative filter at ``state``."""
        self._st = np.zeros(10)
        if state.is_finite():
            self._st[3:6] = state.vel_enu_m_s
            self._st[9] = 1.0
        self._out = np.zeros(8)
        self._t_prev = state.t_s if np.isfinite(state.t_s) else None
        self._diag = Diagnostics()

    def update(self, t_s: float, state: VehicleState, ref: Reference) -> AttitudeThrustCommand:
        """One step of the cascade at time ``t_s`` [s].

        Returns an invalid (``valid=False``) but finite command, and leaves every internal state
        untouched, when the state or the reference is not finite (PX4 ``_inputValid``).
        """
        if not (_state_finite(t_s, state) and _ref_finite(ref)):
            return self._invalid(t_s, ref)
        g = self.gains
        dt = 0.0 if self._t_prev is None else max(float(t_s) - self._t_prev, 0.0)
        pid_step(self._gp, self._st, state.pos_enu_m, state.vel_enu_m_s, ref.pos_enu_m,
                 ref.vel_enu_m_s, ref.acc_enu_m_s2, dt, self.g_m_s2, self._out)
        self._t_prev = float(t_s)
        thr_sp = self._out[0:3]
        thr_norm = math.sqrt(float(thr_sp @ thr_sp))
        q = rotmat_to_quat(thrust_yaw_to_rotmat(thr_sp, ref.yaw_rad))
        # what the command produces, with the limits applied: F/m - g e3
        accel_cmd = thr_sp * (self.g_m_s2 / g.thr_hover) - self.g_m_s2 * _E3
        saturated = bool(
            self._out[6] > 0.5
            or self._out[7] > 0.5
            or thr_norm >= g.thr_max - 1e-12
            or thr_norm <= g.thr_min + 1e-12
        )
        self._diag = Diagnostics(
            err_pos_enu_m=state.pos_enu_m - ref.pos_enu_m,
            err_vel_enu_m_s=state.vel_enu_m_s - ref.vel_enu_m_s,
            accel_cmd_enu_m_s2=accel_cmd,
        )
        cmd = valid_command(t_s, q, thr_norm * self._n_per_norm, ref, accel_cmd, saturated)
        if not math.isfinite(cmd.thrust_n + float(cmd.q_wxyz.sum() + accel_cmd.sum())):
            return self._invalid(t_s, ref)  # cannot happen with finite inputs; never hand out NaN
        return cmd

    # ------------------------------------------------------------------ internals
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



__all__ = [
    "PX4_NAMES",
    "PidGains",
    "PidPositionController",
    "constrain_xy",
    "limit_tilt",
    "pid_gain_vector",
    "pid_step",
    "thrust_yaw_to_rotmat",
]
