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

Guards, as for every controller here: ``b3d`` is tilt-limited and the thrust is clipped into
``[thrust_min_n, thrust_max_n]``; either sets ``saturated``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from offboard_fxt.control.base import Diagnostics
from offboard_fxt.control.baselines._params import FieldSpec, load_params, params_schema
from offboard_fxt.control.baselines.pid import limit_tilt
from offboard_fxt.frames import quat_to_rotmat, rotmat_to_quat
from offboard_fxt.types import AttitudeThrustCommand, Reference, VehicleState

_E3 = np.array([0.0, 0.0, 1.0])

GEOMETRIC_SCHEMA: dict[str, FieldSpec] = {
    "kx_s2": FieldSpec("1/s^2", 0.0, 1000.0, 16.0, "position gain per unit mass (Lee 2010: 16)"),
    "kv_s": FieldSpec("1/s", 0.0, 200.0, 5.6, "velocity gain per unit mass (Lee 2010: 5.6)"),
    "use_observer": FieldSpec("bool", 0, 1, False, "feed the observer's estimate forward"),
    "project_thrust": FieldSpec(
        "bool", 0, 1, True, "thrust = F_d . R e3 (Lee) instead of ||F_d||"
    ),
    "tilt_max_deg": FieldSpec("deg", 1.0, 89.0, 35.0, "tilt limit of b3d (control-law.md s.3)"),
    "thrust_min_n": FieldSpec("N", 0.0, 1000.0, 0.0, "collective thrust floor"),
    "thrust_max_n": FieldSpec("N", 0.0, 1000.0, 80.0, "collective thrust ceiling"),
}


@dataclass(frozen=True)
class GeometricGains:
    """Gains and guards of the geometric controller.

    Attributes
    ----------
    kx_s2 : float
        Position gain per unit mass ``k_x / m`` [1/s^2] (Lee 2010: 16).
    kv_s : float
        Velocity gain per unit mass ``k_v / m`` [1/s] (Lee 2010: 5.6).
    use_observer : bool
        Subtract ``m dhat`` from the desired force (needs an observer).
    project_thrust : bool
        Lee's ``f = F_d . R e3`` (True) or the magnitude ``||F_d||`` (False).
    tilt_max_deg : float
        Largest tilt of ``b3d`` [deg] (35, the guard of control-law.md section 3).
    thrust_min_n, thrust_max_n : float
        Collective thrust range [N].
    """

    kx_s2: float = 16.0
    kv_s: float = 5.6
    use_observer: bool = False
    project_thrust: bool = True
    tilt_max_deg: float = 35.0
    thrust_min_n: float = 0.0
    thrust_max_n: float = 80.0

    def __post_init__(self) -> None:
        params_schema(self, GEOMETRIC_SCHEMA)
        if self.thrust_min_n >= self.thrust_max_n:
            raise ValueError(
                f"thrust_min_n ({self.thrust_min_n}) must be below thrust_max_n ({self.thrust_max_n})"
            )

    @classmethod
    def from_mapping(cls, data: dict[str, Any] | None, file: str = "<gains>") -> GeometricGains:
        """Build from a mapping, validating names, types and ranges (ConfigError on failure)."""
        return load_params(cls, GEOMETRIC_SCHEMA, data, file)


def desired_rotation(b3d: np.ndarray, yaw_rad: float) -> np.ndarray:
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
    b2 = np.cross(b3d, b1c)
    n2 = float(np.linalg.norm(b2))
    if n2 < 1e-9:  # b3d horizontal along b1c: any b2 orthogonal to b3d keeps R_d a rotation
        b2 = np.cross(b3d, np.array([0.0, 0.0, 1.0]))
        n2 = float(np.linalg.norm(b2))
    b2 = b2 / n2
    b1 = np.cross(b2, b3d)
    return np.column_stack([b1, b2, b3d])


class GeometricPositionController:
    """Position part of Lee, Leok and McClamroch's SE(3) controller (see the module docstring).

    Parameters
    ----------
    mass_kg : float
        Vehicle mass ``m`` [kg].
    g_m_s2 : float
        Gravity [m/s^2].
    gains : GeometricGains, optional
        Gains (Lee's defaults).
    observer : optional
        The shared disturbance observer (``offboard_fxt.control.observer``); required when
        ``gains.use_observer`` is True, updated on every call when given.
    limits : optional
        The core's guard limits; when given, its tilt limit and thrust range override the gains'.
    """

    name = "geometric"

    def __init__(
        self,
        *,
        mass_kg: float,
        g_m_s2: float,
        gains: GeometricGains | None = None,
        observer: Any = None,
        limits: Any = None,
    ) -> None:
        self.mass_kg = float(mass_kg)
        self.g_m_s2 = float(g_m_s2)
        self.gains = gains if gains is not None else GeometricGains()
        if self.gains.use_observer and observer is None:
            raise ValueError("geometric with use_observer=True needs an observer")
        self.observer = observer
        self._tilt_max_rad = math.radians(self.gains.tilt_max_deg)
        self._thrust_min_n = self.gains.thrust_min_n
        self._thrust_max_n = self.gains.thrust_max_n
        if limits is not None:
            self._apply_limits(limits)
        self._last_thrust_n = self.mass_kg * self.g_m_s2
        self._diag = Diagnostics()

    def _apply_limits(self, limits: Any) -> None:
        tilt = getattr(limits, "tilt_max_rad", None)
        if tilt is None and getattr(limits, "tilt_max_deg", None) is not None:
            tilt = math.radians(limits.tilt_max_deg)
        if tilt is not None:
            self._tilt_max_rad = float(tilt)
        for attr, dest in (("thrust_min_n", "_thrust_min_n"), ("thrust_max_n", "_thrust_max_n")):
            v = getattr(limits, attr, None)
            if v is not None:
                setattr(self, dest, float(v))

    @property
    def diagnostics(self) -> Diagnostics:
        """Diagnostics of the last update (sliding: zeros; dhat: the estimate when used)."""
        return self._diag

    @property
    def tilt_max_rad(self) -> float:
        """Active tilt limit of ``b3d`` [rad]."""
        return self._tilt_max_rad

    @property
    def thrust_range_n(self) -> tuple[float, float]:
        """Active collective thrust range [N]."""
        return self._thrust_min_n, self._thrust_max_n

    def reset(self, state: VehicleState, ref: Reference) -> None:
        """Restart the observer (if any) at ``state``; hover thrust as the last applied thrust."""
        self._last_thrust_n = self.mass_kg * self.g_m_s2
        if self.observer is not None:
            _observer_reset(self.observer, state)
        self._diag = Diagnostics()

    def update(self, t_s: float, state: VehicleState, ref: Reference) -> AttitudeThrustCommand:
        """Desired attitude and thrust at ``t_s`` [s]; invalid (finite) on non-finite input."""
        if not (math.isfinite(t_s) and state.is_finite() and _ref_finite(ref)):
            return self._invalid(t_s, ref)
        m, g0 = self.mass_kg, self.g_m_s2
        R = quat_to_rotmat(state.q_wxyz)
        dhat = np.zeros(3)
        if self.observer is not None:
            applied = (self._last_thrust_n / m) * R[:, 2] - g0 * _E3
            dhat = _observer_update(self.observer, t_s, state, applied)
        ex = state.pos_enu_m - ref.pos_enu_m
        ev = state.vel_enu_m_s - ref.vel_enu_m_s
        k = self.gains
        force = m * (-k.kx_s2 * ex - k.kv_s * ev + g0 * _E3 + ref.acc_enu_m_s2)
        if k.use_observer:
            force = force - m * dhat
        saturated = False
        nf = float(np.linalg.norm(force))
        if nf < 1e-9 or force[2] <= 0.0:
            # no upward force asked (free fall or below): keep level, thrust at the floor
            b3d = _E3.copy()
            saturated = True
        else:
            b3d = force / nf
            if math.acos(min(1.0, float(b3d[2]))) > self._tilt_max_rad:
                b3d = limit_tilt(b3d, self._tilt_max_rad)
                saturated = True
        thrust = float(force @ R[:, 2]) if k.project_thrust else nf
        lo, hi = self._thrust_min_n, self._thrust_max_n
        if thrust < lo or thrust > hi:
            thrust = min(max(thrust, lo), hi)
            saturated = True
        self._last_thrust_n = thrust
        q = rotmat_to_quat(desired_rotation(b3d, ref.yaw_rad))
        accel_cmd = force / m - g0 * _E3
        self._diag = Diagnostics(
            err_pos_enu_m=ex,
            err_vel_enu_m_s=ev,
            dhat_enu_m_s2=dhat,
            accel_cmd_enu_m_s2=accel_cmd,
        )
        cmd = AttitudeThrustCommand(
            t_s=t_s,
            q_wxyz=q,
            thrust_n=thrust,
            body_rate_flu_rad_s=np.array([0.0, 0.0, ref.yaw_rate_rad_s]),
            accel_cmd_enu_m_s2=accel_cmd,
            valid=True,
            saturated=saturated,
        )
        if not cmd.is_finite():
            return self._invalid(t_s, ref)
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


def _ref_finite(ref: Reference) -> bool:
    return bool(
        np.all(np.isfinite(ref.pos_enu_m))
        and np.all(np.isfinite(ref.vel_enu_m_s))
        and np.all(np.isfinite(ref.acc_enu_m_s2))
        and math.isfinite(ref.yaw_rad)
        and math.isfinite(ref.yaw_rate_rad_s)
    )


def _observer_reset(observer: Any, state: VehicleState) -> None:
    observer.reset(state.t_s, np.asarray(state.vel_enu_m_s, dtype=float))


def _observer_update(observer: Any, t_s: float, state: VehicleState, applied: np.ndarray):
    return np.asarray(observer.update(t_s, np.asarray(state.vel_enu_m_s), applied), dtype=float)[:3]


__all__ = ["GEOMETRIC_SCHEMA", "GeometricGains", "GeometricPositionController", "desired_rotation"]
