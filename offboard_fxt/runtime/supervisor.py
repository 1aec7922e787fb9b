"""Safety supervisor: pure checks called from the control loop on every tick.

It never sends anything itself (no background re-sender) and never reshapes a command (the limits
are applied once, in the control step): it returns a verdict and the loop acts on it, stopping the
stream and commanding the dialect's hold or land.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from offboard_fxt import frames
from offboard_fxt.runtime.config import SafetyLimits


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


TILT_CHECK_TOL_RAD = 1e-6
"""Rounding allowance of the tilt check [rad]: the limit is applied in eq (3) in double precision
and the attitude then goes through a quaternion; anything beyond this is a real violation."""


def tilt_of(q_wxyz) -> float:
    """Tilt of an attitude: angle between body up and world up [rad]."""
    r22 = float(frames.quat_to_rotmat(np.asarray(q_wxyz, dtype=float))[2, 2])
    return math.acos(max(-1.0, min(1.0, r22)))


class Supervisor:
    """Checks the state, its age and the tracking error against :class:`SafetyLimits`.

    Parameters
    ----------
    limits : SafetyLimits
        The mission's limits.
    """

    def __init__(self, limits: SafetyLimits) -> None:
        self.limits = limits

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

    def check_state(self, pos_rel_enu_m, err_pos_enu_m, landing: bool = False) -> Fault | None:
        """Geofence (relative to the arming position) and the position-error abort limit.

        Parameters
        ----------
        pos_rel_enu_m : array_like (3,)
            Estimated position relative to the arming position [m].
        err_pos_enu_m : array_like (3,)
            Position error against the reference [m].
        landing : bool
            In a land segment: the fence's floor is not checked, since the descent goes on
            below the estimated ground until the real one stops it (the estimated height
            wanders from the truth by up to 0.8 m on PX4 SIH), and the ground is the floor.
        """
        fence = self.limits.geofence
        if fence is not None and landing and pos_rel_enu_m[2] < getattr(fence, "floor_m", -math.inf):
            pos_rel_enu_m = (pos_rel_enu_m[0], pos_rel_enu_m[1], fence.floor_m)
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

    def check_command(self, q_wxyz, thrust_norm: float | None = None) -> Fault | None:
        """Fault when the commanded attitude tilts beyond the limit (the limits failed).

        The tilt is limited once, in the controller's eq (3) (total tilt, vertical thrust kept);
        this check never changes the command, it stops the flight if that limit did not hold.

        Parameters
        ----------
        q_wxyz : array_like (4,)
            Commanded attitude, body FLU -> world ENU.
        thrust_norm : float, optional
            Normalized thrust about to be sent (checked to be finite and in [0, 1]).
        """
        tilt = tilt_of(q_wxyz)
        if not tilt <= self.limits.max_tilt_rad + TILT_CHECK_TOL_RAD:
            return Fault("setpoint", "hold",
                         f"commanded tilt {math.degrees(tilt):.2f} deg beyond the limit "
                         f"{math.degrees(self.limits.max_tilt_rad):g} deg")
        if thrust_norm is not None and not 0.0 <= thrust_norm <= 1.0:
            return Fault("setpoint", "hold", f"normalized thrust {thrust_norm!r} outside [0, 1]")
        return None
