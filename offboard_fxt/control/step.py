"""One control step: state + reference -> setpoint + diagnostics, the same for every runtime.

The MAVLink flight (:mod:`offboard_fxt.runtime.flight`), the in-process flight
(:mod:`offboard_fxt.runtime.inprocess`) and the discrete simulator
(:mod:`offboard_fxt.sim.closed_loop`) all call :meth:`ControlStep.update` once per state sample,
so the per-tick pipeline exists once::

    state --(optional predictor over the delay)--> controller (observer inside, eq (3) with the
    tilt limited once) --(optional rate limits)--> thrust model N -> normalized --> StepOutput

Pure: no sockets, clocks, threads or prints. Every stage that changes today's behaviour is off by
default (:class:`StepConfig`), so the paper study and the shipped missions fly as before unless a
mission asks for it.

Hooks for robustness policies (the policies themselves live with the controllers):

* ``predictor`` -- a :class:`StatePredictor` moves the measured state forward by the delay the
  caller hands to :meth:`ControlStep.update` (state age + setpoint transport delay).
* ``applied_thrust`` -- an :class:`AppliedThrustLag` turns the thrust actually *sent* into the
  thrust the vehicle is taken to apply (first-order lag); the result is handed to a controller
  implementing :class:`AppliedThrustSink` before its update.
* ``liftoff`` -- a :class:`LiftOffGate`: while the vehicle has not lifted off the reference time
  holds (:meth:`ControlStep.reference_time_s`) and a controller implementing
  :class:`AdaptationGate` is told to freeze its adaptation.
* ``rate_limits`` -- :class:`RateLimits` on the sent thrust and on the commanded tilt.
"""

from __future__ import annotations

import copy
import dataclasses
import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Protocol, runtime_checkable

import numpy as np

from offboard_fxt import frames
from offboard_fxt.control.base import PositionController
from offboard_fxt.types import AttitudeThrustCommand, Reference, VehicleState

__all__ = [
    "AdaptationGate",
    "AppliedThrustLag",
    "AppliedThrustSink",
    "ControlStep",
    "LiftOffGate",
    "RateLimits",
    "StatePredictor",
    "StepConfig",
    "StepDiagnostics",
    "StepOutput",
    "ThrustMap",
    "predict_constant_velocity",
    "thrust_tilt_rad",
    "tilt_of",
]


# ---------------------------------------------------------------------------------- interfaces
class ThrustMap(Protocol):
    """Collective force [N] <-> the autopilot's normalized thrust (e.g. ``link.thrust.ThrustModel``)."""

    def to_normalized(self, thrust_n: float) -> tuple[float, bool]:
        """Normalized command and whether it was clamped."""
        ...

    def to_newton(self, u: float) -> float:
        """Force [N] the model predicts for ``u``."""
        ...


class StatePredictor(Protocol):
    """Moves a measured state forward in time (delay compensation)."""

    def __call__(self, state: VehicleState, delay_s: float) -> VehicleState:
        """The state predicted ``delay_s`` [s] after ``state`` (same ``t_s`` is fine)."""
        ...


@runtime_checkable
class AppliedThrustSink(Protocol):
    """A controller that accepts the thrust the vehicle applied since its last update.

    Without it, the controller's observer takes its own previous command as applied.
    """

    def set_applied_thrust_n(self, thrust_n: float) -> None:
        """Thrust [N] applied along body up over the interval ending at the next update."""
        ...


@runtime_checkable
class AdaptationGate(Protocol):
    """A controller whose observer adaptation can be frozen (on the ground, before lift-off)."""

    def freeze_adaptation(self, frozen: bool) -> None:
        """Freeze (True) or release (False) the adaptive gain's integration."""
        ...


def predict_constant_velocity(state: VehicleState, delay_s: float) -> VehicleState:
    """Constant-velocity prediction: ``p + v delay``, velocity and attitude unchanged.

    Parameters
    ----------
    state : VehicleState
        Measured state.
    delay_s : float
        Prediction horizon [s] (negative or non-finite values predict nothing).

    Returns
    -------
    VehicleState
        Same ``t_s``: the controller still integrates with the measurement's time stamps.
    """
    if not (delay_s > 0.0 and math.isfinite(delay_s)):
        return state
    return VehicleState(state.t_s, state.pos_enu_m + state.vel_enu_m_s * delay_s, state.vel_enu_m_s,
                        state.q_wxyz, state.omega_flu_rad_s)


# ---------------------------------------------------------------------------------- configuration
@dataclass(frozen=True)
class RateLimits:
    """Largest change of the sent setpoint per second (None = unlimited, the paper's setting).

    Attributes
    ----------
    thrust_n_per_s : float or None
        Largest ``|dT/dt|`` of the sent collective thrust [N/s].
    tilt_rad_per_s : float or None
        Largest angular rate of the commanded thrust axis (body up) [rad/s]; the heading is
        kept. The axis moves on the great circle towards its target, so it stays inside the tilt
        cone whenever both ends are (a cone under 90 deg is geodesically convex).
    """

    thrust_n_per_s: float | None = None
    tilt_rad_per_s: float | None = None

    def __post_init__(self) -> None:
        for name in ("thrust_n_per_s", "tilt_rad_per_s"):
            v = getattr(self, name)
            if v is not None and not (isinstance(v, int | float) and math.isfinite(v) and v > 0):
                raise ValueError(f"RateLimits.{name} must be a positive finite number or None, got {v!r}")

    @property
    def active(self) -> bool:
        """True when any limit is set."""
        return self.thrust_n_per_s is not None or self.tilt_rad_per_s is not None


@dataclass(frozen=True)
class AppliedThrustLag:
    """First-order lag from the sent thrust to the thrust the vehicle applies.

    ``T_applied' = (T_sent - T_applied) / time_constant_s``, integrated exactly over each tick
    with the previous sent thrust held (zero-order hold).

    Attributes
    ----------
    time_constant_s : float
        Motor/thrust time constant [s] (the vehicle section's); 0 = the thrust is applied at once.
    """

    time_constant_s: float = 0.0

    def __post_init__(self) -> None:
        v = self.time_constant_s
        if not (isinstance(v, int | float) and math.isfinite(v) and v >= 0):
            raise ValueError(f"AppliedThrustLag.time_constant_s must be finite and >= 0, got {v!r}")

    def advance(self, applied_n: float, sent_n: float, dt_s: float) -> float:
        """Applied thrust [N] after ``dt_s`` [s] of ``sent_n`` held, starting from ``applied_n``."""
        if self.time_constant_s <= 0.0 or not dt_s > 0.0:
            return sent_n if self.time_constant_s <= 0.0 else applied_n
        a = math.exp(-dt_s / self.time_constant_s)
        return sent_n + (applied_n - sent_n) * a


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
    """

    hold_reference: bool = True
    freeze_adaptation: bool = True
    thrust_ramp_s: float | None = None
    ramp_from: float = 0.5
    ramp_to: float = 1.3

    def ramp_thrust_n(self, hover_n: float, since_s: float) -> float:
        """Ground thrust before lift-off: from ``ramp_from`` to ``ramp_to`` hover thrusts over
        ``thrust_ramp_s`` [N] (a thrust that moves the vehicle whatever its true hover, as PX4's
        MPC_TKO_RAMP_T does)."""
        f = min(1.0, max(0.0, since_s / self.thrust_ramp_s))
        return hover_n * (self.ramp_from + (self.ramp_to - self.ramp_from) * f)


@dataclass(frozen=True)
class StepConfig:
    """Options of :class:`ControlStep`; the defaults are today's behaviour (all stages off).

    Attributes
    ----------
    predictor : StatePredictor or None
        Delay compensation (None = use the measured state as is).
    applied_thrust : AppliedThrustLag or None
        Applied-thrust model handed to the controller (None = the controller's own assumption:
        its previous command, applied at once).
    liftoff : LiftOffGate or None
        Lift-off gating (None = the reference runs and the observer adapts from the start).
    rate_limits : RateLimits
        Setpoint rate limits (default: none).
    rate_feedforward : bool
        Pass the controller's body-rate feed-forward (else zero rates).
    transport_delay_s : float or None
        Setpoint transport delay the runtime adds to the state age for ``delay_s`` (None = half
        the measured TIMESYNC round trip).
    """

    predictor: StatePredictor | None = None
    applied_thrust: AppliedThrustLag | None = None
    liftoff: LiftOffGate | None = None
    rate_limits: RateLimits = field(default_factory=RateLimits)
    rate_feedforward: bool = False
    transport_delay_s: float | None = None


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
    applied_thrust_n : float
        Thrust handed to the controller as applied [N] (NaN when no model is configured).
    predicted_by_s : float
        Horizon the state was predicted over [s] (0 without a predictor).
    """

    e: np.ndarray
    de: np.ndarray
    s: np.ndarray
    dhat: np.ndarray
    khat: np.ndarray
    u: np.ndarray
    applied_thrust_n: float = math.nan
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
        Collective thrust sent [N] (after the rate limit and the thrust model's clamp).
    thrust_norm : float or None
        Normalized thrust to send, in the thrust model's range (None without a thrust model:
        the plant takes newtons).
    thrust_cmd_n : float
        Controller's thrust before the rate limit and clamp [N].
    command : AttitudeThrustCommand
        The controller's raw command.
    valid : bool
        False when the controller could not produce a flyable output: do not send.
    saturated : bool
        Any limit active this step (eq (3) guards, thrust clamp or a rate limit).
    guard_saturated, thrust_clamped, rate_limited : bool
        Which one.
    lifted_off : bool
        Lift-off state the step used.
    diagnostics : StepDiagnostics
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

    def thrust_axis_enu(self) -> np.ndarray:
        """Commanded body up axis in the world frame (ENU), unit vector."""
        w, x, y, z = self.q_wxyz
        return np.array([2.0 * (x * z + w * y), 2.0 * (y * z - w * x), 1.0 - 2.0 * (x * x + y * y)])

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
_WARMED: set[type] = set()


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

    Pipeline: optional state prediction -> applied-thrust hand-over -> the controller (its
    observer inside; eq (3) of control-law.md limits the tilt once, total tilt keeping the
    vertical thrust, when the controller's ``Limits.max_total_tilt_rad`` is set, as
    :meth:`for_vehicle` does) -> optional rate limits -> thrust model N -> normalized.

    Parameters
    ----------
    controller : PositionController
        Any position controller (FxT, FT, SMC, PID, geometric, ...).
    thrust : ThrustMap or None
        Force -> normalized thrust (``offboard_fxt.link.thrust.ThrustModel``); None = newtons out.
    config : StepConfig, optional
        Optional stages (default: today's behaviour).
    warm_up : bool
        Compile the controller's kernels now (default True).

    Examples
    --------
    See the README section "Embedding" and :meth:`for_vehicle`.
    """

    def __init__(self, controller: PositionController, thrust: ThrustMap | None = None,
                 config: StepConfig | None = None, *, warm_up: bool = True) -> None:
        self.controller = controller
        self.thrust = thrust
        self.config = config if config is not None else StepConfig()
        if warm_up:
            _warm_up(controller)
        self._started = False
        self._t0 = math.nan
        self._lifted = True
        self._t_lift = math.nan
        self._t_prev = math.nan
        self._sent_n = math.nan
        self._applied_n = math.nan
        self._zb_sent: np.ndarray | None = None
        self._frozen: bool | None = None
        self.saturated_ticks = 0
        self.ticks = 0

    # ------------------------------------------------------------------ construction
    @classmethod
    def for_vehicle(cls, controller: str = "fxt", *, mass_kg: float, hover_thrust: float,
                    max_tilt_deg: float = 35.0, g_m_s2: float = 9.81, thrust_max_n: float | None = None,
                    thr_min: float = 0.12, gains=None, observer=None,
                    config: StepConfig | None = None) -> ControlStep:
        """A step for a vehicle flown through a hover-thrust autopilot interface (PX4, ArduPilot).

        The controller's thrust limits are set to exactly what the thrust model can send (so
        its observer's idea of the applied thrust is what is sent) and its tilt limit is the
        total tilt ``max_tilt_deg``, keeping the vertical thrust.

        Parameters
        ----------
        controller : str
            Controller name (``fxt``, ``ft``, ``smc``, ``pid``, ``geometric``, ...).
        mass_kg : float
            Vehicle mass [kg].
        hover_thrust : float
            Normalized thrust that holds 1 g (PX4 ``MPC_THR_HOVER``) in (0, 1).
        max_tilt_deg : float
            Largest total tilt of the commanded thrust axis [deg].
        g_m_s2 : float
            Gravity [m/s^2].
        thrust_max_n : float, optional
            The airframe's thrust ceiling [N] (caps the normalized range below 1).
        thr_min : float
            Lowest normalized thrust sent in flight.
        gains, observer : mapping or dataclass, optional
            Overrides of the controller's defaults (control-law.md section 13).
        config : StepConfig, optional
            Optional stages.

        Returns
        -------
        ControlStep
        """
        from offboard_fxt.link.thrust import ThrustModel

        weight_n = mass_kg * g_m_s2
        thr_max = min(1.0, thrust_max_n / weight_n * hover_thrust) if thrust_max_n else 1.0
        tm = ThrustModel(mass_kg=mass_kg, g_m_s2=g_m_s2, hover_thrust=hover_thrust, thr_min=thr_min,
                         thr_max=thr_max)
        ctrl = flight_controller(controller, mass_kg=mass_kg, g_m_s2=g_m_s2, gains=gains,
                                 observer=observer, max_tilt_rad=math.radians(max_tilt_deg), thrust=tm)
        return cls(ctrl, tm, config)

    # ------------------------------------------------------------------ interface
    @property
    def started(self) -> bool:
        """True once :meth:`reset` ran (or the first :meth:`update` did)."""
        return self._started

    @property
    def predicts(self) -> bool:
        """True when the step compensates the delay (a predictor, or a controller predicting
        its own state): the caller should then sample the reference at the time the command
        acts (state time + ``delay_s``)."""
        return self.config.predictor is not None or bool(getattr(self.controller, "predicts_delay", False))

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
        self._t_prev = state.t_s
        gate = self.config.liftoff
        self._lifted = True if gate is None else bool(lifted_off)
        self._t_lift = state.t_s if self._lifted else math.nan
        self._sent_n = math.nan
        self._applied_n = math.nan
        self._zb_sent = None
        self._frozen = None
        self._gate_adaptation()

    def reference_time_s(self, t_s: float, lifted_off: bool = True) -> float:
        """Time along the trajectory [s] for the vehicle time ``t_s`` [s].

        ``t_s - t_start`` normally; with a :class:`LiftOffGate` holding the reference it stays 0
        until the first tick with ``lifted_off`` (then it is latched: a bounce does not pause the
        mission again) and counts from there.
        """
        gate = self.config.liftoff
        if not self._started:
            return 0.0
        if gate is None or not gate.hold_reference:
            return t_s - self._t0
        if not self._lifted and lifted_off:
            self._lifted = True
            self._t_lift = t_s
        if not self._lifted:
            return 0.0
        return max(0.0, t_s - self._t_lift)

    def update(self, state: VehicleState, ref: Reference, *, delay_s: float = 0.0,
               lifted_off: bool = True) -> StepOutput:
        """Compute the setpoint for ``state``.

        Parameters
        ----------
        state : VehicleState
            Measured state (its ``t_s`` [s] drives the controller's integration).
        ref : Reference
            Reference at the time the setpoint will act.
        delay_s : float
            State age plus setpoint transport delay [s] (used only with a predictor).
        lifted_off : bool
            The vehicle is off the ground (used only with a :class:`LiftOffGate`; latched).

        Returns
        -------
        StepOutput
            ``valid`` False means: do not send (the last valid setpoint stays in force).
        """
        cfg = self.config
        if not self._started:
            self.reset(state, ref, lifted_off=lifted_off)
        if cfg.liftoff is not None and not self._lifted and lifted_off:
            self._lifted = True
            self._t_lift = state.t_s
        self._gate_adaptation()
        dt = state.t_s - self._t_prev if math.isfinite(self._t_prev) else 0.0
        dt = dt if (math.isfinite(dt) and dt > 0.0) else 0.0
        horizon = 0.0
        st = state
        if cfg.predictor is not None and delay_s > 0.0 and math.isfinite(delay_s):
            st = cfg.predictor(state, delay_s)
            horizon = float(delay_s)
        t_cmd = st.t_s
        if getattr(self.controller, "predicts_delay", False) and delay_s > 0.0 and math.isfinite(delay_s):
            # the controller predicts its own state over the delay (with the thrust it sent and
            # its disturbance estimate); it is told the time the command will act
            t_cmd = state.t_s + float(delay_s)
            horizon = float(delay_s)
        applied = math.nan
        if cfg.applied_thrust is not None and math.isfinite(self._sent_n):
            self._applied_n = cfg.applied_thrust.advance(
                self._applied_n if math.isfinite(self._applied_n) else self._sent_n, self._sent_n, dt)
            applied = self._applied_n
            if isinstance(self.controller, AppliedThrustSink):
                self.controller.set_applied_thrust_n(applied)
        cmd = self.controller.update(t_cmd, st, ref)
        gate = cfg.liftoff
        if gate is not None and gate.thrust_ramp_s is not None and not self._lifted and cmd.valid:
            hover_n = getattr(self.thrust, "hover_force_n", None)
            if hover_n is None:
                hover_n = self.controller.mass_kg * self.controller.g_m_s2
            thrust_gnd = gate.ramp_thrust_n(float(hover_n), state.t_s - self._t0)
            cmd = AttitudeThrustCommand(
                t_s=cmd.t_s, q_wxyz=frames.euler_zyx_to_quat(0.0, 0.0, ref.yaw_rad),
                thrust_n=thrust_gnd, body_rate_flu_rad_s=np.zeros(3),
                accel_cmd_enu_m_s2=cmd.accel_cmd_enu_m_s2, valid=True, saturated=False)
            note = getattr(self.controller, "note_applied", None)
            if note is not None:
                note(thrust_gnd)
        if math.isfinite(state.t_s):
            self._t_prev = state.t_s
        # one sum per field: finite only if every term is (cheaper than np.isfinite per field)
        valid = bool(cmd.valid) and math.isfinite(
            cmd.thrust_n + float(cmd.q_wxyz.sum()) + float(cmd.accel_cmd_enu_m_s2.sum())
            + float(cmd.body_rate_flu_rad_s.sum()))
        d = self.controller.diagnostics
        diag = StepDiagnostics(d.err_pos_enu_m, d.err_vel_enu_m_s, d.sliding, d.dhat_enu_m_s2,
                               self._khat(), d.accel_cmd_enu_m_s2, applied, horizon)
        q = cmd.q_wxyz
        thrust_n = cmd.thrust_n
        rate_limited = False
        if valid and cfg.rate_limits.active and math.isfinite(self._sent_n) and dt > 0.0:
            q, thrust_n, rate_limited = self._rate_limit(q, thrust_n, dt)
        u_norm: float | None = None
        clamped = False
        if valid and self.thrust is not None:
            u_norm, clamped = self.thrust.to_normalized(thrust_n)
            u_norm = float(u_norm)
            thrust_n = float(self.thrust.to_newton(u_norm))
        rates = cmd.body_rate_flu_rad_s if cfg.rate_feedforward else _ZERO3
        sat = bool(cmd.saturated) or clamped or rate_limited
        if valid:
            self._sent_n = thrust_n
            self._zb_sent = frames.quat_to_rotmat(q)[:, 2].copy() if cfg.rate_limits.active else None
            self.ticks += 1
            if sat:
                self.saturated_ticks += 1
        return StepOutput(
            t_s=state.t_s, q_wxyz=q, body_rate_flu_rad_s=rates, thrust_n=float(thrust_n),
            thrust_norm=u_norm, thrust_cmd_n=cmd.thrust_n, command=cmd, valid=valid, saturated=sat,
            guard_saturated=bool(cmd.saturated), thrust_clamped=clamped, rate_limited=rate_limited,
            lifted_off=self._lifted, diagnostics=diag,
        )

    # ------------------------------------------------------------------ internals
    def _khat(self) -> np.ndarray:
        k = getattr(getattr(self.controller, "observer", None), "khat", None)
        if k is None:
            return _NAN3
        return np.array(k, dtype=float)

    def _gate_adaptation(self) -> None:
        gate = self.config.liftoff
        if gate is None or not gate.freeze_adaptation or not isinstance(self.controller, AdaptationGate):
            return
        frozen = not self._lifted
        if frozen != self._frozen:
            self.controller.freeze_adaptation(frozen)
            self._frozen = frozen

    def _rate_limit(self, q: np.ndarray, thrust_n: float, dt: float) -> tuple[np.ndarray, float, bool]:
        rl = self.config.rate_limits
        limited = False
        if rl.thrust_n_per_s is not None:
            step = rl.thrust_n_per_s * dt
            lo, hi = self._sent_n - step, self._sent_n + step
            if thrust_n > hi or thrust_n < lo:
                thrust_n = min(hi, max(lo, thrust_n))
                limited = True
        if rl.tilt_rad_per_s is not None and self._zb_sent is not None:
            R = frames.quat_to_rotmat(q)
            z_t = R[:, 2]
            z_p = self._zb_sent
            c = float(np.clip(z_p @ z_t, -1.0, 1.0))
            ang = math.acos(c)
            max_ang = rl.tilt_rad_per_s * dt
            if ang > max_ang:
                # great-circle step from the previous axis towards the target
                perp = z_t - c * z_p
                pn = float(np.linalg.norm(perp))
                if pn > 1e-12:
                    z_new = math.cos(max_ang) * z_p + math.sin(max_ang) * perp / pn
                    q = _attitude_with_axis(z_new, frames.quat_to_euler_zyx(q)[2])
                    limited = True
        return q, thrust_n, limited


def _attitude_with_axis(z_b: np.ndarray, yaw_rad: float) -> np.ndarray:
    """Attitude with body up ``z_b`` and ZYX yaw ``yaw_rad`` (body x in the heading's vertical plane)."""
    z = z_b / np.linalg.norm(z_b)
    y_c = np.array([-math.sin(yaw_rad), math.cos(yaw_rad), 0.0])
    x = np.cross(y_c, z)
    # |x| > 0 while the tilt is under 90 deg, which the tilt cone guarantees
    x = x / np.linalg.norm(x)
    y = np.cross(z, x)
    return frames.quat_normalize(frames.rotmat_to_quat(np.column_stack([x, y, z])))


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
        (None = the paper's ideal loop).

    Returns
    -------
    PositionController
        The sliding-mode laws and the geometric one get :func:`flight_limits`; PX4's PID keeps
        its own tilt gain, capped at ``max_tilt_rad`` (it limits the total tilt too).
    """
    from offboard_fxt.control.config import make_gains
    from offboard_fxt.control.factory import make_position_controller

    if name == "pid":
        g = make_gains(name, gains)
        cap = math.degrees(max_tilt_rad)
        if g.tilt_max_deg > cap:
            g = dataclasses.replace(g, tilt_max_deg=cap)
        gains = g
    return make_position_controller(name, mass_kg=mass_kg, g_m_s2=g_m_s2, gains=gains,
                                    observer=observer, limits=flight_limits(max_tilt_rad, thrust),
                                    loop=loop)


MakeStep = Callable[[], ControlStep]
"""A builder of fresh steps (one per flight)."""
