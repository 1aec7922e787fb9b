"""Sliding-mode position controllers of control-law.md: FxT (51)/(57), the singular FxT
(42)/(46), SMC, FT and the tanh ablations (section 11), each a pure object sharing the
:class:`~offboard_fxt.control.base.PositionController` interface.

Each position channel uses ``G = 1`` and ``F = 0`` (the law designs the virtual acceleration
``U_i``; ``U_z`` excludes gravity), then the thrust / desired-angle map eq (3) with its guards
turns ``U`` into total thrust and desired roll/pitch, yaw being the reference yaw.
"""

from __future__ import annotations

import math

import numpy as np

from offboard_fxt.control.base import Diagnostics, applied_accel_enu_m_s2, valid_command
from offboard_fxt.control.config import FtGains, FxtGains, Limits, LoopOptions, SmcGains
from offboard_fxt.control.functions import (
    KIND_BY_NAME,
    gains_array,
    position_law_hv,
    scale_slopes,
)
from offboard_fxt.control.observer import AdaptiveObserver
from offboard_fxt.control.robust import (
    LEAD_SMOOTH_FRACTION,
    AxisLag,
    DisturbanceLead,
    ThrustLag,
    VelocityFilter,
    limit_tilt_rate,
    rate_limit,
)
from offboard_fxt.frames import body_up_enu, euler_zyx_to_quat, roll_pitch_of_axis
from offboard_fxt.types import AttitudeThrustCommand, Reference, VehicleState


class SlidingModePositionController:
    """Common machinery of the sliding-mode position laws (control-law.md sections 3, 9-11).

    Per step: observer (section 7) -> per-axis law ``channel_law`` -> eq (3) with guards.

    Parameters
    ----------
    mass_kg : float
        Vehicle mass [kg].
    g_m_s2 : float
        Gravity [m/s^2].
    gains : FxtGains, SmcGains or FtGains
        Position-loop gains.
    observer : AdaptiveObserver or None
        3-channel disturbance observer (None = no disturbance compensation, ``dhat = 0``).
    limits : Limits
        Guards of eq (3).
    loop : LoopOptions, optional
        How the loop meets a real vehicle: thrust lag in the observer's applied acceleration,
        state prediction to the command time, setpoint rate limits, velocity filter (default:
        the paper's ideal loop).
    """

    name = ""
    gains_type: type = FxtGains

    def __init__(self, *, mass_kg: float, g_m_s2: float, gains=None,
                 observer: AdaptiveObserver | None = None, limits: Limits | None = None,
                 loop: LoopOptions | None = None) -> None:
        if not (mass_kg > 0 and math.isfinite(mass_kg)):
            raise ValueError(f"mass_kg must be positive, got {mass_kg!r}")
        self.mass_kg = float(mass_kg)
        self.g_m_s2 = float(g_m_s2)
        self.gains = gains if gains is not None else self.gains_type()
        if not isinstance(self.gains, self.gains_type):
            raise TypeError(f"{self.name} expects {self.gains_type.__name__}, got {type(gains).__name__}")
        self.observer = observer
        self.limits = limits if limits is not None else Limits()
        self._kind = KIND_BY_NAME[self.name]
        self._g = gains_array(self._kind, self.gains)
        self._g_h = self._g  # the horizontal channels' (set_horizontal_slope_scale)
        self._g_h_buf = self._g.copy()  # their scaled gains, rewritten each tick of a ramp
        self._h_scale = 1.0
        self._lim = self.limits.as_array()
        self.loop = loop if loop is not None else LoopOptions()
        self._ideal = self.loop.ideal
        if self.loop.tilt_decouple:
            # eq (3)'s optional sixth entry (functions.thrust_map)
            self._lim = np.append(self._lim, 1.0)
        self._lag: ThrustLag | None = None
        self._axis_lag: AxisLag | None = None
        self._lead: DisturbanceLead | None = None
        if self.loop.feedforward_lead:
            horiz = self.loop.attitude_tau_s + self.loop.thrust_lag_s
            if horiz > 0.0:
                # the vertical axis moves the thrust, not the tilt: its estimate is not smoothed
                # (smoothed, it cost vertical tracking and took no activity off)
                smooth = LEAD_SMOOTH_FRACTION * horiz
                self._lead = DisturbanceLead((horiz, horiz, self.loop.thrust_lag_s), horiz,
                                             smooth_s=(smooth, smooth, 0.0))
        self._vfilt = VelocityFilter(self.loop.velocity, self.loop.velocity_cutoff_hz,
                                     self.loop.velocity_fuse_tau_s)
        self._sat_prev = False
        self._grounded = False
        self._t_cmd_prev: float | None = None
        self._t_prev: float | None = None
        self._thrust_prev_n = self.mass_kg * self.g_m_s2
        # thrust axes as 3 floats (frames.body_up_enu): per-tick arithmetic on three numbers
        self._zb_prev = (0.0, 0.0, 1.0)
        self._diag = Diagnostics()

    # ------------------------------------------------------------------ interface
    def reset(self, state: VehicleState, ref: Reference) -> None:
        """Re-initialise the observer at the measured velocity and forget the last thrust.

        The thrust assumed applied before the first command is hover, ``m g``.
        """
        self._t_prev = state.t_s
        self._thrust_prev_n = self.mass_kg * self.g_m_s2
        self._zb_prev = body_up_enu(state.q_wxyz)
        self._lag = ThrustLag(self.loop.thrust_lag_s, state.t_s, self._thrust_prev_n)
        self._axis_lag = None
        if self.loop.predict and self.loop.attitude_tau_s > 0.0:
            self._axis_lag = AxisLag(self.loop.attitude_tau_s, state.t_s, self._zb_prev)
        self._vfilt.reset()
        if self._lead is not None:
            self._lead.reset()
        self._sat_prev = False
        self._t_cmd_prev = None
        self._zc_prev = self._zb_prev
        if self.observer is not None:
            self.observer.reset(state.vel_enu_m_s)

    @property
    def horizontal_slope_scale(self) -> float:
        """Scale of the horizontal channels' local slopes (1: the gains as given)."""
        return self._h_scale

    def set_horizontal_slope_scale(self, frac: float) -> None:
        """Fly the horizontal channels (ENU x, y) with the law's local slopes scaled by
        ``frac`` (:func:`~offboard_fxt.control.functions.scale_slopes`: their double pole at
        ``frac`` times the gains'); the vertical channel keeps the gains. Used by the start-up
        (:class:`~offboard_fxt.trajectory.blend.StartupBlend`), which ramps it back to 1.

        Parameters
        ----------
        frac : float
            Scale, in (0, 1].
        """
        if not (0.0 < frac <= 1.0):
            raise ValueError(f"horizontal slope scale must be in (0, 1], got {frac!r}")
        g_h = scale_slopes(self._kind, self._g, float(frac), out=self._g_h_buf)
        self._g_h = g_h
        # a law without a linear slope (FT) flies its gains as given: its scale stays 1
        self._h_scale = float(frac) if g_h is not self._g else 1.0

    @property
    def diagnostics(self) -> Diagnostics:
        """Diagnostics of the last :meth:`update`."""
        return self._diag

    def update(self, t_s: float, state: VehicleState, ref: Reference) -> AttitudeThrustCommand:
        """Compute the attitude + thrust command for time ``t_s`` [s].

        Parameters
        ----------
        t_s : float
            Time of the command [s].
        state : VehicleState
            Measured state (its ``t_s`` drives the observer integration).
        ref : Reference
            Desired position, velocity, acceleration and yaw.

        Returns
        -------
        AttitudeThrustCommand
            ``valid`` is False (and the command is level hover thrust) when the inputs or the
            result are not finite; ``saturated`` reports an active guard of eq (3).
        """
        # A sum is finite only if every term is (an overflow to inf is rejected too); Python's
        # sum of tolist() costs half of numpy's concatenate and sum on these 19 numbers.
        inputs = (state.pos_enu_m.tolist() + state.vel_enu_m_s.tolist() + state.q_wxyz.tolist()
                  + ref.pos_enu_m.tolist() + ref.vel_enu_m_s.tolist() + ref.acc_enu_m_s2.tolist())
        if not math.isfinite(sum(inputs) + state.t_s + ref.yaw_rad):
            return self._invalid(t_s)
        if self._t_prev is None:
            self.reset(state, ref)
        if not self._ideal or self._grounded:
            return self._update_loop(t_s, state, ref)
        zb_now = body_up_enu(state.q_wxyz)
        dt = max(0.0, state.t_s - self._t_prev)
        if self.observer is not None:
            # Thrust direction averaged over the interval (trapezoid): the attitude moved while
            # the previous thrust was held.
            applied = applied_accel_enu_m_s2(self._thrust_prev_n, self.mass_kg, self.g_m_s2,
                                             zb_now, self._zb_prev)
            dhat = self.observer.update(dt, state.vel_enu_m_s, applied)
        else:
            dhat = np.zeros(3)
        e = state.pos_enu_m - ref.pos_enu_m
        de = state.vel_enu_m_s - ref.vel_enu_m_s
        law = self._law(e, de, ref, dhat)
        if law is None:
            return self._invalid(t_s)
        thrust, phi_d, theta_d, sat, u, s = law
        self._t_prev = state.t_s
        self._zb_prev = zb_now
        self._thrust_prev_n = thrust
        self._diag = Diagnostics(e, de, s, np.asarray(dhat, dtype=float), u.copy(),
                                 self._khat())
        q = euler_zyx_to_quat(phi_d, theta_d, ref.yaw_rad)
        return valid_command(t_s, q, thrust, ref, u, sat)

    def _law(self, e, de, ref: Reference, dhat, acc_ff=None):
        """Per-axis law + eq (3) for errors ``e`` [m], ``de`` [m/s] and estimate ``dhat`` [m/s^2];
        ``acc_ff`` [m/s^2] replaces the reference acceleration as the feed-forward (default: it).

        Returns ``(thrust_n, phi_d, theta_d, saturated, u, s)``, or None when the result is not
        finite (the caller sends its invalid command).
        """
        u = np.empty(3)
        s = np.empty(3)
        thrust, phi_d, theta_d, sat = position_law_hv(
            self._kind, self._g_h, self._g, self._lim, self.mass_kg, self.g_m_s2, e, de,
            ref.acc_enu_m_s2 if acc_ff is None else acc_ff, ref.yaw_rad,
            np.ascontiguousarray(dhat, dtype=float), u, s
        )
        if not (math.isfinite(thrust) and math.isfinite(phi_d) and math.isfinite(theta_d)):
            return None
        return thrust, phi_d, theta_d, sat, u, s

    def _khat(self) -> np.ndarray:
        return self.observer.khat.copy() if self.observer is not None else np.zeros(3)

    def _update_loop(self, t_s: float, state: VehicleState, ref: Reference) -> AttitudeThrustCommand:
        """One step with :class:`LoopOptions` active (control/robust.py).

        The observer integrates the measured velocity against the thrust the vehicle really
        applied (the command history through the transport delay and the motor lag, along the
        measured thrust axis); with ``predict`` the law acts on the state predicted to ``t_s``,
        the time the command will act; the thrust and its direction are then rate limited, and
        the limited command is what the observer is told was applied.
        """
        # The state's 3-vectors that only feed arithmetic are handled as floats (tolist), not as
        # numpy expressions: on three numbers numpy's per-call cost is most of a tick. The
        # expressions are those of the array code they replace, in the same order, so the
        # results are the same to the bit.
        opts = self.loop
        t_state = state.t_s
        zb_now = body_up_enu(state.q_wxyz)
        vel = self._vfilt.update(t_state, state.pos_enu_m, state.vel_enu_m_s)
        dt = max(0.0, t_state - self._t_prev)
        lag = self._lag
        thrust_mean = lag.advance(t_state) if dt > 0 else lag.applied_n
        obs = self.observer
        if obs is not None and self._grounded:
            k = obs.khat.copy()
            obs.reset(vel)
            obs.khat[:] = k
            dhat = np.zeros(3)
        elif obs is not None:
            applied = applied_accel_enu_m_s2(thrust_mean, self.mass_kg, self.g_m_s2, zb_now,
                                             self._zb_prev)
            dhat = obs.update(dt, vel, applied, saturated=self._sat_prev)
        else:
            dhat = np.zeros(3)
        predicting = opts.predict and t_s > t_state
        pos = state.pos_enu_m
        if predicting:
            # Forward over the loop delay with the thrust already sent (it acts during the
            # delay) along the measured thrust axis, plus the estimated disturbance.
            h = t_s - t_state
            _, t_mean = lag.predict(t_s)
            z_axis = zb_now
            if self._axis_lag is not None:
                # the thrust axis follows the commands already sent (those still in flight
                # included) with the attitude loop's time constant, starting from the measured
                # axis: its mean over the horizon
                zx, zy, zz = self._axis_lag.mean_from(t_state, zb_now, t_s)
                n = math.sqrt(zx * zx + zy * zy + zz * zz)  # np.linalg.norm's sum and root
                # a zero axis (unit commands never average to one) gives NaN, as an array
                # division would, and the law then refuses the step
                z_axis = (zx / n, zy / n, zz / n) if n > 0.0 else (math.nan,) * 3
            k = t_mean / self.mass_kg
            acc = [k * z + d for z, d in zip(z_axis, dhat.tolist(), strict=True)]
            acc[2] -= self.g_m_s2
            p, v = pos.tolist(), vel.tolist()
            pos = np.array([pi + vi * h + 0.5 * ai * h * h
                            for pi, vi, ai in zip(p, v, acc, strict=True)])
            vel = np.array([vi + ai * h for vi, ai in zip(v, acc, strict=True)])
        e = pos - ref.pos_enu_m
        de = vel - ref.vel_enu_m_s
        law_dhat, acc_ff = dhat, None
        if self._lead is not None:
            # with prediction the command acts at t_s: the estimate is that much older too
            extra = t_s - t_state if predicting else 0.0
            law_dhat = self._lead.update(t_state, dhat, extra)
            # the reference acceleration is realised as late as the cancellation: lead it by the
            # trajectory's own (noise-free) jerk; the prediction already moved the reference to
            # the command's time, so only the inner lag is left
            acc_ff = ref.acc_enu_m_s2 + self._lead.tau_s * ref.jerk_enu_m_s3
        law = self._law(e, de, ref, law_dhat, acc_ff)
        if law is None:
            return self._invalid(t_s)
        thrust, phi_d, theta_d, sat, u, s = law
        q = euler_zyx_to_quat(phi_d, theta_d, ref.yaw_rad)
        dtc = t_s - self._t_cmd_prev if self._t_cmd_prev is not None else 0.0
        limited = False
        if opts.tilt_rate_max_rad_s is not None and dtc > 0:
            zc = np.array(body_up_enu(q))
            z_new, lim_t = limit_tilt_rate(np.array(self._zc_prev), zc, opts.tilt_rate_max_rad_s,
                                           dtc)
            if lim_t:
                phi_d, theta_d = roll_pitch_of_axis(z_new[0], z_new[1], z_new[2], ref.yaw_rad)
                q = euler_zyx_to_quat(phi_d, theta_d, ref.yaw_rad)
                limited = True
        if opts.thrust_rate_max is not None and dtc > 0:
            thrust, lim_f = rate_limit(self._thrust_prev_n, thrust,
                                       opts.thrust_rate_max * self.mass_kg * self.g_m_s2, dtc)
            limited = limited or lim_f
        self._zc_prev = body_up_enu(q)
        lag.push(t_s if opts.predict else t_state, thrust)
        if self._axis_lag is not None:
            self._axis_lag.push(t_s, self._zc_prev)
        self._t_prev = t_state
        self._t_cmd_prev = t_s
        self._zb_prev = zb_now
        self._thrust_prev_n = thrust
        # a rate limit is the setpoint shaping doing its job, not a saturation of the law; the
        # adaptation is held only on the guards of eq (3)
        self._sat_prev = bool(sat)
        self._diag = Diagnostics(e, de, s, dhat, u.copy(), self._khat(), limited)
        return valid_command(t_s, q, thrust, ref, u, sat)

    @property
    def predicts_delay(self) -> bool:
        """True when :meth:`update` predicts the state to the command time ``t_s``."""
        return bool(self.loop.predict)

    def freeze_adaptation(self, frozen: bool) -> None:
        """On the ground (True): the observer neither adapts nor integrates, so the ground
        holding the vehicle down is not taken for a disturbance; it restarts at the measured
        velocity with ``sigma = 0`` when released (False)."""
        self._grounded = bool(frozen)

    def restart(self, state: VehicleState, ref: Reference, thrust_n: float) -> None:
        """Start afresh at ``state`` with ``thrust_n`` [N] already applied (lift-off: the
        ground ramp's thrust, not hover): :meth:`reset` with that thrust in the motor lag, so
        nothing stored on the ground (estimate, adaptation, filter, command history) carries
        over into the air."""
        self.reset(state, ref)
        if math.isfinite(thrust_n) and thrust_n > 0.0:
            self._thrust_prev_n = float(thrust_n)
            self._lag = ThrustLag(self.loop.thrust_lag_s, state.t_s, float(thrust_n))

    def note_applied(self, thrust_n: float, axis=None) -> None:
        """Tell the loop the thrust [N] (and, given, the thrust axis: 3 floats, ENU) actually
        sent for its last command, when a later stage changed it (the link's clamp, the
        step's lift-off or landing tilt limit), so the observer, the prediction and the tilt-rate limit
        start from what was sent."""
        if math.isfinite(thrust_n):
            self._thrust_prev_n = float(thrust_n)
            if self._lag is not None:
                self._lag.replace_last(thrust_n)
        if axis is not None:
            self._zc_prev = tuple(float(a) for a in axis)
            if self._axis_lag is not None:
                self._axis_lag.replace_last(self._zc_prev)

    def _invalid(self, t_s: float) -> AttitudeThrustCommand:
        return AttitudeThrustCommand(
            t_s=t_s if math.isfinite(t_s) else 0.0,
            q_wxyz=np.array([1.0, 0.0, 0.0, 0.0]),
            thrust_n=self.mass_kg * self.g_m_s2,
            valid=False,
        )


class FxtPositionController(SlidingModePositionController):
    """Nonsingular fixed-time SMC: surface (51), controller (57) (control-law.md section 10)."""

    name = "fxt"
    gains_type = FxtGains


class FxtSingularPositionController(SlidingModePositionController):
    """Fixed-time SMC with the singular surface (42) and controller (46) (section 9).

    Its control is unbounded as ``e -> 0`` with ``e' != 0`` (floored at
    :data:`~offboard_fxt.control.functions.SINGULAR_FLOOR`); kept as the paper's motivation for (51).
    """

    name = "fxt-singular"
    gains_type = FxtGains


class SmcPositionController(SlidingModePositionController):
    """Traditional SMC, ``s = e' + c e`` with ``k sgn(s) + q s`` reaching (section 11)."""

    name = "smc"
    gains_type = SmcGains


class SmcTanhPositionController(SlidingModePositionController):
    """SMC with ``sgn(s)`` replaced by ``tanh(s/eps)`` (ablation of section 11)."""

    name = "smc-tanh"
    gains_type = SmcGains


class FtPositionController(SlidingModePositionController):
    """Finite-time nonsingular terminal SMC (Feng et al. 2002 type), section 11."""

    name = "ft"
    gains_type = FtGains


class FtTanhPositionController(SlidingModePositionController):
    """FT with ``sgn(s)`` replaced by ``tanh(s/eps)`` (ablation of section 11)."""

    name = "ft-tanh"
    gains_type = FtGains
