"""One control step: state + reference -> setpoint + diagnostics, the same for every runtime.

The MAVLink flight (:mod:`offboard_fxt.runtime.flight`), the in-process flight
(:mod:`offboard_fxt.runtime.inprocess`) and the discrete simulator
(:mod:`offboard_fxt.sim.closed_loop`) all call :meth:`ControlStep.update` once per state sample,
so the per-tick pipeline exists once::

    state, delay --> controller (its LoopOptions: the applied thrust through the motor lag, the
    state predicted over the delay, eq (3) with the tilt limited once, the thrust/tilt rate
    limits) --(lift-off gate)--> thrust model N -> normalized --> StepOutput

Pure: no sockets, clocks, threads or prints. The thrust lag, the prediction and the rate limits
exist once, inside the sliding-mode controllers (:class:`~offboard_fxt.control.config.LoopOptions`,
:mod:`offboard_fxt.control.robust`), because each needs what only the controller holds: the
command history the observer integrates, its disturbance estimate, and the limited command as
the one it applied. The step hands the controller the delay (``delay_s``) and owns what is not
the law's: the lift-off gate (``liftoff``, a :class:`LiftOffGate`: while the vehicle has not
lifted off the reference time holds, :meth:`ControlStep.reference_time_s`, and a controller
implementing :class:`AdaptationGate` is told to freeze its adaptation; *when* it lifted off is
:class:`~offboard_fxt.control.robust.LiftoffDetector`'s call, made by the runtime), the thrust
model and the finiteness check. Off by default (:class:`StepConfig`).
"""

from __future__ import annotations

import copy
import dataclasses
import inspect
import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Protocol, runtime_checkable

import numpy as np

from offboard_fxt import frames
from offboard_fxt.control.base import PositionController
from offboard_fxt.control.functions import thrust_map
from offboard_fxt.control.robust import LiftoffCriteria, LiftoffDetector
from offboard_fxt.trajectory.blend import BlendOffset, StartupBlend, feedback_ease
from offboard_fxt.types import AttitudeThrustCommand, Reference, VehicleState

__all__ = [
    "LANDING_NOISE_MIN_M_S",
    "AdaptationGate",
    "AppliedCommandSink",
    "ControlStep",
    "LandingApproach",
    "LiftOffGate",
    "RestartableController",
    "SlopeScaledController",
    "StepConfig",
    "StepDiagnostics",
    "StepOutput",
    "StartupBlend",
    "ThrustMap",
    "thrust_tilt_rad",
    "tilt_of",
]


# ---------------------------------------------------------------------------------- interfaces
class ThrustMap(Protocol):
    """Collective force [N] <-> what the plant takes (:class:`~offboard_fxt.control.thrust.ThrustModel`
    for a normalized hover-thrust interface, :class:`~offboard_fxt.control.thrust.NewtonThrust`
    for newtons); ``thr_min``/``thr_max``/``hover_thrust`` in its normalized unit."""

    thr_min: float
    thr_max: float
    hover_thrust: float

    def to_normalized(self, thrust_n: float) -> tuple[float, bool]:
        """Normalized command and whether it was clamped."""
        ...

    def to_newton(self, u: float) -> float:
        """Force [N] the model predicts for ``u``."""
        ...


@runtime_checkable
class AdaptationGate(Protocol):
    """A controller whose observer adaptation can be frozen (on the ground, before lift-off)."""

    def freeze_adaptation(self, frozen: bool) -> None:
        """Freeze (True) or release (False) the adaptive gain's integration."""
        ...


@runtime_checkable
class RestartableController(Protocol):
    """A controller that can start afresh with a thrust already applied (lift-off: the ground
    ramp's thrust in its motor lag); without it :class:`ControlStep` calls ``reset``."""

    def restart(self, state: VehicleState, ref: Reference, thrust_n: float) -> None:
        """:meth:`PositionController.reset` at ``state`` with ``thrust_n`` [N] applied."""
        ...


@runtime_checkable
class AppliedCommandSink(Protocol):
    """A controller told what was sent when a later stage changed its command (the ground
    ramp's thrust, the lift-off tilt limit, the landing's), so its observer and filters start
    from that.

    ``axis`` (the thrust axis sent, 3 floats, ENU) is passed only to a method that takes it: by
    name to a parameter called ``axis`` (keyword-only included), else as a second positional
    argument; a one-argument ``note_applied(thrust_n)`` is told the thrust alone.
    """

    def note_applied(self, thrust_n: float, axis=None) -> None:
        """The thrust [N] (and the thrust axis) sent for the last command."""
        ...


@runtime_checkable
class SlopeScaledController(Protocol):
    """A controller whose horizontal feedback can fly softer (the start-up ramp of
    :class:`~offboard_fxt.trajectory.blend.StartupBlend`, the :class:`LandingApproach`); without
    ``set_horizontal_slope_scale`` neither does anything and
    :attr:`ControlStep.horizontal_slope_scale` reads 1."""

    horizontal_slope_scale: float

    def set_horizontal_slope_scale(self, frac: float) -> None:
        """Scale the horizontal channels' slopes by ``frac`` in (0, 1]."""
        ...


def _hook(controller, name: str) -> Callable | None:
    """The controller's optional hook ``name`` (a method of the protocols above), or None.

    Looked up as an attribute, not by ``isinstance`` against the protocol: a wrapper that
    forwards through ``__getattr__`` has the hook (Python 3.12's runtime-checkable protocols
    look attributes up statically and would miss it), and a controller with
    ``set_horizontal_slope_scale`` but no readable scale still gets its soft start."""
    fn = getattr(controller, name, None)
    return fn if callable(fn) else None


def _axis_call(method: Callable) -> str:
    """How ``note_applied`` takes the thrust axis (:class:`AppliedCommandSink`): ``"keyword"``
    (a parameter named ``axis``), ``"positional"`` (a second positional parameter or
    ``*args``) or ``"none"`` (the thrust alone)."""
    try:
        params = list(inspect.signature(method).parameters.values())
    except (TypeError, ValueError):  # a builtin without a signature: pass what the protocol says
        return "positional"
    if any(p.name == "axis" and p.kind is not p.POSITIONAL_ONLY for p in params):
        return "keyword"
    if any(p.kind is p.VAR_POSITIONAL for p in params):
        return "positional"
    positional = sum(p.kind in (p.POSITIONAL_ONLY, p.POSITIONAL_OR_KEYWORD) for p in params)
    return "positional" if positional >= 2 else "none"


# ---------------------------------------------------------------------------------- configuration
@dataclass(frozen=True)
class LiftOffGate:
    """What to hold until the vehicle lifts off (the policy deciding *when* is the caller's).

    Attributes
    ----------
    hold_reference : bool
        Hold the reference time at its start until lift-off.
    freeze_adaptation : bool
        Tell an :class:`AdaptationGate` controller to freeze its adaptation until lift-off.
    thrust_ramp_s : float or None
        Before lift-off, send a level attitude and a thrust ramp (:meth:`ramp_thrust_n`) instead
        of the controller's command (None = send the controller's command).
    ramp_from, ramp_to : float
        Ramp start and end in hover thrusts.
    ramp_knee : float
        Hover thrusts above which the ramp slows to ``ramp_slow`` of its rate. Below the knee
        the vehicle cannot leave the ground (the lift-off decision's gate is 0.9 hover); above
        it the slower rise halves the excess thrust the vehicle has when it leaves (the
        decision comes 0.1-0.2 s after the true lift-off on PX4 SIH), and so the climb rate
        the loop inherits.
    ramp_slow : float
        Rate above the knee as a fraction of the rate below (1 = one straight ramp).
    thrust_lag_s : float
        The motors' time constant [s], through which the lift-off decision sees the thrust.
    criteria : LiftoffCriteria
        When the vehicle has left the ground (:class:`~offboard_fxt.control.robust.LiftoffCriteria`).
    ground_tilt_max_deg : float
        Past the ramp's knee, before lift-off, the attitude tilts against the estimate's
        horizontal velocity by at most this [deg] (0: level until lift-off). Near hover the
        ground no longer holds a sideways force: a wind the ground held makes the vehicle slide
        before lift-off can be proven, and the loop inherited the slide (0.3-0.4 m/s under
        case 1's 0.5 m/s^2, a 0.11 m take-off error; 3 deg of tilt at hover thrust is 0.51
        m/s^2). PX4's own controller tilts 6-7.5 deg on the ground (mavlink.md 8.4).
    ground_vel_tau_s : float
        Time constant of that damping [s]: the tilt asks ``-v / tau`` of horizontal
        acceleration (ENU), within ``ground_tilt_max_deg``.
    drift_max_m : float
        Largest horizontal distance between the estimate and the held reference at lift-off
        that is taken for the estimate's drift on the ground [m] (the mission is then flown
        from where the vehicle lifts off; on the four real PX4 SIH take-offs EKF2 moved 5-9 cm
        in the 2-3 s on the ground). A larger one is a real offset, which the start-up blend
        closes.
    liftoff_tilt_hold_s, liftoff_tilt_open_s : float
        After the lift-off decision the commanded tilt stays within ``ground_tilt_max_deg`` for
        ``liftoff_tilt_hold_s`` [s], then its limit opens linearly to the controller's over
        ``liftoff_tilt_open_s`` [s] (0 and 0: no limit). The decision comes when the vehicle is
        a few centimetres up (over MAVLink on an EKF2-like estimate at 1.7 cm, a tick before it
        passed 2 cm), and the loop's first ticks lean into the start-up blend's acceleration and
        the sideways force the ground held: 4-6 deg sent with a foot still near the ground.
        PX4 limits the tilt of its own take-off ramp the same way (its ``takeoff_status`` tilt
        limit). The take-off's peak error under case 1's step at lift-off grows by 2-15 mm
        (x500 0.046 -> 0.060 m; at most 0.092 m over the family, seeds 1-4; target 0.10).
    """

    hold_reference: bool = True
    freeze_adaptation: bool = True
    thrust_ramp_s: float | None = None
    ramp_from: float = 0.5
    ramp_to: float = 1.3
    ramp_knee: float = 0.9
    ramp_slow: float = 0.5
    thrust_lag_s: float = 0.0
    criteria: LiftoffCriteria = dataclasses.field(default_factory=LiftoffCriteria)
    ground_tilt_max_deg: float = 3.0
    ground_vel_tau_s: float = 0.3
    drift_max_m: float = 0.3
    liftoff_tilt_hold_s: float = 0.15
    liftoff_tilt_open_s: float = 0.3

    def detector(self, g_m_s2: float = 9.81) -> LiftoffDetector:
        """A fresh lift-off decision for one flight (fed by the runtime on telemetry)."""
        return LiftoffDetector(self.thrust_lag_s, g_m_s2, self.criteria)

    def __post_init__(self) -> None:
        if not 0.0 < self.ramp_slow <= 1.0:
            raise ValueError(f"LiftOffGate.ramp_slow must be in (0, 1], got {self.ramp_slow!r}")
        if not 0.0 <= self.ground_tilt_max_deg <= 15.0:
            raise ValueError(f"LiftOffGate.ground_tilt_max_deg must be in [0, 15] deg, got {self.ground_tilt_max_deg!r}")
        if not 0.0 < self.ground_vel_tau_s < math.inf:
            raise ValueError(f"LiftOffGate.ground_vel_tau_s must be a positive time [s], got {self.ground_vel_tau_s!r}")
        for name in ("liftoff_tilt_hold_s", "liftoff_tilt_open_s"):
            v = getattr(self, name)
            if not (isinstance(v, int | float) and 0.0 <= v < math.inf):
                raise ValueError(f"LiftOffGate.{name} must be a time >= 0 [s], got {v!r}")
        if not self.ramp_from <= self.ramp_knee <= self.ramp_to:
            raise ValueError(f"LiftOffGate.ramp_knee must be within ramp_from..ramp_to "
                             f"({self.ramp_from!r}..{self.ramp_to!r}), got {self.ramp_knee!r}")

    def liftoff_tilt_limit_rad(self, since_s: float, max_rad: float) -> float:
        """Tilt limit [rad] ``since_s`` [s] after the lift-off decision: ``ground_tilt_max_deg``
        for ``liftoff_tilt_hold_s``, then linear to ``max_rad`` over ``liftoff_tilt_open_s``
        (``max_rad`` from there)."""
        late = since_s - self.liftoff_tilt_hold_s
        if late >= self.liftoff_tilt_open_s:
            return max_rad
        lo = math.radians(self.ground_tilt_max_deg)
        if late <= 0.0:
            return lo
        return lo + (max_rad - lo) * late / self.liftoff_tilt_open_s

    def ramp_thrust_n(self, hover_n: float, since_s: float) -> float:
        """Ground thrust before lift-off [N]: from ``ramp_from`` hover thrusts at the rate that
        would reach ``ramp_to`` in ``thrust_ramp_s``, ``ramp_slow`` of that rate above
        ``ramp_knee``, held at ``ramp_to`` (a thrust that moves the vehicle whatever its true
        hover, as PX4's smooth take-off does)."""
        rate = (self.ramp_to - self.ramp_from) / self.thrust_ramp_s
        u = self.ramp_from + rate * max(0.0, since_s)
        if u > self.ramp_knee:
            t_knee = (self.ramp_knee - self.ramp_from) / rate
            u = self.ramp_knee + self.ramp_slow * rate * (since_s - t_knee)
        return hover_n * min(self.ramp_to, u)


LANDING_NOISE_MIN_M_S = 0.01
"""Velocity noise [m/s] (a vehicle file's ``velocity_noise_m_s``) from which ``loop.landing_approach:
auto`` softens the final approach (:class:`LandingApproach`): half the bundled noisy files'
(PX4 SIH's 0.021-0.023, x500's PX4-class 0.02, the generated members' 0.02 and up), 20 times
ArduCopter SITL's EKF3 (0.0005)."""


@dataclass(frozen=True)
class LandingApproach:
    """The landing's last decimetres flown with a softer horizontal feedback and, nearest the
    ground, a tilt held near the lean the disturbance needs.

    Over the last ``height_m`` of a land segment's descent (by the reference: its height above
    the segment's ``height_m``) the horizontal channels' slopes go down to ``feedback_end`` of
    the gains' by a smoothstep (the mechanism of the start-up's soft start,
    :attr:`~offboard_fxt.trajectory.blend.StartupBlend.feedback_start`), and stay there below.
    Why: the horizontal reference stands still there, so what the feedback answers is mostly the
    estimate's noise, and the tilt the vehicle has when its feet touch is what tips it. Measured
    in process (``scripts/bench_takeoff.py``, the shipped helix's landing, seeds 1-4, the largest
    tilt from the true contact, the vehicle's own or the setpoint's in force, mean; calm air /
    case 1): sih_quadx 3.2 / 5.2 -> 2.0 / 5.0 deg, lag80 2.0 / 3.9 -> 1.3 / 3.8, x500 (its
    plant reports the truth) 0.0 / 2.9 -> 0.0 / 2.8, sih_quadx with EKF2's estimate error 9.0 /
    7.6 -> 6.2 / 5.5, for +0.0-0.2 mm of RMSE after take-off (+0.3-0.5 mm on the EKF2-like
    estimate: a softer loop follows the estimate's noise less). Under case 1 the lean the force
    needs stays (3.3-3.7 deg on sih_quadx in its last second: the 2.9 deg lean with its noise).
    Softening over the last 1 m instead let x500 drift under case 1's turning force until its
    legs caught it (3.9 deg; 2.8-2.9 from 0.6-0.8 m), and on the ArduCopter-like quad, whose
    estimate is clean (0.0005 m/s), 0.7 m still cost 2.9 -> 3.2 deg under case 1: ``auto`` keys
    it on the stated noise (:data:`LANDING_NOISE_MIN_M_S`).
    The height is the reference's, so the estimate's: where it wanders from the truth (EKF2:
    0.2-0.8 m) the window opens that much early or late against the real ground, and a vehicle
    whose estimate reads 0.7 m or more high meets the ground with the gains.

    Over the last ``tilt_height_m`` (and below) the commanded tilt is also held to at most
    ``tilt_margin_deg`` more than the lean the observer's disturbance estimate asks for,
    ``atan(|dhat_xy| / max(g - dhat_z, g))`` (eq (3)'s tilt for a vehicle at rest under
    ``dhat``, with the tilt decoupling's vertical: the ground's push at the contact, which the
    observer reads as lift, does not widen it), the command's horizontal direction and vertical
    force kept, as the lift-off limit keeps them. Why: at 0.5 m/s the last 0.4 m take 0.8 s,
    about four attitude-loop time constants, so what the vehicle's feet meet is the tilt
    commanded there; the lean holds the vehicle against a steady force, and the margin is what a
    correction still needs (1 deg: 0.17 m/s^2, 5 cm over 0.8 s). The limit is on the tilt, not
    on the direction: the feedback may still point anywhere within it, which a cone of 1 deg
    about the lean axis did not allow (it took 0.2-0.3 deg more off the touchdown, but where the
    observer lags a turning force the vehicle could not correct: RMSE after take-off under case 1
    +12-16 %). Measured in process (``scripts/bench_takeoff.py``, the helix's landing, calm /
    case 1): docs/results.md, "The first seconds". The window follows the estimate's height, as
    the softening's does: an estimate reading more than 0.4 m high meets the real ground
    unlimited. Only with an observer: a controller without one has no estimate of the lean, and
    the limit is not applied.

    Attributes
    ----------
    height_m : float
        Height above the landing height over which the feedback softens [m].
    feedback_end : float
        Scale of the horizontal slopes at the landing height and below, in (0, 1].
    tilt_height_m : float
        Height above the landing height below which the tilt limit acts [m], in [0, ``height_m``].
    tilt_margin_deg : float or None
        Largest tilt beyond the disturbance's lean there [deg], in [0, 15]; None = no limit.
    """

    height_m: float = 0.7
    feedback_end: float = 0.5
    tilt_height_m: float = 0.4
    tilt_margin_deg: float | None = 1.0

    def __post_init__(self) -> None:
        if not (math.isfinite(self.height_m) and self.height_m > 0.0):
            raise ValueError(f"landing approach: height_m must be a positive number, got {self.height_m!r}")
        if not (math.isfinite(self.feedback_end) and 0.0 < self.feedback_end <= 1.0):
            raise ValueError(f"landing approach: feedback_end must be in (0, 1], got {self.feedback_end!r}")
        if not (math.isfinite(self.tilt_height_m) and 0.0 <= self.tilt_height_m <= self.height_m):
            raise ValueError(f"landing approach: tilt_height_m must be in [0, height_m = {self.height_m!r}], "
                             f"got {self.tilt_height_m!r}")
        if self.tilt_margin_deg is not None and not (
                math.isfinite(self.tilt_margin_deg) and 0.0 <= self.tilt_margin_deg <= 15.0):
            raise ValueError(f"landing approach: tilt_margin_deg must be in [0, 15] deg or None, "
                             f"got {self.tilt_margin_deg!r}")

    def tilt_limit_rad(self, height_to_go_m: float, dhat_enu_m_s2: np.ndarray, g_m_s2: float) -> float | None:
        """The landing's tilt limit, where it acts.

        Parameters
        ----------
        height_to_go_m : float
            Height of the reference above the landing height [m].
        dhat_enu_m_s2 : array_like (3,)
            The observer's disturbance estimate [m/s^2] (ENU).
        g_m_s2 : float
            Gravity [m/s^2].

        Returns
        -------
        float or None
            ``atan(|dhat_xy| / max(g - dhat_z, g)) + tilt_margin_deg`` [rad] at ``tilt_height_m``
            and below; None above it, without a margin, or for a height or an estimate that is
            not a number.
        """
        if self.tilt_margin_deg is None or not height_to_go_m <= self.tilt_height_m:
            return None
        dx, dy, dz = (float(v) for v in dhat_enu_m_s2)
        if not math.isfinite(dx + dy + dz):
            return None
        return math.atan2(math.hypot(dx, dy), max(g_m_s2 - dz, g_m_s2)) + math.radians(self.tilt_margin_deg)

    def feedback_scale(self, height_to_go_m: float) -> float:
        """Scale of the horizontal slopes ``height_to_go_m`` [m] above the landing height: 1 at
        ``height_m`` and above, ``feedback_end`` at 0 and below, a smoothstep between (1 for a
        height that is not a number)."""
        if not math.isfinite(height_to_go_m):
            return 1.0
        return feedback_ease(1.0, self.feedback_end, 1.0 - height_to_go_m / self.height_m)


@dataclass(frozen=True)
class StepConfig:
    """Options of :class:`ControlStep`; the defaults are the paper's loop (all stages off;
    ``ControlStep.for_vehicle`` with ``loop="auto"`` turns on the lift-off gate and the start-up
    blend of the vehicle files' loop).

    Thrust lag, prediction and rate limits are the controller's
    (:class:`~offboard_fxt.control.config.LoopOptions`, ``for_vehicle(loop=...)``).

    Attributes
    ----------
    liftoff : LiftOffGate or None
        Lift-off gating (None = the reference runs and the observer adapts from the start).
    rate_feedforward : bool
        Pass the controller's body-rate feed-forward (else zero rates).
    transport_delay_s : float or None
        Setpoint transport delay the runtime adds to the state age for ``delay_s`` (None = half
        the measured TIMESYNC round trip).
    startup : StartupBlend or None
        Start the reference the controller tracks at the state found when the loop engages
        (the first update in the air, or lift-off) and blend it into the caller's
        (:mod:`offboard_fxt.trajectory.blend`); None = track the caller's reference at once.
    landing : LandingApproach or None
        Soften the horizontal feedback over the landing's last decimetres and hold the tilt near
        the disturbance's lean nearest the ground, where the caller gives ``update`` a
        ``landing_height_m``; None = the gains and their tilt all the way down.
    """

    liftoff: LiftOffGate | None = None
    rate_feedforward: bool = False
    transport_delay_s: float | None = None
    startup: StartupBlend | None = None
    landing: LandingApproach | None = None


# ---------------------------------------------------------------------------------- outputs
@dataclass(frozen=True)
class StepDiagnostics:
    """What one step computed, for logs and plots (control-law.md symbols).

    Attributes
    ----------
    e, de : ndarray (3,)
        Position error ``p - p_d`` [m] and velocity error [m/s] (of the predicted state).
    s : ndarray (3,)
        Sliding variables.
    dhat : ndarray (3,)
        Observer disturbance estimate [m/s^2].
    khat : ndarray (3,)
        Observer adaptive gain (NaN without an adaptive observer).
    u : ndarray (3,)
        Virtual control ``U`` of eq (3) after its guards [m/s^2].
    predicted_by_s : float
        Horizon the controller predicted its state over [s] (0 without prediction).
    """

    e: np.ndarray
    de: np.ndarray
    s: np.ndarray
    dhat: np.ndarray
    khat: np.ndarray
    u: np.ndarray
    predicted_by_s: float = 0.0


@dataclass(frozen=True)
class StepOutput:
    """The setpoint of one step and what the runtime logs with it.

    Attributes
    ----------
    t_s : float
        Time of the state the step was computed for [s].
    q_wxyz : ndarray (4,)
        Commanded attitude, body FLU -> world ENU (the link converts it to NED/FRD).
    body_rate_flu_rad_s : ndarray (3,)
        Body-rate feed-forward [rad/s] (zeros unless ``rate_feedforward``).
    thrust_n : float
        Collective thrust sent [N] (after the thrust model's clamp).
    thrust_norm : float or None
        Normalized thrust to send, in the thrust model's range (None without a thrust model:
        the plant takes newtons).
    thrust_cmd_n : float
        Controller's thrust (rate limited there when configured) before the clamp [N].
    command : AttitudeThrustCommand
        The controller's raw command.
    valid : bool
        False when the controller could not produce a flyable output: do not send.
    saturated : bool
        A limit of the law or the link was active this step (eq (3) guards or the thrust clamp;
        a rate limit is setpoint shaping, reported in ``rate_limited`` only).
    guard_saturated, thrust_clamped : bool
        Which one.
    rate_limited : bool
        The controller's thrust or tilt rate limit acted (LoopOptions).
    lifted_off : bool
        Lift-off state the step used.
    diagnostics : StepDiagnostics
    observer_at_bound : bool
        After this step the observer's estimate sits at its clip ``dhat_max_m_s2`` or its
        adaptive gain at ``k_max`` on some axis (False without an observer or those bounds; per
        axis: :meth:`ControlStep.observer_at_bound`). Held there, the disturbance is more than
        the observer may absorb: on z, most often a hover thrust that is off.
    """

    t_s: float
    q_wxyz: np.ndarray
    body_rate_flu_rad_s: np.ndarray
    thrust_n: float
    thrust_norm: float | None
    thrust_cmd_n: float
    command: AttitudeThrustCommand
    valid: bool
    saturated: bool
    guard_saturated: bool
    thrust_clamped: bool
    rate_limited: bool
    lifted_off: bool
    diagnostics: StepDiagnostics
    observer_at_bound: bool = False

    def thrust_axis_enu(self) -> np.ndarray:
        """Commanded body up axis in the world frame (ENU), unit vector."""
        return np.array(frames.body_up_enu(self.q_wxyz))

    def tilt_rad(self) -> float:
        """Tilt of the commanded attitude: angle between body up and world up [rad]."""
        return tilt_of(self.q_wxyz)


def thrust_tilt_rad(acc_enu_m_s2, g_m_s2: float) -> np.ndarray:
    """Tilt needed to produce accelerations ``acc`` [m/s^2] (N, 3) or (3,) -> [rad].

    The angle between the thrust vector ``acc + g e3`` and the vertical: the one tilt notion of
    the project (eq (3)'s ``max_total_tilt_rad`` limits it; ``mission check`` compares the path's
    needs with it).
    """
    a = np.atleast_2d(np.asarray(acc_enu_m_s2, dtype=float))
    out = np.arctan2(np.hypot(a[:, 0], a[:, 1]), g_m_s2 + a[:, 2])
    return out if np.ndim(acc_enu_m_s2) > 1 else out[0]


def tilt_of(q_wxyz) -> float:
    """Tilt of an attitude: angle between body up and world up [rad]."""
    q = np.asarray(q_wxyz, dtype=float)
    w, x, y, z = q / math.sqrt(float(q @ q))
    r22 = 1.0 - 2.0 * (x * x + y * y)
    return math.acos(max(-1.0, min(1.0, r22)))


_NAN3 = np.full(3, math.nan)
_NAN3.setflags(write=False)
_ZERO3 = np.zeros(3)
_ZERO3.setflags(write=False)

Q_NORM_TOL = 1e-3
"""Largest deviation of a state's attitude quaternion from unit length [-] the step accepts (the
tolerance ArduPilot applies to the quaternions it is sent): an autopilot's or a simulator's
quaternion is unit to float precision, and a scaled one would tilt every thrust direction the
observer and the prediction compute (1.1 x a unit quaternion: 45 mm of steady error against a
2 m/s^2 force)."""

_WARMED: set[type] = set()
_BOUND_TOL = 1e-3
"""How close to its bound an observer quantity counts as at it (relative): the clip holds the
estimate exactly at ``dhat_max``, the gain approaches ``k_max`` asymptotically."""


def _observer_bounds(controller) -> tuple | None:
    """The controller's observer and the values at which its estimate (``|dhat|``) and its gain
    count as at their bounds (None for a bound it does not have); None without an observer."""
    obs = getattr(controller, "observer", None)
    params = getattr(obs, "params", None)
    if params is None:
        return None
    dmax, kmax = params.dhat_max_m_s2, params.k_max
    return (obs, None if dmax is None else dmax * (1.0 - _BOUND_TOL),
            None if kmax is None else kmax * (1.0 - _BOUND_TOL))


def _bound_flags(observer, dhat_at: float | None, k_at: float | None) -> tuple[list, list]:
    """Per axis: the observer's estimate at its clip, its gain at its bound (of
    :func:`_observer_bounds`). Floats, not array expressions: it runs every tick."""
    est = ([abs(v) >= dhat_at for v in observer.dhat.tolist()] if dhat_at is not None
           else [False] * 3)
    gain = ([v >= k_at for v in np.asarray(observer.khat).tolist()] if k_at is not None
            else [False] * 3)
    return est, gain


def _warm_up(controller: PositionController) -> None:
    """Run a throwaway copy of ``controller`` a few ticks so just-in-time compilation happens now.

    The first numba-compiled update takes about a second; inside a flight loop that would stall
    the setpoint stream. Compilation is process-wide, so once per controller class suffices.
    """
    cls = type(controller)
    if cls in _WARMED:
        return
    try:
        c = copy.deepcopy(controller)
    except Exception:  # a controller that cannot be copied compiles on its first real tick
        return
    state = VehicleState(t_s=0.0, pos_enu_m=(0.0, 0.0, 1.0), vel_enu_m_s=(0.0, 0.0, 0.0))
    ref = Reference(t_s=0.0, pos_enu_m=(0.1, -0.1, 1.2))
    c.reset(state, ref)
    for k in range(1, 4):
        c.update(0.01 * k, state, ref)
    _WARMED.add(cls)


# ---------------------------------------------------------------------------------- the step
class ControlStep:
    """One control step: (state, reference) -> setpoint + diagnostics.

    Pipeline: the controller, told the time its command acts when it predicts over the delay
    (its observer, thrust lag, prediction and rate limits inside; eq (3) of control-law.md
    limits the tilt once, total tilt keeping the vertical thrust, when the controller's
    ``Limits.max_total_tilt_rad`` is set, as :meth:`for_vehicle` does) -> the lift-off gate's
    ground ramp -> thrust model N -> normalized.

    Parameters
    ----------
    controller : PositionController
        Any position controller (FxT, FT, SMC, PID, geometric, ...).
    thrust : ThrustMap or None
        Force -> what the plant takes (:mod:`offboard_fxt.control.thrust`); None = newtons out,
        unclamped.
    config : StepConfig, optional
        Optional stages (default: today's behaviour).
    warm_up : bool
        Compile the controller's kernels now (default True).

    Examples
    --------
    See the documentation page "Embedding" (docs/embedding.md) and :meth:`for_vehicle`.
    """

    def __init__(self, controller: PositionController, thrust: ThrustMap | None = None,
                 config: StepConfig | None = None, *, warm_up: bool = True) -> None:
        self.controller = controller
        # the optional hooks (the protocols above), resolved once, not per tick
        self._freeze = _hook(controller, "freeze_adaptation")
        self._can_freeze = self._freeze is not None
        self._restart = _hook(controller, "restart")
        self._note = _hook(controller, "note_applied")
        self._note_axis = _axis_call(self._note) if self._note is not None else "none"
        self._set_scale = _hook(controller, "set_horizontal_slope_scale")
        # so is a property probed per tick; a controller's loop options and observer do not change
        self._predicts = bool(getattr(controller, "predicts_delay", False))
        self._bounds = _observer_bounds(controller)
        self.thrust = thrust
        self.config = config if config is not None else StepConfig()
        if warm_up:
            _warm_up(controller)
        self._started = False
        self._t_last = -math.inf
        self._t0 = math.nan
        self._lifted = True
        self._t_lift = math.nan
        self._frozen: bool | None = None
        self._blend: BlendOffset | None = None
        self._ramp_t0: float | None = None  # start of the horizontal feedback's ramp (StartupBlend)
        self._t_engage: float | None = None  # lift-off decision while its tilt limit opens
        self._tilt_cap_rad: float | None = None
        self._land_cap_rad: float | None = None
        self._landing_scaled = False  # the landing approach softened the last update
        self._ground_thrust_n = math.nan
        self._engaged = True
        self._anchor: np.ndarray | None = None
        self._ground_offset: np.ndarray | None = None
        self.saturated_ticks = 0
        self.ticks = 0

    # ------------------------------------------------------------------ construction
    @classmethod
    def for_vehicle(cls, controller: str = "fxt", *, mass_kg: float, g_m_s2: float = 9.81,
                    hover_thrust: float | None = None, thrust_max_n: float | None = None,
                    thrust_min_n: float | None = None, thr_min: float | None = None,
                    max_tilt_deg: float = 35.0, thrust_lag_s: float = 0.0,
                    attitude_tau_s: float | None = None, velocity_noise_m_s: float | None = None,
                    position_noise_m: float | None = None,
                    delay_s: float = 0.0, gains=None, observer=None, loop=None,
                    config: StepConfig | None = None) -> ControlStep:
        """A step for a vehicle, from the vehicle's data (the names of a vehicle file's
        ``vehicle:`` section, :data:`offboard_fxt.control.vehicle.VEHICLE_FIELDS`).

        By default it builds the recommended set-up, what the bundled vehicles fly: for ``fxt``
        the gains and observer of :func:`~offboard_fxt.control.tuning.flight_gains` for the
        vehicle's thrust lag, attitude time constant, velocity noise and delay, and the loop of
        the vehicle files (``loop="auto"``: motor lag in the observer, prediction over
        ``delay_s``, fused velocity, feed-forward lead, lift-off gate). The controller's thrust
        limits are exactly what the thrust model sends (so its observer's idea of the applied
        thrust is what is sent) and its tilt limit is the total tilt ``max_tilt_deg``, keeping the
        vertical thrust.

        Two thrust interfaces: with ``hover_thrust`` the output is a normalized thrust for an
        autopilot that assumes thrust linear in it (PX4, ArduPilot: ``out.thrust_norm``); without,
        the plant takes newtons (``out.thrust_n``, within ``[thrust_min_n, thrust_max_n]``) and
        ``thrust_max_n`` is required.

        Parameters
        ----------
        controller : str
            Controller name (``fxt``, ``ft``, ``smc``, ``pid``, ``geometric``, ...).
        mass_kg, g_m_s2 : float
            Vehicle mass [kg] and gravity [m/s^2].
        hover_thrust : float, optional
            Normalized thrust that holds 1 g (PX4 ``MPC_THR_HOVER``) in (0, 1); None = newtons out.
        thrust_max_n : float, optional
            The vehicle's thrust ceiling [N] (caps the normalized range below 1; required without
            ``hover_thrust``). It must exceed the weight.
        thrust_min_n : float, optional
            Lowest thrust sent in flight [N], below the weight (default
            :data:`~offboard_fxt.control.thrust.DEFAULT_FLOOR_HOVERS` of the weight).
        thr_min : float, optional
            Instead of ``thrust_min_n``: the autopilot's lowest normalized command (PX4
            ``MPC_THR_MIN``), below ``hover_thrust``.
        max_tilt_deg : float
            Largest total tilt of the commanded thrust axis [deg].
        thrust_lag_s : float
            First-order time constant of the thrust behind the command (motors) [s].
        attitude_tau_s : float, optional
            Time constant of the vehicle's attitude loop (63 % rise after a tilt step) [s]
            (None = :data:`~offboard_fxt.control.tuning.DEFAULT_ATTITUDE_TAU_S`).
        velocity_noise_m_s : float, optional
            Std of the velocity estimate's noise [m/s] (sizes the auto observer; 0 = an exact
            state, a simulator's own: the auto loop then trusts the velocity as is).
        position_noise_m : float, optional
            Noise of the position estimate [m] (the same 1 s fit): with the velocity noise it
            places the auto gains' outer pole and resolves ``velocity: auto``.
        delay_s : float
            The loop delay you will pass to :meth:`update` [s]: state age plus setpoint transport;
            ``T/2`` for a simulator that hands over its exact state and holds each command for its
            step ``T`` (definition: :mod:`offboard_fxt.control.vehicle`). With prediction the
            controller compensates it; without, the gain rule leaves room for it.
        gains : mapping, dataclass, "auto" or None
            ``"auto"`` (the default for ``fxt``) = the gain rule; a mapping overrides the
            controller's defaults (control-law.md section 13); None for other controllers = their
            defaults. ``"auto"`` for a controller other than ``fxt`` is an error.
        observer : mapping, ObserverParams, "auto" or None
            ``"auto"`` (the default for controllers with the observer) = the rule's observer; a
            mapping overrides the defaults. Any observer for ``pid`` is an error.
        loop : mapping, "auto", LoopOptions or None
            The ``loop:`` section of a vehicle or mission file (:data:`~offboard_fxt.control.vehicle.LOOP_FIELDS`:
            ``thrust_lag``, ``predict``, ``velocity``, ``feedforward_lead``, ``takeoff_gate``,
            ...) or ``"auto"`` (the default for the sliding-mode laws:
            :func:`~offboard_fxt.control.vehicle.recommended_loop`, the vehicle files' loop, with
            the velocity used as is when ``velocity_noise_m_s`` is 0, an exact state); the
            vehicle's ``thrust_lag_s`` and ``attitude_tau_s`` are filled in. A :class:`LoopOptions` is used
            as given, except that a zero ``attitude_tau_s`` used by the prediction or the lead is
            the vehicle's. Controller loop options for ``pid`` or ``geometric`` are an error.
        config : StepConfig, optional
            Optional stages (default: the loop's lift-off gate, start-up blend and transport
            delay).

        Returns
        -------
        ControlStep

        Raises
        ------
        ValueError
            A bad or contradictory value; the message starts with the field's name.
        """
        from offboard_fxt.control.config import LoopOptions, controller_entry
        from offboard_fxt.control.thrust import vehicle_thrust
        from offboard_fxt.control.vehicle import (
            LoopConfig,
            derived_gains,
            loop_config,
            recommended_loop,
            vehicle_spec,
        )

        data = dict(mass_kg=mass_kg, g_m_s2=g_m_s2, hover_thrust=hover_thrust,
                    thrust_max_n=thrust_max_n, thrust_min_n=thrust_min_n, max_tilt_deg=max_tilt_deg,
                    thrust_lag_s=thrust_lag_s, attitude_tau_s=attitude_tau_s,
                    velocity_noise_m_s=velocity_noise_m_s, position_noise_m=position_noise_m)
        for name, value in data.items():
            if value is not None:
                vehicle_spec(name).check(name, value)
        if not (isinstance(delay_s, int | float) and math.isfinite(delay_s) and delay_s >= 0):
            raise ValueError(f"delay_s: expected a number >= 0 [s], got {delay_s!r}")
        entry = controller_entry(controller)
        tm = vehicle_thrust(mass_kg=mass_kg, g_m_s2=g_m_s2, hover_thrust=hover_thrust,
                            thrust_max_n=thrust_max_n, thrust_min_n=thrust_min_n, thr_min=thr_min)
        if isinstance(loop, LoopOptions):
            opts = loop
            if (opts.predict or opts.feedforward_lead) and opts.attitude_tau_s == 0.0:
                opts = LoopConfig(options=opts).controller_options(0.0, attitude_tau_s)
                opts = dataclasses.replace(opts, thrust_lag_s=loop.thrust_lag_s)
            loop_cfg = LoopConfig(options=opts)
        else:
            if loop is None:
                loop = "auto" if entry.uses_loop else None
            if isinstance(loop, str) and loop == "auto":
                loop = recommended_loop(velocity_noise_m_s)
            loop_cfg = loop_config(loop).with_vehicle_noise(velocity_noise_m_s, position_noise_m)
            opts = loop_cfg.controller_options(thrust_lag_s, attitude_tau_s)
        if not entry.uses_loop and not loop_cfg.controller_ideal:
            raise ValueError(f"loop: controller {controller} cannot use the controller's loop "
                             "options (thrust_lag, predict, rate limits, velocity, "
                             "feedforward_lead, tilt_decouple); only the sliding-mode laws "
                             "implement them")
        if config is None:
            config = loop_cfg.step_config(thrust_lag_s=thrust_lag_s, velocity_noise_m_s=velocity_noise_m_s)
        elif loop_cfg.takeoff_gate:
            raise ValueError("loop.takeoff_gate: the lift-off gate is given twice (loop "
                             "takeoff_gate and config.liftoff); give one")
        if gains is None and controller == "fxt":
            gains = "auto"
        if isinstance(gains, str) and gains == "auto" and controller != "fxt":
            raise ValueError(f"gains: 'auto' is the FxT gain rule; controller {controller} takes "
                             "a mapping of its own gains or None (its defaults)")
        if observer is None and entry.uses_observer:
            observer = "auto"
        if observer is not None and not entry.uses_observer:
            raise ValueError(f"observer: controller {controller} has no disturbance observer; "
                             "give observer=None")
        auto_gains = isinstance(gains, str) and gains == "auto"
        auto_observer = isinstance(observer, str) and observer == "auto"
        if auto_gains or auto_observer:
            fg = derived_gains(thrust_lag_s, attitude_tau_s, velocity_noise_m_s, g_m_s2, loop_cfg,
                               delay_s, position_noise_m=position_noise_m)
            gains = fg.gains if auto_gains else gains
            observer = fg.observer if auto_observer else observer
        for name, value in (("gains", gains), ("observer", observer)):
            if isinstance(value, str):
                raise ValueError(f"{name}: expected a mapping of field -> value, 'auto' or None, "
                                 f"got {value!r}")
        ctrl = flight_controller(controller, mass_kg=mass_kg, g_m_s2=g_m_s2, gains=gains,
                                 observer=observer, max_tilt_rad=math.radians(max_tilt_deg),
                                 thrust=tm, loop=opts)
        return cls(ctrl, tm, config)

    @classmethod
    def from_vehicle(cls, vehicle: str, *, mission: str | None = None,
                     hover_thrust: float | None = None) -> ControlStep:
        """Exactly the step ``offboard-fxt fly --vehicle VEHICLE`` flies.

        Parameters
        ----------
        vehicle : str
            A bundled vehicle (``x500``, ``sih_quadx``, ``sih_quadx_ekf2``, ``arducopter_quad``), a
            vehicle file (the ``vehicle.yaml`` that ``offboard-fxt identify`` writes) or a plant airframe file.
        mission : str, optional
            A mission file whose controller, observer and loop sections are flown with the
            vehicle (as ``fly --mission MISSION --vehicle VEHICLE``); default: the vehicle file's
            own sections (those of the bundled vehicles are the shipped missions').
        hover_thrust : float, optional
            Override of the vehicle's hover thrust (``fly --hover-thrust``).

        Returns
        -------
        ControlStep

        Raises
        ------
        offboard_fxt.errors.ConfigError
            A file that cannot be read or a value out of range (naming file and field).
        """
        # reading files is the mission layer's; the step it builds is this class, as for fly
        from offboard_fxt.mission.build import vehicle_step

        return vehicle_step(vehicle, mission=mission, hover_thrust=hover_thrust)

    # ------------------------------------------------------------------ interface
    @property
    def started(self) -> bool:
        """True once :meth:`reset` ran (or the first :meth:`update` did)."""
        return self._started

    @property
    def predicts(self) -> bool:
        """True when the controller predicts its state over the delay (``LoopOptions.predict``):
        the caller should then sample the reference at the time the command acts (state time +
        ``delay_s``)."""
        return self._predicts

    @property
    def lifted_off(self) -> bool:
        """Lift-off state of the last update (always True without a :class:`LiftOffGate`)."""
        return self._lifted

    def reset(self, state: VehicleState, ref: Reference, *, lifted_off: bool = True) -> None:
        """Start (or restart) at ``state``: controller and observer reset, reference time zero.

        Parameters
        ----------
        state : VehicleState
            Measured state at the start.
        ref : Reference
            Reference at the start.
        lifted_off : bool
            Whether the vehicle is already flying (only read with a :class:`LiftOffGate`).
        """
        self.controller.reset(state, ref)
        self._started = True
        self._t0 = state.t_s
        self._t_last = state.t_s
        gate = self.config.liftoff
        self._lifted = True if gate is None else bool(lifted_off)
        self._t_lift = state.t_s if self._lifted else math.nan
        self._frozen = None
        self._blend = None
        self._ramp_t0 = None
        self._t_engage = self._tilt_cap_rad = self._land_cap_rad = None
        self._set_slope_scale(1.0)
        self._landing_scaled = False
        self._ground_thrust_n = math.nan
        self._engaged = self._lifted
        self._anchor = None
        self._ground_offset = None
        if self._lifted:
            self._start_blend(state, ref)
        self._gate_adaptation()

    def reference_time_s(self, t_s: float, lifted_off: bool = True,
                         start_at: Callable[[], float] | None = None) -> float:
        """Time along the trajectory [s] for the vehicle time ``t_s`` [s].

        ``t_s - t_start`` normally; with a :class:`LiftOffGate` holding the reference it stays 0
        until the first tick with ``lifted_off`` (then it is latched: a bounce does not pause the
        mission again) and counts from there, or from ``start_at()`` [s] (called once, at the
        latch: e.g. the take-off's time at the height the vehicle lifted off to,
        ``Trajectory.time_at_rise``).
        """
        gate = self.config.liftoff
        if not self._started:
            return 0.0
        if gate is None or not gate.hold_reference:
            return t_s - self._t0
        if not self._lifted and lifted_off:
            self._lifted = True
            self._t_lift = t_s - (max(0.0, float(start_at())) if start_at is not None else 0.0)
        if not self._lifted:
            return 0.0
        return max(0.0, t_s - self._t_lift)

    def update(self, state: VehicleState, ref: Reference, *, delay_s: float = 0.0,
               lifted_off: bool = True, landing_height_m: float | None = None) -> StepOutput:
        """Compute the setpoint for ``state``.

        Parameters
        ----------
        state : VehicleState
            Measured state (its ``t_s`` [s] drives the controller's integration).
        ref : Reference
            Reference at the time the setpoint will act.
        delay_s : float
            State age plus setpoint transport delay [s] (used only by a controller that
            predicts over it; a value that is not a finite positive number means no
            prediction on this tick).
        lifted_off : bool
            The vehicle is off the ground (used only with a :class:`LiftOffGate`; latched).
        landing_height_m : float or None
            In a landing: the reference's height above the landing height [m]
            (:meth:`~offboard_fxt.trajectory.trajectory.Trajectory.landing_height_at`; used only
            with a :class:`LandingApproach`); None outside one.

        Returns
        -------
        StepOutput
            ``valid`` False means: do not send (the last valid setpoint stays in force): a state
            or reference that is not finite, or a state quaternion off unit length by more than
            :data:`Q_NORM_TOL`, changes nothing in the step and gives an invalid output.

        Raises
        ------
        ValueError
            The state's time is before the last state's: the controller integrates over the
            state's time and cannot go back (call :meth:`reset` when the clock restarts).
        """
        cfg = self.config
        qw, qx, qy, qz = state.q_wxyz.tolist()
        if not abs(math.sqrt(qw * qw + qx * qx + qy * qy + qz * qz) - 1.0) <= Q_NORM_TOL:
            return self._invalid_output(state)  # NaN fails the test too
        if self._started and state.t_s < self._t_last:
            raise ValueError(f"ControlStep.update: the state's time {state.t_s:.6g} s is before the "
                             f"last state's {self._t_last:.6g} s; time must not go back (call reset() "
                             "when the clock restarts)")
        if not self._started:
            self.reset(state, ref, lifted_off=lifted_off)
        if math.isfinite(state.t_s):
            self._t_last = state.t_s
        if cfg.liftoff is not None and not self._lifted and lifted_off:
            self._lifted = True
            self._t_lift = state.t_s
        if self._lifted and not self._engaged:
            # first update off the ground (lift-off may have been latched by reference_time_s)
            self._engaged = True
            self._lift_off(state, ref)
        self._gate_adaptation()
        horizon = 0.0
        t_cmd = state.t_s
        if self._predicts and delay_s > 0.0 and math.isfinite(delay_s):
            # the controller predicts its own state over the delay (with the thrust it sent and
            # its disturbance estimate); it is told the time the command will act
            t_cmd = state.t_s + float(delay_s)
            horizon = float(delay_s)
        if self._anchor is not None:
            ref = dataclasses.replace(ref, pos_enu_m=ref.pos_enu_m + self._anchor)
        if self._blend is not None:
            if self._blend.active(t_cmd):
                ref = self._blended(ref, t_cmd)
            else:
                self._blend = None
        if self._ramp_t0 is not None or self._landing_scaled or (
                landing_height_m is not None and cfg.landing is not None):
            self._scale_feedback(t_cmd, landing_height_m)
        cmd = self.controller.update(t_cmd, state, ref)
        gate = cfg.liftoff
        ramped = False
        if gate is not None and gate.thrust_ramp_s is not None and not self._lifted and cmd.valid:
            ramped = True
            hover_n = getattr(self.thrust, "hover_force_n", None)
            if hover_n is None:
                hover_n = self.controller.mass_kg * self.controller.g_m_s2
            thrust_gnd = gate.ramp_thrust_n(float(hover_n), state.t_s - self._t0)
            roll, pitch = self._ground_attitude(state, ref, thrust_gnd / float(hover_n))
            cmd = AttitudeThrustCommand(
                t_s=cmd.t_s, q_wxyz=frames.euler_zyx_to_quat(roll, pitch, ref.yaw_rad),
                thrust_n=thrust_gnd, body_rate_flu_rad_s=np.zeros(3),
                accel_cmd_enu_m_s2=cmd.accel_cmd_enu_m_s2, valid=True, saturated=False)
            if self._note is not None:
                self._note(thrust_gnd)
            self._ground_thrust_n = thrust_gnd
            self._ground_offset = self._ground_offset_now(state, ref)

        if self._t_engage is not None and not ramped and cmd.valid:
            cmd = self._liftoff_tilt(cmd, state.t_s, ref.yaw_rad)
        self._land_cap_rad = None
        if landing_height_m is not None and cfg.landing is not None and self._lifted and cmd.valid:
            cmd = self._landing_tilt(cmd, float(landing_height_m), ref.yaw_rad)

        # one sum per field: finite only if every term is (cheaper than np.isfinite per field;
        # on a few numbers the sum of tolist() is cheaper than numpy's sum)
        valid = bool(cmd.valid) and math.isfinite(
            cmd.thrust_n + sum(cmd.q_wxyz.tolist()) + sum(cmd.accel_cmd_enu_m_s2.tolist())
            + sum(cmd.body_rate_flu_rad_s.tolist()))
        d = self.controller.diagnostics
        obs = getattr(self.controller, "observer", None)
        khat = getattr(obs, "khat", None)
        diag = StepDiagnostics(d.err_pos_enu_m, d.err_vel_enu_m_s, d.sliding, d.dhat_enu_m_s2,
                               _NAN3 if khat is None else np.array(khat, dtype=float),
                               d.accel_cmd_enu_m_s2, horizon)
        at_bound = False
        if self._bounds is not None:
            est, gain = _bound_flags(*self._bounds)
            at_bound = any(est) or any(gain)
        q = cmd.q_wxyz
        thrust_n = cmd.thrust_n
        rate_limited = not ramped and bool(getattr(d, "rate_limited", False))
        u_norm: float | None = None
        clamped = False
        if valid and self.thrust is not None:
            u_norm, clamped = self.thrust.to_normalized(thrust_n)
            u_norm = float(u_norm)
            thrust_n = float(self.thrust.to_newton(u_norm))
        rates = cmd.body_rate_flu_rad_s if cfg.rate_feedforward else _ZERO3
        sat = bool(cmd.saturated) or clamped
        if valid:
            self.ticks += 1
            if sat:
                self.saturated_ticks += 1
        return StepOutput(
            t_s=state.t_s, q_wxyz=q, body_rate_flu_rad_s=rates, thrust_n=float(thrust_n),
            thrust_norm=u_norm, thrust_cmd_n=cmd.thrust_n, command=cmd, valid=valid, saturated=sat,
            guard_saturated=bool(cmd.saturated), thrust_clamped=clamped, rate_limited=rate_limited,
            lifted_off=self._lifted, diagnostics=diag, observer_at_bound=at_bound,
        )

    def _invalid_output(self, state: VehicleState) -> StepOutput:
        """The output for a state the step refuses (nothing in the step moves)."""
        self._land_cap_rad = None
        hover_n = self.controller.mass_kg * self.controller.g_m_s2
        t = state.t_s if math.isfinite(state.t_s) else 0.0
        cmd = AttitudeThrustCommand(t_s=t, q_wxyz=np.array([1.0, 0.0, 0.0, 0.0]), thrust_n=hover_n,
                                    valid=False)
        diag = StepDiagnostics(_NAN3, _NAN3, _NAN3, _NAN3, _NAN3, _NAN3, 0.0)
        return StepOutput(
            t_s=t, q_wxyz=cmd.q_wxyz, body_rate_flu_rad_s=_ZERO3, thrust_n=hover_n, thrust_norm=None,
            thrust_cmd_n=hover_n, command=cmd, valid=False, saturated=False, guard_saturated=False,
            thrust_clamped=False, rate_limited=False, lifted_off=self._lifted, diagnostics=diag,
            observer_at_bound=False)

    def observer_at_bound(self) -> tuple[np.ndarray, np.ndarray]:
        """Where the observer sits at its bounds after the last update.

        Returns
        -------
        estimate, gain : ndarray of bool (3,)
            Per axis (ENU): the disturbance estimate at its clip ``dhat_max_m_s2``, the adaptive
            gain at ``k_max`` (within 0.1 %; all False without those bounds or an observer). An
            estimate held at its clip means the disturbance is larger than the observer may
            absorb: on z, most often a hover thrust off by more than ``dhat_max / g`` of itself.
        """
        if self._bounds is None:
            return np.zeros(3, dtype=bool), np.zeros(3, dtype=bool)
        est, gain = _bound_flags(*self._bounds)
        return np.array(est, dtype=bool), np.array(gain, dtype=bool)

    @property
    def reference_offset_enu_m(self) -> np.ndarray:
        """Shift of the caller's reference [m] against which the mission's error is reported.

        From lift-off: the estimate's horizontal drift on the ground, latched then (z 0).
        Before lift-off: the reference the loop would engage on if the vehicle lifted off now
        (the horizontal drift so far and the estimate's height against the held reference), so
        the error reported on the ground is not the estimator's wander while the vehicle stands
        (the ground phase is judged by its tilt and lift-off time). Zeros without a lift-off
        gate; the horizontal part zero beyond ``drift_max_m``."""
        if self._anchor is not None:
            return self._anchor
        if not self._lifted and self._ground_offset is not None:
            return self._ground_offset
        return _ZERO3

    @property
    def liftoff_tilt_limit_rad(self) -> float | None:
        """The lift-off tilt limit the last update was held to [rad] (:meth:`LiftOffGate.liftoff_tilt_limit_rad`),
        None once it has opened to the controller's own limit, or where there was none (an
        engagement in the air, no lift-off gate)."""
        return self._tilt_cap_rad

    @property
    def landing_tilt_limit_rad(self) -> float | None:
        """The landing approach's tilt limit the last update was held to [rad]
        (:meth:`LandingApproach.tilt_limit_rad`), None where it did not act."""
        return self._land_cap_rad

    @property
    def horizontal_slope_scale(self) -> float:
        """Scale of the horizontal feedback's slopes in the last update (the start-up ramp of
        :class:`StartupBlend` or the :class:`LandingApproach`, the softer; 1 outside both, and
        for a controller without such a scale)."""
        if self._set_scale is None:
            return 1.0
        return float(getattr(self.controller, "horizontal_slope_scale", 1.0))

    @property
    def blend(self) -> BlendOffset | None:
        """The start-up offset being blended out (None when none is active)."""
        return self._blend

    # ------------------------------------------------------------------ internals
    def _lift_off(self, state: VehicleState, ref: Reference) -> None:
        """The vehicle has left the ground: the loop starts from the state it finds, with the
        ground ramp's thrust applied, and nothing stored on the ground (estimate, adaptation,
        filters) carries over."""
        thrust = self._ground_thrust_n
        self._t_engage = state.t_s
        drift = self._ground_drift(state, ref)
        self._ground_offset = None
        if math.isfinite(thrust) and drift is not None:
            # the ground held the vehicle where it stood: what the estimate moved horizontally
            # meanwhile is its drift, and the mission is flown from where the vehicle lifts off
            self._anchor = drift
            ref = dataclasses.replace(ref, pos_enu_m=ref.pos_enu_m + drift)
        if self._restart is not None and math.isfinite(thrust):
            self._restart(state, ref, thrust)
        else:
            self.controller.reset(state, ref)
        self._ground_thrust_n = math.nan
        self._start_blend(state, ref)

    def _ground_attitude(self, state: VehicleState, ref: Reference, hover_frac: float) -> tuple[float, float]:
        """Roll and pitch before lift-off [rad]: level, or, once the ramp is past its knee (the
        ground can no longer hold a sideways force), a tilt of at most ``ground_tilt_max_deg``
        against the horizontal velocity."""
        gate = self.config.liftoff
        if gate.ground_tilt_max_deg <= 0.0 or hover_frac < gate.ramp_knee - 1e-9:
            return 0.0, 0.0
        ax = -float(state.vel_enu_m_s[0]) / gate.ground_vel_tau_s
        ay = -float(state.vel_enu_m_s[1]) / gate.ground_vel_tau_s
        # Eq (3)'s map with only its total-tilt guard: the horizontal demand scaled into the tilt
        # budget, the vertical kept (thrust is the ramp's, not this map's)
        deg, lim = self.__dict__.get("_ground_lim", (None, None))
        if deg != gate.ground_tilt_max_deg:  # built once per budget: no allocation per tick
            lim = np.array([0.5 * math.pi, -math.inf, 0.0, math.inf, math.radians(gate.ground_tilt_max_deg)])
            self._ground_lim = (gate.ground_tilt_max_deg, lim)
        _, roll, pitch, *_ = thrust_map(ax, ay, 0.0, ref.yaw_rad, 1.0, self.controller.g_m_s2, lim)
        if not math.isfinite(roll + pitch):
            return 0.0, 0.0
        return roll, pitch

    def _ground_drift(self, state: VehicleState, ref: Reference) -> np.ndarray | None:
        """The estimate's horizontal move from the held reference while the ground holds the
        vehicle [m] (ENU, z 0), or None beyond ``drift_max_m`` (then it is not taken for drift)."""
        drift = np.array([state.pos_enu_m[0] - ref.pos_enu_m[0], state.pos_enu_m[1] - ref.pos_enu_m[1], 0.0])
        if float(np.hypot(drift[0], drift[1])) <= self.config.liftoff.drift_max_m:
            return drift
        return None

    def _ground_offset_now(self, state: VehicleState, ref: Reference) -> np.ndarray:
        """Before lift-off, the reference the loop would engage on, as a shift of the held one
        [m]: the horizontal drift (:meth:`_ground_drift`; zero beyond ``drift_max_m``, a real
        offset the start-up blend closes) and the estimate's height against the held reference
        within ``drift_max_m`` (at lift-off the mission clock starts where the take-off reaches
        that height, ``Trajectory.time_at_rise``, whatever the horizontal offset)."""
        drift = self._ground_drift(state, ref)
        if drift is None:
            drift = np.zeros(3)
        dz = float(state.pos_enu_m[2] - ref.pos_enu_m[2])
        cap = self.config.liftoff.drift_max_m
        drift[2] = min(cap, max(-cap, dz))
        return drift

    def _liftoff_tilt(self, cmd: AttitudeThrustCommand, t_s: float, yaw_rad: float) -> AttitudeThrustCommand:
        """``cmd`` with its thrust axis tilted at most the lift-off limit
        (:meth:`LiftOffGate.liftoff_tilt_limit_rad`; it opens to the controller's own limit, 90
        deg for a controller without one): the horizontal direction and the vertical force
        kept, as eq (3)'s total-tilt guard keeps them, and the controller told what was sent."""
        gate = self.config.liftoff
        lim = getattr(self.controller, "limits", None)
        max_rad = 0.5 * math.pi
        if lim is not None:
            max_rad = lim.max_total_tilt_rad if lim.max_total_tilt_rad is not None else lim.max_tilt_rad
        cap = gate.liftoff_tilt_limit_rad(t_s - self._t_engage, max_rad)
        if cap >= max_rad:
            self._t_engage = None
            self._tilt_cap_rad = None
            return cmd
        self._tilt_cap_rad = cap
        return self._tilt_within(cmd, cap, yaw_rad, lim)

    def _landing_tilt(self, cmd: AttitudeThrustCommand, height_to_go_m: float, yaw_rad: float) -> AttitudeThrustCommand:
        """``cmd`` within the landing approach's tilt limit (:meth:`LandingApproach.tilt_limit_rad`
        of the observer's estimate; unchanged for a controller without an observer)."""
        dhat = getattr(getattr(self.controller, "diagnostics", None), "dhat_enu_m_s2", None)
        if getattr(self.controller, "observer", None) is None or dhat is None:
            return cmd
        cap = self.config.landing.tilt_limit_rad(height_to_go_m, dhat, self.controller.g_m_s2)
        if cap is None:
            return cmd
        self._land_cap_rad = cap
        return self._tilt_within(cmd, cap, yaw_rad, getattr(self.controller, "limits", None))

    def _tilt_within(self, cmd: AttitudeThrustCommand, cap: float, yaw_rad: float, lim) -> AttitudeThrustCommand:
        """``cmd`` with its thrust axis tilted at most ``cap`` [rad]: the horizontal direction
        and the vertical force kept, as eq (3)'s total-tilt guard keeps them, and the controller
        told what was sent."""
        zx, zy, zz = frames.body_up_enu(cmd.q_wxyz)
        h = math.hypot(zx, zy)
        if h == 0.0 or not math.atan2(h, zz) > cap:  # within, or not a number: left as it is
            return cmd
        # the same horizontal direction at the limit's tilt, the same vertical force
        sc, cc = math.sin(cap), math.cos(cap)
        axis = (zx / h * sc, zy / h * sc, cc)
        roll, pitch = frames.roll_pitch_of_axis(*axis, yaw_rad)
        thrust_n = cmd.thrust_n * zz / cc
        if lim is not None:
            thrust_n = max(thrust_n, lim.thrust_min_n)
        if self._note is not None:
            if self._note_axis == "keyword":
                self._note(thrust_n, axis=axis)
            elif self._note_axis == "positional":
                self._note(thrust_n, axis)
            else:
                self._note(thrust_n)
        return dataclasses.replace(cmd, q_wxyz=frames.euler_zyx_to_quat(roll, pitch, yaw_rad), thrust_n=thrust_n,
                                   body_rate_flu_rad_s=np.zeros(3))

    def _scale_feedback(self, t_cmd: float, landing_height_m: float | None) -> None:
        """The horizontal slopes' scale of this tick: the start-up ramp's and the landing
        approach's, the softer of the two (1 once neither acts)."""
        f = 1.0
        if self._ramp_t0 is not None:
            f = self.config.startup.feedback_scale(t_cmd - self._ramp_t0)
            if f >= 1.0:
                f, self._ramp_t0 = 1.0, None
        land = self.config.landing
        if land is not None and landing_height_m is not None:
            f = min(f, land.feedback_scale(float(landing_height_m)))
        self._landing_scaled = f < 1.0 and self._ramp_t0 is None
        self._set_slope_scale(f)

    def _set_slope_scale(self, frac: float) -> None:
        if self._set_scale is not None:
            self._set_scale(frac)

    def _start_blend(self, state: VehicleState, ref: Reference) -> None:
        blend = self.config.startup
        if blend is None:
            return
        if blend.feedback_start < 1.0:
            self._ramp_t0 = state.t_s
            self._set_slope_scale(blend.feedback_start)
        self._blend = blend.offset(state.t_s, state.pos_enu_m - ref.pos_enu_m,
                                   state.vel_enu_m_s - ref.vel_enu_m_s)

    def _blended(self, ref: Reference, t_s: float) -> Reference:
        dp, dv, da, dj = self._blend.eval(t_s)
        return Reference(t_s=ref.t_s, pos_enu_m=ref.pos_enu_m + dp, vel_enu_m_s=ref.vel_enu_m_s + dv,
                         acc_enu_m_s2=ref.acc_enu_m_s2 + da, yaw_rad=ref.yaw_rad,
                         yaw_rate_rad_s=ref.yaw_rate_rad_s, yaw_acc_rad_s2=ref.yaw_acc_rad_s2,
                         jerk_enu_m_s3=ref.jerk_enu_m_s3 + dj)

    def _gate_adaptation(self) -> None:
        frozen = not self._lifted
        if frozen == self._frozen:
            return  # nothing changed: the per-tick cost is one comparison
        gate = self.config.liftoff
        if gate is None or not gate.freeze_adaptation or not self._can_freeze:
            self._frozen = frozen
            return
        if frozen != self._frozen:
            self._freeze(frozen)
            self._frozen = frozen


def flight_limits(max_tilt_rad: float, thrust: ThrustMap, thr_min: float | None = None,
                  thr_max: float | None = None) -> dict:
    """Controller guards for flight: total tilt ``max_tilt_rad`` and the thrust model's range.

    Parameters
    ----------
    max_tilt_rad : float
        Total tilt limit [rad] (also the per-angle field, which the total limit makes inactive).
    thrust : ThrustMap
        Thrust model with ``thr_min``/``thr_max`` attributes (or give them).
    thr_min, thr_max : float, optional
        Normalized range (default: the model's).

    Returns
    -------
    dict
        ``Limits`` fields: the controller clips to exactly what the link can send, so the
        observer's idea of the applied thrust is what was applied (no windup against the clamp).
    """
    lo = thrust.thr_min if thr_min is None else thr_min
    hi = thrust.thr_max if thr_max is None else thr_max
    return {"max_tilt_rad": max_tilt_rad, "max_total_tilt_rad": max_tilt_rad,
            "thrust_min_n": thrust.to_newton(lo), "thrust_max_n": thrust.to_newton(hi)}


_PID_VEHICLE_FIELDS = ("thr_hover", "thr_min", "thr_max")


def _pid_gains(gains, thrust: ThrustMap, max_tilt_rad: float):
    """PX4-style gains whose hover thrust and thrust range are the vehicle's thrust model's (they
    are vehicle data, not gains); a mapping that states a different one is an error."""
    from offboard_fxt.control.config import gain_class, make_gains

    vehicle = {"thr_hover": float(thrust.hover_thrust), "thr_min": float(thrust.thr_min),
               "thr_max": float(thrust.thr_max)}
    if gains is None or isinstance(gains, dict):
        aliases = getattr(gain_class("pid"), "ALIASES", {})
        for key, value in (gains or {}).items():
            name = aliases.get(key, key)
            if (name in vehicle and isinstance(value, int | float)
                    and abs(float(value) - vehicle[name]) > 1e-9):
                raise ValueError(f"{key}: {value!r} differs from the vehicle's {vehicle[name]:.4g} "
                                 "(the thrust model's hover thrust and range; give the vehicle's "
                                 "hover_thrust / thrust limits instead)")
    g = make_gains("pid", gains)
    g = dataclasses.replace(g, **vehicle)
    cap = math.degrees(max_tilt_rad)
    if g.tilt_max_deg > cap:
        g = dataclasses.replace(g, tilt_max_deg=cap)
    return g


def flight_controller(name: str, *, mass_kg: float, g_m_s2: float, gains=None, observer=None,
                      max_tilt_rad: float, thrust: ThrustMap, loop=None) -> PositionController:
    """A position controller whose own guards are the flight's limits (the one place they apply).

    Parameters
    ----------
    name : str
        Controller name.
    mass_kg, g_m_s2 : float
        Mass [kg] and gravity [m/s^2].
    gains, observer : mapping or dataclass, optional
        Overrides of the defaults.
    max_tilt_rad : float
        Total tilt limit [rad].
    thrust : ThrustMap
        Thrust model (its ``thr_min``/``thr_max`` give the thrust range).
    loop : LoopOptions or mapping, optional
        Thrust lag, prediction, rate limits, velocity source of the sliding-mode laws
        (None = the paper's ideal loop); an error for a controller that does not implement them.

    Returns
    -------
    PositionController
        The sliding-mode laws and the geometric one get :func:`flight_limits`; PX4's PID gets
        the thrust model's hover thrust and range (``thr_hover``, ``thr_min``, ``thr_max``) and
        keeps its own tilt gain, capped at ``max_tilt_rad`` (it limits the total tilt too).
    """
    from offboard_fxt.control.factory import make_position_controller

    if name == "pid":
        gains = _pid_gains(gains, thrust, max_tilt_rad)
    return make_position_controller(name, mass_kg=mass_kg, g_m_s2=g_m_s2, gains=gains,
                                    observer=observer, limits=flight_limits(max_tilt_rad, thrust),
                                    loop=loop)


MakeStep = Callable[[], ControlStep]
"""A builder of fresh steps (one per flight)."""
