"""The interface every position controller shares (FxT, FT, SMC, the ablations, PID, geometric).

A controller is a pure object: no sockets, clocks, threads or prints. The disturbance observer
is handed in at construction (methods that use one), never built inside.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Protocol, runtime_checkable

import numpy as np

from offboard_fxt.types import AttitudeThrustCommand, Reference, VehicleState


@dataclass(frozen=True)
class Diagnostics:
    """What a position controller computed on its last update, for logs and plots.

    Attributes
    ----------
    err_pos_enu_m : ndarray (3,)
        Position error ``e = p - p_d`` [m].
    err_vel_enu_m_s : ndarray (3,)
        Velocity error ``e'`` [m/s].
    sliding : ndarray (3,)
        Sliding variable per axis (units of the surface; zeros for methods without one).
    dhat_enu_m_s2 : ndarray (3,)
        Observer estimate of the disturbance acceleration [m/s^2] (zeros without observer).
    accel_cmd_enu_m_s2 : ndarray (3,)
        Virtual control ``U`` [m/s^2] (control-law.md eq (3)).
    khat : ndarray (3,)
        Observer adaptive gains (eq (23)) [m/s^2] (zeros without observer).
    rate_limited : bool
        The thrust or tilt rate limit of the loop options acted on this command.
    """

    err_pos_enu_m: np.ndarray = field(default_factory=lambda: np.zeros(3))
    err_vel_enu_m_s: np.ndarray = field(default_factory=lambda: np.zeros(3))
    sliding: np.ndarray = field(default_factory=lambda: np.zeros(3))
    dhat_enu_m_s2: np.ndarray = field(default_factory=lambda: np.zeros(3))
    accel_cmd_enu_m_s2: np.ndarray = field(default_factory=lambda: np.zeros(3))
    khat: np.ndarray = field(default_factory=lambda: np.zeros(3))
    rate_limited: bool = False


@runtime_checkable
class PositionController(Protocol):
    """Position loop: state + reference -> attitude + thrust command.

    ``update`` uses ``state.t_s`` (vehicle time) for its internal integration (observer,
    command filter), so it runs unchanged at any plant speed; successive calls must have
    non-decreasing ``t_s`` (a call with the same time does not integrate).

    :class:`~offboard_fxt.control.step.ControlStep` also calls, where a controller has them,
    the optional hooks of its protocols (``freeze_adaptation``: ``AdaptationGate``; ``restart``:
    ``RestartableController``; ``note_applied``: ``AppliedCommandSink``;
    ``set_horizontal_slope_scale``: ``SlopeScaledController``); a controller without one flies
    without what it serves (a reset instead of a restart, the gains as given through the
    start-up).
    """

    name: str
    mass_kg: float
    """Vehicle mass [kg] (the ground ramp's hover force without a thrust model)."""
    g_m_s2: float
    """Gravity [m/s^2]."""

    def reset(self, state: VehicleState, ref: Reference) -> None:
        """Re-initialise internal states (observer, filters, integrators) at ``state``."""
        ...

    def update(self, t_s: float, state: VehicleState, ref: Reference) -> AttitudeThrustCommand:
        """Compute the command for time ``t_s`` [s]."""
        ...

    @property
    def diagnostics(self) -> Diagnostics:
        """Diagnostics of the last ``update``."""
        ...


def state_finite(t_s: float, state: VehicleState) -> bool:
    """True when ``t_s`` and every field of ``state`` are finite (cheap: one sum per field).

    A sum of finite values is non-finite only beyond ~1e307, far outside any state a vehicle
    reports; such a state is refused too, which is the safe side.
    """
    total = float(state.pos_enu_m.sum() + state.vel_enu_m_s.sum() + state.q_wxyz.sum()
                  + state.omega_flu_rad_s.sum())
    return math.isfinite(total + t_s + state.t_s)


def ref_finite(ref: Reference) -> bool:
    """True when the position, velocity, acceleration and yaw terms of ``ref`` are finite."""
    total = float(ref.pos_enu_m.sum() + ref.vel_enu_m_s.sum() + ref.acc_enu_m_s2.sum())
    return math.isfinite(total + ref.yaw_rad + ref.yaw_rate_rad_s)


def applied_accel_enu_m_s2(thrust_n: float, mass_kg: float, g_m_s2: float, zb_now: np.ndarray,
                           zb_prev: np.ndarray) -> np.ndarray:
    """Known acceleration ``F + G u`` the observer is told was applied over the last interval.

    The thrust held over the interval acts along the body z axis averaged over it (trapezoid:
    the attitude moved while the thrust was held), minus gravity.

    Parameters
    ----------
    thrust_n : float
        Thrust held over the interval [N].
    mass_kg : float
        Vehicle mass [kg].
    g_m_s2 : float
        Gravity [m/s^2].
    zb_now, zb_prev : ndarray (3,) or sequence of 3 floats
        Body z axis in ENU now and at the interval's start (unit vectors).

    Returns
    -------
    ndarray (3,)
        Applied acceleration, world ENU [m/s^2].
    """
    # per component, not as array expressions: three numbers do not pay numpy's per-call cost
    k = thrust_n / mass_kg
    return np.array([k * (0.5 * (zb_now[0] + zb_prev[0])), k * (0.5 * (zb_now[1] + zb_prev[1])),
                     k * (0.5 * (zb_now[2] + zb_prev[2])) - g_m_s2])


def valid_command(t_s: float, q_wxyz: np.ndarray, thrust_n: float, ref: Reference,
                  accel_cmd_enu_m_s2: np.ndarray, saturated: bool) -> AttitudeThrustCommand:
    """A valid command whose body-rate feed-forward is the reference's yaw rate about body z.

    Parameters
    ----------
    t_s : float
        Time the command is for [s].
    q_wxyz : ndarray (4,)
        Desired attitude, body FLU to world ENU.
    thrust_n : float
        Collective thrust [N].
    ref : Reference
        The reference sample the command tracks (its ``yaw_rate_rad_s`` [rad/s] is fed forward).
    accel_cmd_enu_m_s2 : ndarray (3,)
        Acceleration the command asks for [m/s^2].
    saturated : bool
        A limit of the law acted on this command.

    Returns
    -------
    AttitudeThrustCommand
    """
    return AttitudeThrustCommand(
        t_s=t_s,
        q_wxyz=q_wxyz,
        thrust_n=thrust_n,
        body_rate_flu_rad_s=np.array([0.0, 0.0, ref.yaw_rate_rad_s]),
        accel_cmd_enu_m_s2=accel_cmd_enu_m_s2,
        valid=True,
        saturated=bool(saturated),
    )
