"""SET_ATTITUDE_TARGET encoding: internal command (FLU->ENU, newtons) -> wire values (FRD->NED, 0..1).

The final gate before bytes leave the process: :func:`encode_attitude_target` refuses anything
non-finite or out of range (raises :class:`SetpointRefused`), so no code path can send a NaN.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from offboard_fxt import frames
from offboard_fxt.link.thrust import ThrustModel
from offboard_fxt.types import AttitudeThrustCommand

TYPE_MASK_ATTITUDE_THRUST = 0b00000111
"""Ignore the three body rates: quaternion + thrust (mavlink.md 2.3; never THROTTLE_IGNORE)."""
TYPE_MASK_ATTITUDE_RATES_THRUST = 0b00000000
"""Quaternion + body-rate feed-forward + thrust."""
TYPE_MASK_YAW_RATE_FF = 0b00000011
"""Quaternion + yaw-rate feed-forward only (PX4 reads ``body_yaw_rate`` as yaw feed-forward)."""

MAX_BODY_RATE_RAD_S = 2 * math.pi
"""Largest body-rate feed-forward ever sent [rad/s] (above PX4's default MC_*RATE_MAX limits)."""


class SetpointRefused(RuntimeError):
    """A setpoint failed the final finiteness/range check and was not sent."""


@dataclass(frozen=True)
class AttitudeSetpoint:
    """SET_ATTITUDE_TARGET fields, already in MAVLink's frames and units.

    Attributes
    ----------
    q_wxyz_ned_frd : ndarray (4,)
        Unit quaternion body FRD -> world NED.
    thrust_norm : float
        Normalized collective thrust in ``[0, 1]``.
    body_rate_frd_rad_s : ndarray (3,)
        Body rates FRD [rad/s] (ignored by the autopilot unless the mask says otherwise).
    type_mask : int
        SET_ATTITUDE_TARGET ``type_mask``.
    thrust_n : float
        The force the thrust value stands for [N] (for the log).
    saturated : bool
        True when the thrust model clamped the command.
    """

    q_wxyz_ned_frd: np.ndarray
    thrust_norm: float
    body_rate_frd_rad_s: np.ndarray
    type_mask: int
    thrust_n: float
    saturated: bool


def check_setpoint(sp: AttitudeSetpoint) -> None:
    """Raise :class:`SetpointRefused` unless every field is finite and in range.

    Parameters
    ----------
    sp : AttitudeSetpoint
        The setpoint about to be sent.
    """
    # plain floats and math: this runs on every setpoint, numpy's per-call overhead would dominate
    q = np.asarray(sp.q_wxyz_ned_frd, dtype=float).tolist()
    if len(q) != 4 or not all(map(math.isfinite, q)):
        raise SetpointRefused(f"non-finite attitude quaternion {q!r}")
    norm = math.sqrt(sum(v * v for v in q))
    if abs(norm - 1.0) > 1e-6:
        # ArduPilot rejects |q| off unit by more than 1e-3; we are stricter
        raise SetpointRefused(f"attitude quaternion is not unit length (|q| = {norm})")
    if not (isinstance(sp.thrust_norm, float | int) and math.isfinite(sp.thrust_norm)):
        raise SetpointRefused(f"non-finite thrust {sp.thrust_norm!r}")
    if not 0.0 <= sp.thrust_norm <= 1.0:
        raise SetpointRefused(f"thrust {sp.thrust_norm!r} outside [0, 1]")
    r = np.asarray(sp.body_rate_frd_rad_s, dtype=float).tolist()
    if len(r) != 3 or not all(map(math.isfinite, r)):
        raise SetpointRefused(f"non-finite body rates {r!r}")
    if any(abs(v) > MAX_BODY_RATE_RAD_S for v in r):
        raise SetpointRefused(f"body rates {r!r} beyond {MAX_BODY_RATE_RAD_S:.3f} rad/s")
    if sp.type_mask & 64 or sp.type_mask & 128:
        raise SetpointRefused(f"type_mask {sp.type_mask} would ignore thrust or attitude")


def encode_attitude_target(
    cmd: AttitudeThrustCommand, thrust_model: ThrustModel, *, rate_feedforward: bool = False
) -> AttitudeSetpoint:
    """Convert a controller command into a checked SET_ATTITUDE_TARGET setpoint.

    Parameters
    ----------
    cmd : AttitudeThrustCommand
        Controller output: ``q_wxyz`` body FLU -> world ENU, ``thrust_n`` [N], body rates FLU.
    thrust_model : ThrustModel
        Force -> normalized thrust map (clamps to its limits).
    rate_feedforward : bool
        Send the body-rate feed-forward (type_mask 0) instead of ignoring it (type_mask 7).

    Returns
    -------
    AttitudeSetpoint

    Raises
    ------
    SetpointRefused
        If the command is marked invalid, or anything is non-finite or out of range.
    """
    if not cmd.valid:
        raise SetpointRefused("controller marked its output invalid")
    if not cmd.is_finite():
        raise SetpointRefused("controller output is not finite")
    u, sat = thrust_model.to_normalized(cmd.thrust_n)
    return _checked_setpoint(cmd.q_wxyz, cmd.body_rate_flu_rad_s, float(u),
                             thrust_model.to_newton(u), sat, rate_feedforward)


def _checked_setpoint(q_enu_flu, rates_flu_rad_s, thrust_norm: float, thrust_n: float,
                      saturated: bool, rate_feedforward: bool) -> AttitudeSetpoint:
    """The wire setpoint (NED/FRD, rates clipped or ignored), checked before it is returned."""
    try:
        q_ned = frames.q_enu_flu_to_ned_frd(q_enu_flu)
    except ValueError as exc:
        raise SetpointRefused(str(exc)) from exc
    if rate_feedforward:
        rates = np.clip(frames.flu_to_frd(rates_flu_rad_s), -MAX_BODY_RATE_RAD_S, MAX_BODY_RATE_RAD_S)
        mask = TYPE_MASK_ATTITUDE_RATES_THRUST
    else:
        rates, mask = np.zeros(3), TYPE_MASK_ATTITUDE_THRUST
    sp = AttitudeSetpoint(q_ned, thrust_norm, rates, mask, thrust_n, saturated)
    check_setpoint(sp)
    return sp


def encode_step_output(out, *, rate_feedforward: bool = False) -> AttitudeSetpoint:
    """Wire values of a :class:`~offboard_fxt.control.step.StepOutput` (thrust already normalized).

    Parameters
    ----------
    out : StepOutput
        One control step's output (``q_wxyz`` body FLU -> world ENU, ``thrust_norm`` in [0, 1]).
    rate_feedforward : bool
        Send the step's body rates (type_mask 0) instead of ignoring them (type_mask 7).

    Returns
    -------
    AttitudeSetpoint

    Raises
    ------
    SetpointRefused
        If the step is invalid, has no normalized thrust, or anything is non-finite or out of range.
    """
    if not out.valid:
        raise SetpointRefused("controller marked its output invalid")
    if out.thrust_norm is None:
        raise SetpointRefused("the control step has no thrust model (newtons cannot be sent)")
    return _checked_setpoint(out.q_wxyz, out.body_rate_flu_rad_s, float(out.thrust_norm),
                             float(out.thrust_n), bool(out.thrust_clamped), rate_feedforward)


def idle_setpoint(yaw_ned_rad: float, thrust_norm: float = 0.0) -> AttitudeSetpoint:
    """Level attitude at the given heading with a fixed thrust (proof of life before arming).

    Parameters
    ----------
    yaw_ned_rad : float
        Heading to hold (NED, 0 = north) [rad].
    thrust_norm : float
        Normalized thrust (0 on the ground, mavlink.md 8.1).
    """
    q = frames.euler_zyx_to_quat(0.0, 0.0, yaw_ned_rad if math.isfinite(yaw_ned_rad) else 0.0)
    sp = AttitudeSetpoint(
        frames.quat_normalize(q), float(thrust_norm), np.zeros(3), TYPE_MASK_ATTITUDE_THRUST, 0.0, False
    )
    check_setpoint(sp)
    return sp
