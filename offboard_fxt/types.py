"""Shared vocabulary: vehicle state, reference and command.

Internal convention (see ``docs/architecture.md``): world frame ENU (x east, y north, z up),
body frame FLU (x forward, y left, z up), quaternions Hamilton scalar-first ``(w, x, y, z)``
rotating body vectors into the world frame. SI units everywhere.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


def _vec3(x) -> np.ndarray:
    a = np.asarray(x, dtype=float).reshape(3)
    a.setflags(write=False)
    return a


def _vec4(x) -> np.ndarray:
    a = np.asarray(x, dtype=float).reshape(4)
    a.setflags(write=False)
    return a


@dataclass(frozen=True)
class VehicleState:
    """Estimated vehicle state in the internal frame.

    Attributes
    ----------
    t_s : float
        Vehicle time of the sample [s] (from the vehicle's own clock, not the wall clock).
    pos_enu_m : ndarray (3,)
        Position in the local ENU world frame [m].
    vel_enu_m_s : ndarray (3,)
        Velocity in the local ENU world frame [m/s].
    q_wxyz : ndarray (4,)
        Attitude quaternion, body FLU -> world ENU, scalar first.
    omega_flu_rad_s : ndarray (3,)
        Body angular rate in FLU [rad/s].
    """

    t_s: float
    pos_enu_m: np.ndarray
    vel_enu_m_s: np.ndarray
    q_wxyz: np.ndarray = field(default_factory=lambda: np.array([1.0, 0.0, 0.0, 0.0]))
    omega_flu_rad_s: np.ndarray = field(default_factory=lambda: np.zeros(3))

    def __post_init__(self) -> None:
        object.__setattr__(self, "t_s", float(self.t_s))
        object.__setattr__(self, "pos_enu_m", _vec3(self.pos_enu_m))
        object.__setattr__(self, "vel_enu_m_s", _vec3(self.vel_enu_m_s))
        object.__setattr__(self, "q_wxyz", _vec4(self.q_wxyz))
        object.__setattr__(self, "omega_flu_rad_s", _vec3(self.omega_flu_rad_s))

    def is_finite(self) -> bool:
        """Return True when every field is finite."""
        return bool(
            np.isfinite(self.t_s)
            and np.all(np.isfinite(self.pos_enu_m))
            and np.all(np.isfinite(self.vel_enu_m_s))
            and np.all(np.isfinite(self.q_wxyz))
            and np.all(np.isfinite(self.omega_flu_rad_s))
        )


@dataclass(frozen=True)
class Reference:
    """Desired trajectory sample, world ENU.

    Attributes
    ----------
    t_s : float
        Time of the sample [s]: a label for logs and plots; the controllers track the reference
        they are handed as it is (sample it at the time the command acts) and do not read it.
    pos_enu_m, vel_enu_m_s, acc_enu_m_s2 : ndarray (3,)
        Desired position [m], velocity [m/s] and acceleration [m/s^2].
    yaw_rad : float
        Desired yaw, ENU convention (0 = facing east, positive counter-clockwise) [rad].
    yaw_rate_rad_s, yaw_acc_rad_s2 : float
        Its first and second derivatives [rad/s], [rad/s^2].
    jerk_enu_m_s3 : ndarray (3,)
        Desired jerk [m/s^3] (zero where the trajectory does not provide it).
    """

    t_s: float
    pos_enu_m: np.ndarray
    vel_enu_m_s: np.ndarray = field(default_factory=lambda: np.zeros(3))
    acc_enu_m_s2: np.ndarray = field(default_factory=lambda: np.zeros(3))
    yaw_rad: float = 0.0
    yaw_rate_rad_s: float = 0.0
    yaw_acc_rad_s2: float = 0.0
    jerk_enu_m_s3: np.ndarray = field(default_factory=lambda: np.zeros(3))

    def __post_init__(self) -> None:
        object.__setattr__(self, "t_s", float(self.t_s))
        for name in ("pos_enu_m", "vel_enu_m_s", "acc_enu_m_s2", "jerk_enu_m_s3"):
            object.__setattr__(self, name, _vec3(getattr(self, name)))
        for name in ("yaw_rad", "yaw_rate_rad_s", "yaw_acc_rad_s2"):
            object.__setattr__(self, name, float(getattr(self, name)))


@dataclass(frozen=True)
class AttitudeThrustCommand:
    """Output of a position controller: desired attitude and collective thrust.

    Attributes
    ----------
    t_s : float
        Time the command was computed for [s].
    q_wxyz : ndarray (4,)
        Desired attitude, body FLU -> world ENU.
    thrust_n : float
        Desired collective thrust along body +z [N] (>= 0).
    body_rate_flu_rad_s : ndarray (3,)
        Optional body-rate feed-forward [rad/s] (zeros when not provided).
    accel_cmd_enu_m_s2 : ndarray (3,)
        The virtual control U of control-law.md eq (3) [m/s^2], for logging.
    valid : bool
        False when the controller could not produce a flyable output (never fly it).
    saturated : bool
        True when a tilt or thrust guard was active on this step.
    """

    t_s: float
    q_wxyz: np.ndarray
    thrust_n: float
    body_rate_flu_rad_s: np.ndarray = field(default_factory=lambda: np.zeros(3))
    accel_cmd_enu_m_s2: np.ndarray = field(default_factory=lambda: np.zeros(3))
    valid: bool = True
    saturated: bool = False

    def __post_init__(self) -> None:
        object.__setattr__(self, "t_s", float(self.t_s))
        object.__setattr__(self, "q_wxyz", _vec4(self.q_wxyz))
        object.__setattr__(self, "thrust_n", float(self.thrust_n))
        object.__setattr__(self, "body_rate_flu_rad_s", _vec3(self.body_rate_flu_rad_s))
        object.__setattr__(self, "accel_cmd_enu_m_s2", _vec3(self.accel_cmd_enu_m_s2))

    def is_finite(self) -> bool:
        """Return True when every numeric field is finite."""
        return bool(
            np.isfinite(self.thrust_n)
            and np.all(np.isfinite(self.q_wxyz))
            and np.all(np.isfinite(self.body_rate_flu_rad_s))
            and np.all(np.isfinite(self.accel_cmd_enu_m_s2))
        )
