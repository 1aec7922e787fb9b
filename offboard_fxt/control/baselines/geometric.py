"""Geometric tracking controller on SE(3), position part (Lee, Leok and McClamroch 2010).

T. Lee, M. Leok, N. H. McClamroch, "Geometric tracking control of a quadrotor UAV on SE(3)",
IEEE CDC 2010, eqs. (15)-(16) and the desired-attitude construction of Section III-A. The paper
writes the world z axis down (``e3`` along gravity) and the thrust along ``-R e3``:

    f   = -(-k_x e_x - k_v e_v - m g e3 + m xdd_d) . R e3
    b3d = -(-k_x e_x - k_v e_v - m g e3 + m xdd_d) / || ... ||

In the internal ENU frame (z up, thrust along ``+R e3``) the same law reads

    F_d = -k_x e_x - k_v e_v + m g e3 + m a_d  [- m dhat]       (desired total force, N)
    f   = F_d . R e3                                            (collective thrust, N)
    b3d = F_d / ||F_d||,  b2d = b3d x b1c / ||b3d x b1c||,  b1d = b2d x b3d,
    b1c = (cos psi_d, sin psi_d, 0)                             (heading direction)

with ``e_x = p - p_d`` and ``e_v = v - v_d``. The bracketed term is the optional feed-forward of
the shared disturbance observer's estimate (control-law.md section 7; gains ``use_observer``),
which cancels the matched disturbance ``d`` of eq. (1). Gains are per unit mass
(``k_x = m kx_s2``, ``k_v = m kv_s``); the defaults are Lee's simulation gains
(``k_x = 16 m``, ``k_v = 5.6 m``).

Guards, the shared :class:`~offboard_fxt.control.config.Limits` of eq. (3): the vertical force is
kept at least ``m g (1 + uz_min_factor)``, ``b3d`` is tilt-limited, and the thrust is clipped
into ``[thrust_min_n, thrust_max_n]``; each sets ``saturated``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from offboard_fxt._jit import njit
from offboard_fxt.control.base import Diagnostics, applied_accel_enu_m_s2, valid_command
from offboard_fxt.control.base import ref_finite as _ref_finite
from offboard_fxt.control.base import state_finite as _state_finite
from offboard_fxt.control.baselines.pid import limit_tilt
from offboard_fxt.control.config import Limits, flag_field, gain_field, validate_fields
from offboard_fxt.control.observer import AdaptiveObserver
from offboard_fxt.frames import quat_to_rotmat, rotmat_to_quat
from offboard_fxt.types import AttitudeThrustCommand, Reference, VehicleState

_E3 = np.array([0.0, 0.0, 1.0])


@dataclass(frozen=True)
class GeometricGains:
    """Gains of the geometric controller (defaults: Lee, Leok and McClamroch 2010, Section V).

    Attributes
    ----------
    kx_s2 : float
        Position gain per unit mass ``k_x / m`` [1/s^2] (Lee 2010: 16).
    kv_s : float
        Velocity gain per unit mass ``k_v / m`` [1/s] (Lee 2010: 5.6).
    use_observer : bool
        Subtract ``m dhat`` (the shared observer's estimate) from the desired force.
    project_thrust : bool
        Lee's ``f = F_d . R e3`` (True) or the magnitude ``||F_d||`` (False).
    """

    kx_s2: float = gain_field(16.0, "1/s^2", "Position gain per unit mass k_x/m (Lee 2010: 16).",
                              min=0.0, max=1000.0, min_inclusive=False)
    kv_s: float = gain_field(5.6, "1/s", "Velocity gain per unit mass k_v/m (Lee 2010: 5.6).",
                             min=0.0, max=200.0, min_inclusive=False)
    use_observer: bool = flag_field(
        False, "Subtract m dhat (the shared observer's estimate) from the desired force.")
    project_thrust: bool = flag_field(
        True, "Lee's f = F_d . R e3 (true) or the magnitude ||F_d|| (false).")

    def __post_init__(self) -> None:
        validate_fields(self)


@njit(cache=True)
def _cross(a, b):
    return np.array([a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2],
                     a[0] * b[1] - a[1] * b[0]])


@njit(cache=True)
def desired_rotation(b3d, yaw_rad):
    """Lee's desired attitude ``R_d = [b2d x b3d, b2d, b3d]`` from ``b3d`` and the heading.

    Parameters
    ----------
    b3d : ndarray (3,)
        Desired body z axis in ENU (unit).
    yaw_rad : float
        Desired ENU yaw [rad], giving ``b1c = (cos, sin, 0)``.

    Returns
    -------
    ndarray (3, 3)
        Rotation body FLU -> world ENU.
    """
    b1c = np.array([math.cos(yaw_rad), math.sin(yaw_rad), 0.0])
    b2 = _cross(b3d, b1c)
    n2 = math.sqrt(b2[0] ** 2 + b2[1] ** 2 + b2[2] ** 2)
    if n2 < 1e-9:  # b3d horizontal along b1c: any b2 orthogonal to b3d keeps R_d a rotation
        b2 = _cross(b3d, np.array([0.0, 0.0, 1.0]))
        n2 = math.sqrt(b2[0] ** 2 + b2[1] ** 2 + b2[2] ** 2)
    b2 = b2 / n2
    R = np.empty((3, 3))
    R[:, 0] = _cross(b2, b3d)
    R[:, 1] = b2
    R[:, 2] = b3d
    return R


@njit(cache=True)
def geometric_force(m, g0, kx, kv, ex, ev, acc_ref, dhat, use_obs, project, zb_now, uz_min_factor,
                    tilt_max, thrust_lo, thrust_hi, yaw, R_out, out):
    """Desired force, guards, ``R_d`` and thrust of the law in the module docstring, in place.

    Parameters
    ----------
    m, g0 : float
        Mass [kg] and gravity [m/s^2].
    kx, kv : float
        Gains per unit mass [1/s^2], [1/s].
    ex, ev, acc_ref, dhat : ndarray (3,)
        Position error [m], velocity error [m/s], reference acceleration and disturbance estimate
        [m/s^2], ENU.
    use_obs, project : bool
        Feed ``dhat`` forward; project the thrust on the current body axis ``zb_now``.
    zb_now : ndarray (3,)
        Current body z axis in ENU.
    uz_min_factor, tilt_max, thrust_lo, thrust_hi : float
        Guards (vertical force >= m g (1 + uz_min_factor), tilt [rad], thrust range [N]).
    yaw : float
        Desired yaw [rad].
    R_out : ndarray (3, 3)
        Filled with ``R_d``.
    out : ndarray (5,)
        Filled: thrust [N] (0), commanded acceleration ``F/m - g e3`` (1:4), 1 if saturated (4).
    """
    f = np.empty(3)
    for i in range(3):
        f[i] = m * (-kx * ex[i] - kv * ev[i] + acc_ref[i] - (dhat[i] if use_obs else 0.0))
    f[2] += m * g0
    sat = False
    fz_min = m * g0 * (1.0 + uz_min_factor)
    if f[2] < fz_min:
        f[2] = fz_min
        sat = True
    nf = math.sqrt(f[0] ** 2 + f[1] ** 2 + f[2] ** 2)
    b3d = f / nf
    if math.acos(min(1.0, b3d[2])) > tilt_max:
        b3d = limit_tilt(b3d, tilt_max)
        sat = True
    thrust = f[0] * zb_now[0] + f[1] * zb_now[1] + f[2] * zb_now[2] if project else nf
    if thrust < thrust_lo or thrust > thrust_hi:
        thrust = min(max(thrust, thrust_lo), thrust_hi)
        sat = True
    R_out[:, :] = desired_rotation(b3d, yaw)
    out[0] = thrust
    out[1] = f[0] / m
    out[2] = f[1] / m
    out[3] = f[2] / m - g0
    out[4] = 1.0 if sat else 0.0


class GeometricPositionController:
    """Position part of Lee, Leok and McClamroch's SE(3) controller (see the module docstring).

    Parameters
    ----------
    mass_kg : float
        Vehicle mass ``m`` [kg].
    g_m_s2 : float
        Gravity [m/s^2].
    gains : GeometricGains, optional
        Gains (Lee's defaults, no observer feed-forward).
    observer : AdaptiveObserver, optional
        The shared 3-channel disturbance observer (control-law.md section 7). Updated on every
        call when given (its estimate is logged in the diagnostics); fed forward only when
        ``gains.use_observer``, which requires it.
    limits : Limits, optional
        Guards (defaults of control-law.md section 3): ``max_tilt_rad`` bounds the tilt of
        ``b3d`` (the total tilt: the geometric law has no separate roll/pitch), ``uz_min_factor``
        keeps the vertical force at least ``m g (1 + uz_min_factor)``, and the thrust is clipped
        into ``[thrust_min_n, thrust_max_n]``.
    """

    name = "geometric"
    def __init__(
        self,
        *,
        mass_kg: float,
        g_m_s2: float,
        gains: GeometricGains | None = None,
        observer: AdaptiveObserver | None = None,
        limits: Limits | None = None,
    ) -> None:
        if not (mass_kg > 0 and math.isfinite(mass_kg)):
            raise ValueError(f"mass_kg must be positive, got {mass_kg!r}")
        self.mass_kg = float(mass_kg)
        self.g_m_s2 = float(g_m_s2)
        self.gains = gains if gains is not None else GeometricGains()
        if not isinstance(self.gains, GeometricGains):
            raise TypeError(f"geometric expects GeometricGains, got {type(gains).__name__}")
        if self.gains.use_observer and observer is None:
            raise ValueError("geometric with use_observer=True needs an observer")
        self.observer = observer
        self.limits = limits if limits is not None else Limits()
        tmax = self.limits.thrust_max_n
        self._thrust_range = (self.limits.thrust_min_n, math.inf if tmax is None else tmax)
        self._t_prev: float | None = None
        self._thrust_prev_n = self.mass_kg * self.g_m_s2
        self._zb_prev = _E3.copy()
        self._R = np.eye(3)
        self._out = np.zeros(5)
        self._diag = Diagnostics()

    @property
    def diagnostics(self) -> Diagnostics:
        """Diagnostics of the last update (no sliding variable: zeros)."""
        return self._diag

    def reset(self, state: VehicleState, ref: Reference) -> None:
        """Restart the observer (if any) at ``state``; the thrust assumed applied so far is m g."""
        self._t_prev = state.t_s
        self._thrust_prev_n = self.mass_kg * self.g_m_s2
        self._zb_prev = quat_to_rotmat(state.q_wxyz)[:, 2].copy()
        if self.observer is not None:
            self.observer.reset(state.vel_enu_m_s)
        self._diag = Diagnostics()

    def update(self, t_s: float, state: VehicleState, ref: Reference) -> AttitudeThrustCommand:
        """Desired attitude and thrust at ``t_s`` [s].

        Returns
        -------
        AttitudeThrustCommand
            ``valid`` False (finite, level, hover thrust) on non-finite input; ``saturated``
            when a guard (tilt, vertical force, thrust range) was active.
        """
        if not (_state_finite(t_s, state) and _ref_finite(ref)):
            return self._invalid(t_s, ref)
        if self._t_prev is None:
            self.reset(state, ref)
        m, g0 = self.mass_kg, self.g_m_s2
        zb_now = quat_to_rotmat(state.q_wxyz)[:, 2]
        dt = max(0.0, state.t_s - self._t_prev)
        dhat = np.zeros(3)
        if self.observer is not None:
            # same applied-acceleration model as the sliding-mode laws: previous thrust along
            # the body z axis averaged over the interval
            applied = applied_accel_enu_m_s2(self._thrust_prev_n, m, g0, zb_now, self._zb_prev)
            dhat = np.asarray(self.observer.update(dt, state.vel_enu_m_s, applied), dtype=float)
        ex = state.pos_enu_m - ref.pos_enu_m
        ev = state.vel_enu_m_s - ref.vel_enu_m_s
        k = self.gains
        lo, hi = self._thrust_range
        geometric_force(m, g0, k.kx_s2, k.kv_s, ex, ev, ref.acc_enu_m_s2, dhat, k.use_observer,
                        k.project_thrust, zb_now, self.limits.uz_min_factor,
                        self.limits.max_tilt_rad, lo, hi, ref.yaw_rad, self._R, self._out)
        thrust = float(self._out[0])
        accel_cmd = self._out[1:4].copy()
        saturated = bool(self._out[4] > 0.5)
        q = rotmat_to_quat(self._R)
        cmd = valid_command(t_s, q, thrust, ref, accel_cmd, saturated)
        if not math.isfinite(cmd.thrust_n + float(cmd.q_wxyz.sum() + accel_cmd.sum())):
            return self._invalid(t_s, ref)  # cannot happen with finite inputs; never hand out NaN
        self._t_prev = state.t_s
        self._zb_prev = zb_now.copy()
        self._thrust_prev_n = thrust
        self._diag = Diagnostics(
            err_pos_enu_m=ex,
            err_vel_enu_m_s=ev,
            dhat_enu_m_s2=dhat,
            accel_cmd_enu_m_s2=accel_cmd,
        )
        return cmd

    def _invalid(self, t_s: float, ref: Reference) -> AttitudeThrustCommand:
        yaw = ref.yaw_rad if math.isfinite(ref.yaw_rad) else 0.0
        q = rotmat_to_quat(desired_rotation(_E3, yaw))
        self._diag = Diagnostics()
        return AttitudeThrustCommand(
            t_s=float(t_s) if math.isfinite(t_s) else 0.0,
            q_wxyz=q,
            thrust_n=self.mass_kg * self.g_m_s2,
            valid=False,
        )



__all__ = ["GeometricGains", "GeometricPositionController", "desired_rotation", "geometric_force"]
