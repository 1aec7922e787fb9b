"""Flight gains from the vehicle: the FxT position gains and the observer settings an airframe
can fly, from its thrust lag, its attitude loop's time constant, the loop delay and the velocity
estimate's noise; and the check of a given gain set against them.

The rule (documented in docs and used for the shipped missions' vehicles)
--------------------------------------------------------------------------
Near ``e = 0`` the nonsingular FxT law (57) is linear. With ``|e| <= delta`` and ``|s| << eps``:

* surface (51): ``s = e' + L e`` with ``L = c1 (1+b) delta^-b + c2`` (the surface slope,
  :func:`~offboard_fxt.control.bounds.fxt_local_gain`);
* reaching law: ``s' = -K s`` with ``K = k2 + k3/eps`` (the ``k1 |s|^eta tanh`` term has zero
  slope at ``s = 0``).

So the error obeys ``e'' + (L + K) e' + L K e = 0``: a PD loop with poles ``-L`` and ``-K``.
That loop commands acceleration through the autopilot's attitude loop and the motors, which
answer with an effective lag ``tau_eff = attitude_tau_s + thrust_lag_s + delay`` (``delay`` the
loop delay ``delay_s`` not compensated by prediction: 0 with ``predicted``; ``delay_s`` is defined
once, in :mod:`offboard_fxt.control.vehicle`, and means the same in
:meth:`~offboard_fxt.control.step.ControlStep.update`). A cascade stays well damped when its outer poles sit a factor below the
inner loop's bandwidth ``1/tau_eff``; the rule is

    max(L, K) * tau_eff <= ALPHA_MAX            (ALPHA_MAX = 0.6)

and :func:`flight_gains` places a double pole ``L = K = omega = ALPHA / tau_eff``
(``ALPHA = 0.55``, critically damped), keeping the paper's exponents ``b = br = 0.5``, its
``c1 = c2`` and ``k1 = k2`` ratios and the nonsingular region ``delta = 0.3`` m. ALPHA was
measured in-process on the airframe family (x500, PX4 SIH quadx with its reporting model, 80 ms
motors at thrust-to-weight 1.6; helix mission, case-1 disturbance, state prediction on): RMSE
falls as ALPHA rises to 0.6 with no spectral peak; at 0.7 x500 and SIH ring (thrust and tilt
peaks of 13-33 dB at 2.5 Hz), at 0.8-1.3 every airframe limit-cycles. ALPHA_MAX is the last
clean value, ALPHA keeps a margin below it.

The observer's smoothing width must exceed the velocity noise, or ``tanh(sigma/eps_o)`` switches
on noise and ``khat`` grows on ``|sigma|`` from noise alone (steady value about ``|sigma|/mu``):
``eps_o = max(0.03, 2.5 noise)``, an adaptation dead zone of ``2 noise``, ``k_max`` and an
estimate clip at a physical disturbance bound (``0.3 g``, ``0.4 g``), and conditional
integration while saturated.

The estimate's noise: velocity path and pole
---------------------------------------------
An autopilot's estimator integrates its accelerometer, so its velocity error is a random walk
(amplitude spectrum ``~ 1/f``) and its position error that integrated: at the outer loop's
frequencies the error looks like motion, and the loop chases it. In a hold the commanded tilt
then varies by (measured in process on the SIH-like family with PX4 SIH's fitted estimate, the
velocity estimate's noise figure ``sigma_v`` as a 1 s local fit measures it)

    tilt std [deg] ~= sigma_v_eff [m/s] * (ACTIVITY_BASE + ACTIVITY_SLOPE * alpha)

which depends on ``alpha = omega tau_eff`` and not on ``omega`` alone: a faster loop sees a
``1/f`` noise proportionally weaker at its own frequencies, and what grows with ``alpha`` is the
peaking of the loop through the inner lag (its phase margin falls from 44 deg at alpha 0.3 to
28 deg at 0.55). Given an activity budget (``tilt_activity_max_deg``, the loop section's field
of that name; PX4's own position controller on PX4 SIH: :data:`TILT_ACTIVITY_MAX_DEG`),
:func:`flight_gains` places ``alpha = min(ALPHA, alpha_noise)``, the largest value whose
predicted tilt std stays within it, but not below :data:`ALPHA_MIN`. Without one (the default)
the pole stays at ``ALPHA``: on PX4 SIH's estimate no loop configuration measured brings the
hold activity to 3 deg without tracking worse (alpha 0.55 -> 0.35 with the fused velocity and
the feed-forward lead: 5.2 -> 3.3 deg roll for +17 % RMSE after take-off; the raw or filtered
velocity and no lead each trade more tracking for the same activity; docs/results.md), so the
budget is the user's choice of that trade, not a default.

The velocity path: ``fused`` replaces the velocity's slow part by the position's rate (it removes
the estimator's velocity bias, 0.1 m/s on PX4 SIH); above ``1 / (2 pi tau)`` the position's noise
``sigma_p`` enters the loop's velocity as ``sigma_p / tau`` (``tau`` :data:`FUSE_TAU_S`). The rule
fuses while that share is no larger than the velocity's own noise, ``sigma_p <= tau sigma_v``,
and takes the velocity as is (``raw``) otherwise: a longer ``tau`` lets less position noise in
but follows a wandering estimate too slowly (measured: 1 s instead of 0.3 s costs 22 % RMSE on
sih_quadx and, with 0.01 m / 0.02 m/s of white noise on the paper's model, stays noisier than
``raw``: 2.3 against 1.8 deg). ``sigma_v_eff = sqrt(sigma_v^2 + (sigma_p / tau)^2)`` when fused,
``sigma_v`` raw. What the loop chases is the part of the velocity error its position shares
(motion-like); an inertial estimator's random walk leaves a position figure of
:data:`RANDOM_WALK_RATIO_S` times its velocity figure, so the law counts at most
``sigma_p / RANDOM_WALK_RATIO_S`` of ``sigma_v``: a velocity noise whose position shows none
(white velocity noise, or a vehicle stating no position noise) leaves the pole where the lags put
it. The activity law is an inertial estimator's; on white noise it overstates the activity (paper
model, 0.01 m / 0.02 m/s: 1.4 deg where it predicts 3), so the pole it places is conservative
there.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from offboard_fxt.control.bounds import fxt_local_gain, theorem6_bound
from offboard_fxt.control.config import FxtGains, ObserverParams

ALPHA = 0.55
"""Outer-loop pole times the effective inner lag used by :func:`flight_gains` [-]."""

ALPHA_MAX = 0.6
"""Largest ``max(L, K) * tau_eff`` the local-gain check accepts [-]."""

DELTA_M = 0.3
"""Nonsingular region of the flight gains [m] (the shipped missions' value)."""

ALPHA_MIN = 0.25
"""Lowest pole factor the noise rule places [-]: below it the tracking falls off faster than the
activity (measured on sih_quadx, helix with the case-1 disturbance: RMSE +12 % from 0.55 to 0.35,
and as much again from 0.35 to 0.28, for 5.2 -> 3.3 -> 2.9 deg)."""

TILT_ACTIVITY_MAX_DEG = 3.0
"""Tilt-command std in holds of PX4's own position controller on PX4 SIH [deg] (3.1 deg roll in
the held-out flight's holds): the activity budget the documentation and the bench quote for
``loop.tilt_activity_max_deg`` (the rule applies a budget only when the loop states one)."""

ACTIVITY_BASE = 25.3
"""``ACTIVITY_BASE`` of the hold-activity law [deg per m/s] (module docstring)."""

ACTIVITY_SLOPE = 353.0
"""``ACTIVITY_SLOPE`` of the hold-activity law [deg per m/s]: fitted, as the upper envelope over
sih_quadx, family:lag=0.08 and family:tw=1.6 (60 s holds in process, seeds 1-2, alpha 0.28-0.55,
fused velocity, feed-forward lead; scripts/bench_hold.py), to 2.94-5.20 deg at a plant
velocity noise of 0.0237 m/s effective (0.0223 m/s and 2.4 mm through the 0.3 s fusion)."""

RANDOM_WALK_RATIO_S = 0.078
"""Position over velocity figure (residual std after a 1 s local order-2 fit of 30 Hz samples)
of a velocity random walk and its integral [s] (computed from the fit's filter: 0.01075 / 0.1380
per unit density)."""

FUSE_TAU_S = 0.3
"""Time constant of the fused velocity's bias estimate the rule gives [s]
(:class:`~offboard_fxt.control.config.LoopOptions` ``velocity_fuse_tau_s``'s default)."""

DEFAULT_ATTITUDE_TAU_S = 0.15
"""Attitude-loop time constant assumed when a vehicle does not state one [s]: the 63 % rise
time of PX4's default attitude + rate loop to a 5 deg tilt step, measured on the bundled plant
(x500 0.16 s, SIH quadx 0.19 s, 80 ms motors 0.17 s)."""


def reaching_slope(gains: FxtGains) -> float:
    """Slope ``K = k2 + k3/eps`` of the reaching law at ``s = 0`` [1/s]."""
    return gains.k2 + gains.k3 / gains.eps


def effective_lag_s(thrust_lag_s: float, attitude_tau_s: float | None, delay_s: float = 0.0) -> float:
    """``tau_eff = attitude_tau_s + thrust_lag_s + delay_s`` [s] (attitude default
    :data:`DEFAULT_ATTITUDE_TAU_S`)."""
    for name, v in (("thrust_lag_s", thrust_lag_s), ("delay_s", delay_s)):
        if not (v >= 0 and math.isfinite(v)):
            raise ValueError(f"{name} must be >= 0, got {v!r}")
    att = DEFAULT_ATTITUDE_TAU_S if attitude_tau_s is None else attitude_tau_s
    if not (att > 0 and math.isfinite(att)):
        raise ValueError(f"attitude_tau_s must be > 0, got {attitude_tau_s!r}")
    return att + thrust_lag_s + delay_s


@dataclass(frozen=True)
class LocalGainCheck:
    """Result of :func:`check_local_gain`.

    Attributes
    ----------
    ok : bool
        ``max(L, K) * tau_eff <= ALPHA_MAX``.
    surface_slope : float
        ``L`` [1/s].
    reaching_slope : float
        ``K`` [1/s].
    tau_eff_s : float
        Effective inner lag [s].
    limit : float
        Largest admissible ``max(L, K)`` for this lag [1/s].
    message : str
        One line for ``mission check``.
    """

    ok: bool
    surface_slope: float
    reaching_slope: float
    tau_eff_s: float
    limit: float
    message: str


def check_local_gain(gains: FxtGains, thrust_lag_s: float, attitude_tau_s: float | None,
                     delay_s: float = 0.0) -> LocalGainCheck:
    """Check FxT position gains against the vehicle's inner-loop lag (the rule above).

    Parameters
    ----------
    gains : FxtGains
        Position gains in use.
    thrust_lag_s : float
        Motor (thrust) time constant [s].
    attitude_tau_s : float or None
        Attitude-loop time constant [s] (None = :data:`DEFAULT_ATTITUDE_TAU_S`).
    delay_s : float
        Loop delay not compensated by prediction [s].

    Returns
    -------
    LocalGainCheck
    """
    lam = fxt_local_gain(gains)
    k = reaching_slope(gains)
    tau = effective_lag_s(thrust_lag_s, attitude_tau_s, delay_s)
    limit = ALPHA_MAX / tau
    fastest = max(lam, k)
    ok = fastest <= limit
    msg = (f"local gain near e = 0: surface {lam:.2f} 1/s, reaching {k:.2f} 1/s; the vehicle's "
           f"lag {tau * 1e3:.0f} ms allows at most {limit:.2f} 1/s "
           f"(max(L, K) tau_eff <= {ALPHA_MAX:g})")
    if not ok:
        msg += ": expect a limit cycle; offboard_fxt.control.tuning.flight_gains gives gains for it"
    return LocalGainCheck(ok, lam, k, tau, limit, msg)


def hold_activity_deg(alpha: float, velocity_noise_m_s: float) -> float:
    """Predicted tilt-command std in holds [deg] for the pole factor ``alpha`` and the effective
    velocity noise [m/s] (the law of the module docstring)."""
    return velocity_noise_m_s * (ACTIVITY_BASE + ACTIVITY_SLOPE * alpha)


@dataclass(frozen=True)
class VelocityPath:
    """The loop's velocity chosen by :func:`velocity_path`.

    Attributes
    ----------
    velocity : str
        ``fused`` or ``raw`` (a :class:`~offboard_fxt.control.config.LoopOptions` velocity).
    fuse_tau_s : float
        Time constant of the fused velocity's bias estimate [s] (unused with ``raw``).
    noise_m_s : float
        Motion-like velocity noise the loop sees through that path [m/s] (the hold-activity
        law's input).
    """

    velocity: str
    fuse_tau_s: float
    noise_m_s: float


def velocity_path(velocity_noise_m_s: float, position_noise_m: float = 0.0) -> VelocityPath:
    """The velocity path for an estimate with these noise figures (module docstring).

    Parameters
    ----------
    velocity_noise_m_s, position_noise_m : float
        Velocity [m/s] and position [m] noise of the estimate (residual std after a 1 s local
        fit, as ``offboard-fxt identify`` measures them).

    Returns
    -------
    VelocityPath

    Examples
    --------
    >>> velocity_path(0.023, 0.0031).velocity, velocity_path(0.02, 0.01).velocity
    ('fused', 'raw')
    """
    for name, v in (("velocity_noise_m_s", velocity_noise_m_s), ("position_noise_m", position_noise_m)):
        if not (v >= 0 and math.isfinite(v)):
            raise ValueError(f"{name} must be >= 0, got {v!r}")
    motion = min(velocity_noise_m_s, position_noise_m / RANDOM_WALK_RATIO_S)
    if position_noise_m > FUSE_TAU_S * velocity_noise_m_s:
        return VelocityPath("raw", FUSE_TAU_S, motion)
    return VelocityPath("fused", FUSE_TAU_S, math.hypot(motion, position_noise_m / FUSE_TAU_S))


@dataclass(frozen=True)
class FlightGains:
    """Gains for one vehicle from :func:`flight_gains`.

    Attributes
    ----------
    gains : FxtGains
        Position-loop gains.
    observer : ObserverParams
        Observer with the safeguards on.
    omega_rad_s : float
        Placed double pole ``L = K`` [1/s].
    tau_eff_s : float
        Effective inner lag the rule used [s].
    theorem6_bound_s : float
        Ideal Theorem-6 bound of ``gains`` with ``observer.tp_s`` [s].
    alpha : float
        Pole factor placed, ``omega tau_eff`` [-].
    alpha_noise : float
        Largest pole factor the estimate's noise allows (inf without noise) [-].
    velocity : VelocityPath
        The loop's velocity path for the estimate's noise.
    activity_deg : float
        Predicted tilt-command std in holds at ``alpha`` [deg].
    """

    gains: FxtGains
    observer: ObserverParams
    omega_rad_s: float
    tau_eff_s: float
    theorem6_bound_s: float
    alpha: float = ALPHA
    alpha_noise: float = math.inf
    velocity: VelocityPath = VelocityPath("fused", FUSE_TAU_S, 0.0)
    activity_deg: float = 0.0


def flight_gains(thrust_lag_s: float, attitude_tau_s: float | None = None, *,
                 delay_s: float = 0.0, predicted: bool = False, velocity_noise_m_s: float = 0.0,
                 position_noise_m: float = 0.0, g_m_s2: float = 9.81, alpha: float = ALPHA,
                 tilt_activity_max_deg: float | None = None) -> FlightGains:
    """FxT position gains, observer settings and velocity path for a vehicle (the rule of this
    module).

    Parameters
    ----------
    thrust_lag_s : float
        First-order time constant of the thrust behind the command [s].
    attitude_tau_s : float, optional
        Attitude-loop time constant [s] (default :data:`DEFAULT_ATTITUDE_TAU_S`).
    delay_s : float
        Loop delay [s]: the state's age plus the setpoint transport, ``T/2`` for a plant that holds
        each command for its step ``T`` (the definition of :mod:`offboard_fxt.control.vehicle`,
        the same value :meth:`~offboard_fxt.control.step.ControlStep.update` is given).
    predicted : bool
        The controller predicts its state over ``delay_s`` (``LoopOptions.predict``): the rule
        then leaves no room for it (it is compensated); else it adds to the inner lag.
    velocity_noise_m_s : float
        Noise of the velocity estimate [m/s] (residual std after a 1 s local fit): sizes
        ``eps_o``, the dead zone, the velocity path and the pole.
    position_noise_m : float
        Noise of the position estimate [m] (the same fit): the velocity path.
    g_m_s2 : float
        Gravity [m/s^2] (sizes the disturbance bounds).
    alpha : float
        Largest pole placement factor ``omega tau_eff`` (default :data:`ALPHA`).
    tilt_activity_max_deg : float or None
        Hold tilt-command std the noise may cause [deg] (the loop section's
        ``tilt_activity_max_deg``; None, the default: the pole ignores the noise and stays at
        ``alpha``; :data:`TILT_ACTIVITY_MAX_DEG` is PX4's own activity).

    Returns
    -------
    FlightGains
        Gains, observer, the placed pole, the Theorem-6 bound, the velocity path and the
        predicted hold activity.

    Examples
    --------
    >>> fg = flight_gains(0.05, 0.19, velocity_noise_m_s=0.02, position_noise_m=0.003)
    >>> round(fg.alpha, 3), round(fg.omega_rad_s, 2), fg.observer.eps_o, round(fg.activity_deg, 1)
    (0.55, 2.29, 0.05, 4.9)
    >>> fg = flight_gains(0.05, 0.19, velocity_noise_m_s=0.02, position_noise_m=0.003,
    ...                   tilt_activity_max_deg=3.0)
    >>> round(fg.alpha, 3), round(fg.omega_rad_s, 2)
    (0.308, 1.28)
    """
    if not (0 < alpha <= ALPHA_MAX):
        raise ValueError(f"alpha must be in (0, {ALPHA_MAX:g}], got {alpha!r}")
    if not (velocity_noise_m_s >= 0 and math.isfinite(velocity_noise_m_s)):
        raise ValueError(f"velocity_noise_m_s must be >= 0, got {velocity_noise_m_s!r}")
    if not (delay_s >= 0 and math.isfinite(delay_s)):
        raise ValueError(f"delay_s must be >= 0, got {delay_s!r}")
    if tilt_activity_max_deg is not None and not (tilt_activity_max_deg > 0 and math.isfinite(tilt_activity_max_deg)):
        raise ValueError(f"tilt_activity_max_deg must be > 0, got {tilt_activity_max_deg!r}")
    tau = effective_lag_s(thrust_lag_s, attitude_tau_s, 0.0 if predicted else delay_s)
    path = velocity_path(velocity_noise_m_s, position_noise_m)
    a_noise = math.inf
    if tilt_activity_max_deg is not None and path.noise_m_s > 0.0:
        a_noise = (tilt_activity_max_deg / path.noise_m_s - ACTIVITY_BASE) / ACTIVITY_SLOPE
    a = min(alpha, max(ALPHA_MIN, a_noise))
    omega = a / tau
    b = 0.5
    # L = c (1 + (1+b) delta^-b) = omega with c1 = c2 = c
    c = omega / (1.0 + (1.0 + b) * DELTA_M ** (-b))
    # K = k2 + k3/eps = omega: half from the linear term, half from the robustness term, whose
    # k3 covers what the observer leaves (a 0.3 m/s^2 residual, the paper's value)
    k3 = 0.3
    k2 = 0.5 * omega
    eps = k3 / (0.5 * omega)
    gains = FxtGains(c1=c, c2=c, b=b, delta=DELTA_M, k1=k2, k2=k2, br=0.5, k3=k3, eps=eps)
    noise = velocity_noise_m_s
    observer = ObserverParams(
        tp_s=2.0, p=0.5, eps_o=round(max(0.03, 2.5 * noise), 4), gamma=50.0, mu=0.05, k0=0.0,
        sigma_dead_m_s=round(2.0 * noise, 4), k_max=round(0.3 * g_m_s2, 3),
        dhat_max_m_s2=round(0.4 * g_m_s2, 3), freeze_when_saturated=True)
    return FlightGains(gains, observer, omega, tau, theorem6_bound(gains, observer), a, a_noise,
                       path, hold_activity_deg(a, path.noise_m_s))


__all__ = [
    "ACTIVITY_BASE",
    "ACTIVITY_SLOPE",
    "ALPHA",
    "ALPHA_MAX",
    "ALPHA_MIN",
    "DEFAULT_ATTITUDE_TAU_S",
    "FUSE_TAU_S",
    "RANDOM_WALK_RATIO_S",
    "FlightGains",
    "LocalGainCheck",
    "TILT_ACTIVITY_MAX_DEG",
    "VelocityPath",
    "check_local_gain",
    "effective_lag_s",
    "flight_gains",
    "gain_report",
    "hold_activity_deg",
    "reaching_slope",
    "velocity_path",
]


def gain_report(controller_name: str, gains, observer: ObserverParams, *, thrust_lag_s: float,
                attitude_tau_s: float | None, velocity_noise_m_s: float | None,
                delay_s: float = 0.0) -> tuple[list[str], list[str]]:
    """What ``mission check`` says about the gains in use: the Theorem-6 bound, the local-gain
    rule, and ``eps_o`` against the velocity noise.

    Parameters
    ----------
    controller_name : str
        Controller name (the bound and the rule are for ``fxt``).
    gains : dataclass
        Position gains in use.
    observer : ObserverParams
        Observer in use.
    thrust_lag_s, attitude_tau_s, velocity_noise_m_s : float or None
        From the mission's vehicle section.
    delay_s : float
        Loop delay not compensated [s].

    Returns
    -------
    lines : list of str
        Information lines.
    warnings : list of str
        One line per broken rule.
    """
    lines: list[str] = []
    warns: list[str] = []
    if controller_name == "fxt" and isinstance(gains, FxtGains):
        lines.append(f"Theorem-6 bound (ideal, per channel) for these gains: "
                     f"{theorem6_bound(gains, observer):.2f} s (Tp {observer.tp_s:g} s)")
        chk = check_local_gain(gains, thrust_lag_s, attitude_tau_s, delay_s)
        (lines if chk.ok else warns).append(chk.message)
    if velocity_noise_m_s is not None and observer.eps_o < velocity_noise_m_s:
        warns.append(f"observer.eps_o {observer.eps_o:g} m/s is below the vehicle's velocity noise "
                     f"{velocity_noise_m_s:g} m/s: tanh(sigma/eps_o) switches on noise and khat "
                     f"grows on it (use about {2.5 * velocity_noise_m_s:.3g} m/s)")
    return lines, warns
