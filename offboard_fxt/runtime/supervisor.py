"""Safety supervisor: pure checks called from the control loop on every tick.

It never sends anything itself (no background re-sender): it returns a verdict and the loop acts
on it, stopping the stream and commanding the dialect's hold or land.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from offboard_fxt import frames
from offboard_fxt.runtime.config import SafetyLimits
from offboard_fxt.types import AttitudeThrustCommand


@dataclass(frozen=True)
class Fault:
    """A reason to stop the controller.

    Attributes
    ----------
    kind : str
        ``stale``, ``geofence``, ``position_error``, ``exception`` or ``setpoint``.
    action : str
        ``hold`` (stop streaming, command hold) or ``hold_then_land``.
    message : str
        One line for the user and the log.
    """

    kind: str
    action: str
    message: str


def tilt_of(q_wxyz) -> float:
    """Tilt of an attitude: angle between body up and world up [rad]."""
    r22 = float(frames.quat_to_rotmat(np.asarray(q_wxyz, dtype=float))[2, 2])
    return math.acos(max(-1.0, min(1.0, r22)))


def limit_tilt(cmd: AttitudeThrustCommand, max_tilt_rad: float) -> tuple[AttitudeThrustCommand, bool]:
    """Saturate the commanded tilt, keeping its heading and the direction it leans.

    Parameters
    ----------
    cmd : AttitudeThrustCommand
        Controller output (FLU -> ENU).
    max_tilt_rad : float
        Largest allowed tilt [rad].

    Returns
    -------
    cmd : AttitudeThrustCommand
        The same command, or one tilted exactly ``max_tilt_rad`` with ``saturated=True``.
    saturated : bool
        Whether the limit was active.
    """
    R = frames.quat_to_rotmat(frames.quat_normalize(cmd.q_wxyz))
    z_b = R[:, 2]
    if math.acos(max(-1.0, min(1.0, float(z_b[2])))) <= max_tilt_rad:
        return cmd, False
    h = z_b[:2]
    hn = float(np.linalg.norm(h))
    h = h / hn if hn > 1e-9 else np.array([1.0, 0.0])
    z_new = np.array([h[0] * math.sin(max_tilt_rad), h[1] * math.sin(max_tilt_rad), math.cos(max_tilt_rad)])
    # keep the commanded heading: project the body x axis on the new horizontal plane
    x_c = R[:, 0] - np.dot(R[:, 0], z_new) * z_new
    if np.linalg.norm(x_c) < 1e-6:
        x_c = np.cross(R[:, 1], z_new)
    x_c = x_c / np.linalg.norm(x_c)
    y_c = np.cross(z_new, x_c)
    q = frames.rotmat_to_quat(np.column_stack([x_c, y_c, z_new]))
    return (
        AttitudeThrustCommand(
            t_s=cmd.t_s,
            q_wxyz=q,
            thrust_n=cmd.thrust_n,
            body_rate_flu_rad_s=cmd.body_rate_flu_rad_s,
            accel_cmd_enu_m_s2=cmd.accel_cmd_enu_m_s2,
            valid=cmd.valid,
            saturated=True,
        ),
        True,
    )


class Supervisor:
    """Checks the state, its age and the tracking error against :class:`SafetyLimits`.

    Parameters
    ----------
    limits : SafetyLimits
        The mission's limits.
    """

    def __init__(self, limits: SafetyLimits) -> None:
        self.limits = limits
        self.saturations = 0

    def state_age_s(
        self, state_t_s: float, newest_vehicle_s: float, recv_wall_s: float, now_wall_s: float,
        speed: float,
    ) -> float:
        """Age of the newest state [vehicle s]: the larger of the vehicle-time and wall-time ages.

        Parameters
        ----------
        state_t_s : float
            Vehicle time of the newest state [s].
        newest_vehicle_s : float
            Newest vehicle timestamp on any message [s] (the position stream can stop while
            attitude still flows).
        recv_wall_s, now_wall_s : float
            Wall time the state arrived and wall time now [s].
        speed : float
            Vehicle seconds per wall second.
        """
        by_vehicle = newest_vehicle_s - state_t_s if math.isfinite(newest_vehicle_s) else 0.0
        by_wall = (now_wall_s - recv_wall_s) * max(speed, 1.0)
        return max(by_vehicle, by_wall, 0.0)

    def check_age(self, age_s: float) -> Fault | None:
        """Fault when the state is older than the telemetry timeout."""
        if age_s > self.limits.telemetry_timeout_s:
            return Fault(
                "stale", "hold",
                f"telemetry {age_s:.2f} s old (limit {self.limits.telemetry_timeout_s:g} s)",
            )
        return None

    def check_state(self, pos_rel_enu_m, err_pos_enu_m) -> Fault | None:
        """Geofence (relative to the arming position) and the position-error abort limit."""
        fence = self.limits.geofence
        if fence is not None and not fence.contains(pos_rel_enu_m):
            p = ", ".join(f"{v:.2f}" for v in pos_rel_enu_m)
            return Fault("geofence", "hold_then_land", f"geofence breached at ({p}) m")
        e = float(np.linalg.norm(err_pos_enu_m))
        if e > self.limits.max_pos_error_m:
            return Fault(
                "position_error", "hold",
                f"position error {e:.2f} m beyond the abort limit {self.limits.max_pos_error_m:g} m",
            )
        return None

    def saturate(self, cmd: AttitudeThrustCommand) -> AttitudeThrustCommand:
        """Apply the tilt limit; count saturated ticks."""
        out, sat = limit_tilt(cmd, self.limits.max_tilt_rad)
        if sat or cmd.saturated:
            self.saturations += 1
        return out
