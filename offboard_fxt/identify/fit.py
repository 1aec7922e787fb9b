"""Fits of the vehicle quantities an offboard position loop needs, from logged telemetry.

Pure functions (numpy / scipy only): no sockets, clocks or prints. Every fit states its model:

* vertical response (:func:`fit_vertical`): the normalized thrust command ``u`` (held between
  ticks) goes through a dead time ``theta`` and a first-order lag ``tau``::

      y' = (u(t - theta) - y) / tau
      a_up = K (y cos(roll) cos(pitch) - h) - c v_up

  ``K`` [m/s^2 per unit thrust] is the thrust gain, ``h`` the level hover thrust, ``c`` [1/s]
  a linear vertical drag. The model's acceleration is integrated and compared with the
  LOCAL_POSITION_NED vertical velocity itself, with one free offset per 2 s window (the
  integration constant, and slow disturbances): no numerical differentiation of noisy velocity
  enters the fit (differencing white velocity noise doubles its variance and correlates it).
* thrust lag from the accelerometer (:func:`fit_thrust_accel`), where the autopilot streams
  HIGHRES_IMU: the body-z specific force ``f_up = K lag_tau(u(t - theta)) - c v_up`` (one free
  offset per window), with each command timed by when the vehicle started flying it (its
  ATTITUDE_TARGET echo, :func:`applied_times`). The accelerometer is not delayed by the
  estimator, so the dead time left is near zero and does not trade off against the lag; the
  velocity fit then takes this lag as known and its dead time is the estimate's reporting delay.
* attitude response per axis (:func:`fit_attitude`): the commanded angle through a dead time and
  a first-order lag, ``phi = G lag_tau(phi_cmd(t - theta)) + phi0``; bandwidth ``1 / (2 pi tau)``.
* link delay: the median TIMESYNC round trip halved (:func:`fit_link_delay`), and the setpoint's
  transport delay from its echo in ATTITUDE_TARGET (:func:`fit_echo_delay`).

Uncertainty: one standard deviation from the least-squares covariance ``s^2 (J^T J)^-1``
(``s^2`` the residual variance), for the round trip the median's standard error.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from scipy import optimize, signal

FINE_DT_S = 0.001
"""Step of the fine grid the continuous-time models are simulated on [s]."""

MAX_DEAD_TIME_S = 0.4
"""Largest dead time a fit may return [s] (a larger one means the data hold no response)."""


@dataclass(frozen=True)
class Estimate:
    """One identified quantity with its one-sigma uncertainty.

    Attributes
    ----------
    value : float
        Estimate (in ``unit``).
    std : float
        One standard deviation (NaN when not available).
    unit : str
        Unit of both.
    """

    value: float
    std: float
    unit: str = ""

    def __str__(self) -> str:
        if not math.isfinite(self.value):
            return "-"
        unit = f" {self.unit}" if self.unit else ""
        if math.isfinite(self.std):
            return f"{self.value:.4g} +- {self.std:.2g}{unit}"
        return f"{self.value:.4g}{unit}"


@dataclass(frozen=True)
class ResponseFit:
    """Result of a response fit: parameters, quality, and the curves for the report figure.

    Attributes
    ----------
    model : str
        The fitted model, in words.
    params : dict of str -> Estimate
        Fitted parameters.
    rms : float
        Root-mean-square residual (unit of the fitted data).
    r2 : float
        Fraction of the data's variance the model explains.
    n : int
        Samples used.
    excitation : float
        Standard deviation of the fitted input over the used samples (input units).
    t_s, measured, fitted : ndarray
        Sample times and the measured and model signal, for figures.
    """

    model: str
    params: dict[str, Estimate]
    rms: float
    r2: float
    n: int
    excitation: float
    t_s: np.ndarray = field(repr=False, default_factory=lambda: np.zeros(0))
    measured: np.ndarray = field(repr=False, default_factory=lambda: np.zeros(0))
    fitted: np.ndarray = field(repr=False, default_factory=lambda: np.zeros(0))

    def __getitem__(self, name: str) -> Estimate:
        return self.params[name]


class NotEnoughExcitation(ValueError):
    """The data do not excite the response enough for the fit to mean anything."""


# --------------------------------------------------------------------------- models
def fine_grid(t0_s: float, t1_s: float, dt_s: float = FINE_DT_S) -> np.ndarray:
    """Uniform grid from ``t0_s`` to ``t1_s`` (inclusive) with step ``dt_s`` [s]."""
    n = int(math.ceil((t1_s - t0_s) / dt_s)) + 1
    return t0_s + dt_s * np.arange(n)


def hold(t_cmd_s: np.ndarray, u: np.ndarray, t_s: np.ndarray) -> np.ndarray:
    """Zero-order hold of commands ``u`` issued at ``t_cmd_s``, evaluated at ``t_s``.

    Before the first command the first value is held.
    """
    idx = np.searchsorted(t_cmd_s, t_s, side="right") - 1
    return np.asarray(u, dtype=float)[np.clip(idx, 0, len(u) - 1)]


def first_order(u_fine: np.ndarray, tau_s: float, dt_s: float = FINE_DT_S) -> np.ndarray:
    """First-order lag ``y' = (u - y)/tau`` of a signal on a uniform grid, exact for an input held
    over each step, started at rest on the first input value."""
    if tau_s <= dt_s * 1e-3:
        return np.asarray(u_fine, dtype=float).copy()
    a = math.exp(-dt_s / tau_s)
    y, _ = signal.lfilter([0.0, 1.0 - a], [1.0, -a], u_fine, zi=[a * u_fine[0]])
    return y


def delayed(t_fine: np.ndarray, y_fine: np.ndarray, delay_s: float) -> np.ndarray:
    """``y(t - delay)`` on the same grid, linearly interpolated (smooth in ``delay_s``)."""
    return np.interp(t_fine - delay_s, t_fine, y_fine)


def lag_response(t_cmd_s, u, t_fine, tau_s: float, delay_s: float) -> np.ndarray:
    """Held command through a first-order lag and a dead time, on ``t_fine``."""
    y = first_order(hold(t_cmd_s, u, t_fine), tau_s, t_fine[1] - t_fine[0])
    return delayed(t_fine, y, delay_s)


def _cov(res: optimize.OptimizeResult, n: int) -> np.ndarray:
    """Parameter covariance ``s^2 (J^T J)^-1`` of a least-squares result (NaN if singular)."""
    p = res.x.size
    dof = max(n - p, 1)
    s2 = float(res.fun @ res.fun) / dof
    try:
        return np.linalg.pinv(res.jac.T @ res.jac) * s2
    except np.linalg.LinAlgError:
        return np.full((p, p), math.nan)


def _cov_std(res: optimize.OptimizeResult, n: int) -> np.ndarray:
    return np.sqrt(np.clip(np.diag(_cov(res, n)), 0.0, None))


def _r2(measured: np.ndarray, resid: np.ndarray) -> float:
    var = float(np.var(measured))
    return 1.0 - float(np.mean(resid**2)) / var if var > 0 else math.nan


def _multi_start(fun, starts, lower, upper, **kw) -> optimize.OptimizeResult:
    best = None
    for x0 in starts:
        x0 = np.clip(np.asarray(x0, dtype=float), lower + 1e-9, upper - 1e-9)
        r = optimize.least_squares(fun, x0, bounds=(lower, upper), x_scale="jac", **kw)
        if best is None or r.cost < best.cost:
            best = r
    return best


# --------------------------------------------------------------------------- vertical
def _thrust_samples(what: str, kind: str, min_n: int, t_s, series, t_cmd_s, thrust_norm, mask,
                    min_excitation: float):
    """The samples a thrust fit uses: finite, in the mask, inside the commanded span (after the
    longest dead time); the thrust excitation over them checked.

    Returns
    -------
    (k, t_k, [series_k ...], t_cmd, u, hover_guess, excitation)
    """
    t = np.asarray(t_s, dtype=float)
    ys = [np.asarray(y, dtype=float) for y in series]
    tc = np.asarray(t_cmd_s, dtype=float)
    u = np.asarray(thrust_norm, dtype=float)
    ok_c = np.isfinite(tc) & np.isfinite(u)
    tc, u = tc[ok_c], u[ok_c]
    m = np.isfinite(t)
    for y in ys:
        m &= np.isfinite(y)
    if mask is not None:
        m &= np.asarray(mask, dtype=bool)
    if tc.size < 10:
        raise NotEnoughExcitation(f"{what}: fewer than 10 thrust commands")
    m &= (t >= tc[0] + MAX_DEAD_TIME_S) & (t <= tc[-1] + 0.05)
    k = np.nonzero(m)[0]
    if k.size < min_n:
        raise NotEnoughExcitation(f"{what}: only {k.size} usable {kind} samples (need {min_n})")
    tk = t[k]
    span = (tc >= tk[0] - MAX_DEAD_TIME_S) & (tc <= tk[-1])
    exc = float(np.std(u[span]))
    if exc < min_excitation:
        raise NotEnoughExcitation(f"{what}: thrust command std {exc:.4f} over the fitted span is below "
                                  f"{min_excitation:g}: no thrust excitation")
    return k, tk, [y[k] for y in ys], tc, u, float(np.median(u[span])), exc


def _offset_windows(k: np.ndarray, tk: np.ndarray, window_s: float) -> tuple[np.ndarray, np.ndarray]:
    """Window index of each sample (a new one every ``window_s`` and at each gap in ``k``) and
    the sample count of each window."""
    gap = np.concatenate(([0], np.cumsum(np.diff(k) > 1)))
    win = np.unique(gap * 100000 + ((tk - tk[0]) // window_s).astype(int), return_inverse=True)[1]
    return win, np.bincount(win).astype(float)


def fit_vertical(
    t_s,
    vz_up_m_s,
    t_cmd_s,
    thrust_norm,
    *,
    tilt_cos=None,
    mask=None,
    g_m_s2: float = 9.81,
    min_excitation: float = 0.005,
    window_s: float = 2.0,
    dead_time_s: float | None = None,
    lag_s: float | None = None,
    min_dead_time_s: float = 0.0,
) -> ResponseFit:
    """Fit the vertical thrust response (model in the module docstring).

    Parameters
    ----------
    t_s : array (n,)
        Vehicle time of the velocity samples [s], increasing.
    vz_up_m_s : array (n,)
        Vertical velocity, up positive [m/s].
    t_cmd_s : array (m,)
        Vehicle time from which each thrust command holds [s] (the time of the state that
        produced it: the dead time then includes the loop's transport delay).
    thrust_norm : array (m,)
        Normalized thrust sent (0..1).
    tilt_cos : array (n,), optional
        ``cos(roll) cos(pitch)`` at the velocity samples (default 1).
    mask : array of bool (n,), optional
        Samples to fit (airborne, our controller flying); an interval counts when both of its
        ends are in the mask.
    g_m_s2 : float
        Gravity, for the starting point only [m/s^2].
    min_excitation : float
        Smallest standard deviation of the thrust command over the fitted span (normalized).
    window_s : float
        Length of the windows that each get their own velocity offset [s].
    dead_time_s : float, optional
        The dead time, when known from elsewhere [s] (the commands timed by the vehicle's echo
        and the reporting delay measured from ATTITUDE): held fixed, and only the lag is fitted.
        A lag shorter than a velocity sample otherwise trades off against the dead time.
    lag_s : float, optional
        The lag, when known from elsewhere (:func:`fit_thrust_accel`) [s]: held fixed, and the
        dead time is fitted (not with ``dead_time_s``).
    min_dead_time_s : float
        Lower bound of the dead time [s]: 0 for commands timed by the state; slightly negative
        for commands timed by their echoed onset, which is known only to within half an echo
        period (a bound at 0 would then push the lag down to make up for a late onset).

    Returns
    -------
    ResponseFit
        Parameters ``hover_thrust`` [-], ``gain_m_s2`` [m/s^2 per unit], ``lag_s`` [s],
        ``dead_time_s`` [s], ``drag_1_s`` [1/s], ``lag_plus_dead_time_s`` [s]; the figure curves are the measured velocity
        and the model's (with its window offsets) [m/s].

    Raises
    ------
    NotEnoughExcitation
        When fewer than 30 samples are usable or the command hardly varies.
    """
    cosr = None if tilt_cos is None else np.asarray(tilt_cos, dtype=float)
    k, tk, (vk, ck), tc, u, hov0, exc = _thrust_samples(
        "vertical fit", "velocity", 30, t_s, (vz_up_m_s, cosr if cosr is not None else np.ones(len(t_s))),
        t_cmd_s, thrust_norm, mask, min_excitation)
    tf = fine_grid(tk[0] - 1.0, tk[-1])
    cos_f = np.interp(tf, tk, ck)
    vz_f = np.interp(tf, tk, signal.savgol_filter(vk, 7, 2) if k.size > 7 else vk)
    u_f = hold(tc, u, tf)
    idx = np.minimum(np.searchsorted(tf, tk), tf.size - 1)
    # one free velocity offset per window (and per gap in the mask): the integration constant,
    # and slow disturbances the model does not hold, do not enter the fit
    win, cnt = _offset_windows(k, tk, window_s)

    if dead_time_s is not None and lag_s is not None:
        raise ValueError("fit_vertical: give the dead time or the lag, not both")
    known = dead_time_s if dead_time_s is not None else lag_s
    fixed = known is not None and math.isfinite(known)
    fix_i = 3 if dead_time_s is not None else 2

    def full(x):
        return np.insert(x, fix_i, known) if fixed else x

    def model_vel(x):
        gain, hov, tau, theta, drag = full(x)
        y = delayed(tf, first_order(u_f, tau), theta)
        acc = gain * (y * cos_f - hov) - drag * vz_f
        return (np.cumsum(acc) * FINE_DT_S)[idx]

    def resid(x):
        r = vk - model_vel(x)
        return r - (np.bincount(win, r) / cnt)[win]

    gain0 = g_m_s2 / max(hov0, 0.05)
    lower = np.array([0.5, 0.02, 0.002, min_dead_time_s, 0.0])
    upper = np.array([200.0, 0.98, 1.0, MAX_DEAD_TIME_S, 5.0])
    starts = [(gain0, hov0, tau, th, 0.2) for tau in (0.02, 0.08) for th in (0.01, 0.05, 0.12)]
    if fixed:
        keep = [i for i in range(5) if i != fix_i]
        starts = sorted({tuple(np.asarray(x0)[keep]) for x0 in starts})
        lower, upper = lower[keep], upper[keep]
    res = _multi_start(resid, starts, lower, upper)
    cov = _cov(res, k.size - int(cnt.size))
    if fixed:
        # the known parameter: no variance of its own here, none shared with the others
        cov = np.insert(np.insert(cov, fix_i, 0.0, axis=0), fix_i, 0.0, axis=1)
        res.x = full(res.x)
    std = np.sqrt(np.clip(np.diag(cov), 0.0, None))
    names = (("gain_m_s2", "m/s^2"), ("hover_thrust", ""), ("lag_s", "s"), ("dead_time_s", "s"),
             ("drag_1_s", "1/s"))
    params = {n: Estimate(float(res.x[i]), float(std[i]), unit) for i, (n, unit) in enumerate(names)}
    # lag and dead time trade off against each other when the lag is shorter than a sample
    # interval; their sum (the effective delay of the thrust) stays well determined
    params["lag_plus_dead_time_s"] = Estimate(
        float(res.x[2] + res.x[3]), float(math.sqrt(max(cov[2, 2] + cov[3, 3] + 2 * cov[2, 3], 0.0))), "s")
    fitted = vk - res.fun
    vdet = vk - (np.bincount(win, vk) / cnt)[win]
    return ResponseFit(
        model="a_up = K (lag_tau(u(t - theta)) cos(roll) cos(pitch) - h) - c v_up, "
              f"integrated and fitted on velocity (one offset per {window_s:g} s window)"
              + ("" if not fixed else f"; {('theta', 'tau')[fix_i == 2]} held at {known * 1e3:.1f} ms"),
        params=params, rms=float(np.sqrt(np.mean(res.fun**2))), r2=_r2(vdet, res.fun), n=int(k.size),
        excitation=exc, t_s=tk, measured=vk, fitted=fitted,
    )


def applied_times(t_sent_s, value_sent, t_echo_s, value_echo, *, tol: float = 1e-6,
                  max_wait_s: float = 0.5) -> tuple[np.ndarray, np.ndarray]:
    """When the vehicle started flying each command, from a fast echo of its setpoint.

    The echo is read in order: each change of the echoed value is matched with the first command
    not yet matched, sent before it, that has the value. That command took effect between the
    echo before (or its send, if later) and this one; the middle of that interval is its onset.
    A command no echo shows (superseded within one echo period, or echoed changed: ArduPilot's
    angle boost scales the thrust it echoes while tilted) gets its send time plus the median
    delay of those shown, kept between the onsets of the shown commands around it.

    Parameters
    ----------
    t_sent_s, value_sent : array (m,)
        Vehicle time from which each command holds at the sender (the time of the state that
        produced it) [s] and its value, in sending order.
    t_echo_s, value_echo : array (n,)
        The echo's vehicle time stamps [s] and values (ATTITUDE_TARGET thrust).
    tol : float
        Largest difference that still counts as the same value (the echo is float32: 6e-8 at 1).
    max_wait_s : float
        Longest delay from a send to its echo looked for [s].

    Returns
    -------
    (ndarray, ndarray)
        Onset of every command [s] (non-decreasing; NaN when the echo showed none) and whether
        the echo showed it (bool). The same message carries the attitude: its onset is theirs.
    """
    ts = np.asarray(t_sent_s, dtype=float)
    vs = np.asarray(value_sent, dtype=float)
    te = np.asarray(t_echo_s, dtype=float)
    ve = np.asarray(value_echo, dtype=float)
    ok = np.isfinite(te) & np.isfinite(ve)
    te, ve = te[ok], ve[ok]
    onset = np.full(ts.size, math.nan)
    nxt = 0  # first command not yet matched
    for j in range(1, te.size):  # the first echo's onset is unknown: nothing before it
        if ve[j] == ve[j - 1]:
            continue
        k0 = max(nxt, int(np.searchsorted(ts, te[j] - max_wait_s)))
        k1 = int(np.searchsorted(ts, te[j], side="right"))
        cand = np.nonzero(np.abs(vs[k0:k1] - ve[j]) <= tol)[0]
        if not cand.size:
            continue
        k = k0 + int(cand[0])
        onset[k] = 0.5 * (max(te[j - 1], ts[k]) + te[j])
        nxt = k + 1
    seen = np.isfinite(onset)
    if not seen.any():
        return onset, seen
    guess = ts + float(np.median(onset[seen] - ts[seen]))
    idx = np.arange(ts.size)
    before = np.maximum.accumulate(np.where(seen, idx, -1))
    after = np.minimum.accumulate(np.where(seen, idx, ts.size)[::-1])[::-1]
    lo = np.where(before >= 0, onset[np.clip(before, 0, None)], -np.inf)
    hi = np.where(after < ts.size, onset[np.clip(after, None, ts.size - 1)], np.inf)
    onset = np.where(seen, onset, np.clip(guess, lo, hi))
    return np.maximum.accumulate(onset), seen


def fit_thrust_accel(
    t_s,
    f_up_m_s2,
    t_cmd_s,
    thrust_norm,
    *,
    v_up_m_s=None,
    mask=None,
    min_excitation: float = 0.005,
    window_s: float = 1.0,
    min_dead_time_s: float = 0.0,
) -> ResponseFit:
    """Fit the thrust lag on the accelerometer (model in the module docstring).

    Parameters
    ----------
    t_s : array (n,)
        Vehicle time of the IMU samples [s].
    f_up_m_s2 : array (n,)
        Specific force along the body's up axis (minus HIGHRES_IMU's FRD z) [m/s^2].
    t_cmd_s, thrust_norm : array (m,)
        When each thrust command took effect on the vehicle (:func:`applied_times`) [s], and its
        normalized value.
    v_up_m_s : array (n,), optional
        Vertical velocity at the IMU samples, for the drag term [m/s] (default: no drag term).
    mask : array of bool (n,), optional
        Samples to fit.
    min_excitation : float
        Smallest standard deviation of the command over the fitted span (normalized).
    window_s : float
        Length of the windows that each get their own offset [s] (accelerometer bias, the
        tilt's slow part, slow disturbances).
    min_dead_time_s : float
        Lower bound of the dead time [s] (see :func:`fit_vertical`).

    Returns
    -------
    ResponseFit
        Parameters ``gain_m_s2`` [m/s^2 per unit], ``lag_s`` [s], ``dead_time_s`` [s] (left
        after the onset times: near zero), ``drag_1_s`` [1/s]; curves in m/s^2.

    Raises
    ------
    NotEnoughExcitation
        When fewer than 100 samples are usable or the command hardly varies.
    """
    vv = np.zeros(len(t_s)) if v_up_m_s is None else np.asarray(v_up_m_s, dtype=float)
    k, tk, (fk, vk), tc, u, hov, exc = _thrust_samples(
        "accelerometer thrust fit", "IMU", 100, t_s, (f_up_m_s2, vv), t_cmd_s, thrust_norm, mask, min_excitation)
    tf = fine_grid(tk[0] - 1.0, tk[-1])
    u_f = hold(tc, u, tf)
    win, cnt = _offset_windows(k, tk, window_s)

    def model(x):
        gain, tau, theta, drag = x
        return gain * np.interp(tk, tf, delayed(tf, first_order(u_f, tau), theta)) - drag * vk

    def resid(x):
        r = fk - model(x)
        return r - (np.bincount(win, r) / cnt)[win]

    gain0 = 9.81 / max(hov, 0.05)
    lower = np.array([0.5, 0.001, min_dead_time_s, 0.0])
    upper = np.array([200.0, 1.0, MAX_DEAD_TIME_S, 5.0])
    starts = [(gain0, tau, th, 0.2) for tau in (0.01, 0.05, 0.12) for th in (0.0, 0.02)]
    res = _multi_start(resid, starts, lower, upper)
    std = np.sqrt(np.clip(np.diag(_cov(res, k.size - int(cnt.size))), 0.0, None))
    names = (("gain_m_s2", "m/s^2"), ("lag_s", "s"), ("dead_time_s", "s"), ("drag_1_s", "1/s"))
    params = {n: Estimate(float(res.x[i]), float(std[i]), unit) for i, (n, unit) in enumerate(names)}
    fdet = fk - (np.bincount(win, fk) / cnt)[win]
    return ResponseFit(
        model="f_up = K lag_tau(u(t - theta)) - c v_up (accelerometer, commands at their onset on the "
              f"vehicle, one offset per {window_s:g} s window)",
        params=params, rms=float(np.sqrt(np.mean(res.fun**2))), r2=_r2(fdet, res.fun), n=int(k.size),
        excitation=exc, t_s=tk, measured=fk, fitted=fk - res.fun,
    )


def savgol_acceleration(t_s, v_m_s, window_s: float = 0.25, order: int = 2) -> np.ndarray:
    """Acceleration from a velocity series by a Savitzky-Golay derivative [m/s^2].

    The samples are treated as uniform with their median spacing (LOCAL_POSITION_NED streams at
    a fixed rate); used for figures and for the excitation check, not inside the fits.
    """
    t = np.asarray(t_s, dtype=float)
    v = np.asarray(v_m_s, dtype=float)
    if t.size < 5:
        return np.full(t.size, math.nan)
    dt = float(np.median(np.diff(t)))
    win = max(5, int(round(window_s / dt)) | 1)
    win = min(win, t.size if t.size % 2 else t.size - 1)
    if win <= order:
        return np.full(t.size, math.nan)
    return signal.savgol_filter(v, win, order, deriv=1, delta=dt)


# --------------------------------------------------------------------------- attitude
def fit_attitude(
    t_s,
    angle_rad,
    t_cmd_s,
    angle_cmd_rad,
    *,
    mask=None,
    axis: str = "roll",
    min_excitation_rad: float = math.radians(0.5),
    min_dead_time_s: float = 0.0,
) -> ResponseFit:
    """Fit the attitude response of one axis to its setpoint (model in the module docstring).

    Parameters
    ----------
    t_s : array (n,)
        Vehicle time of the attitude samples [s].
    angle_rad : array (n,)
        Measured angle [rad].
    t_cmd_s : array (m,)
        Vehicle time from which each commanded angle holds [s].
    angle_cmd_rad : array (m,)
        Commanded angle [rad].
    mask : array of bool (n,), optional
        Samples to fit.
    axis : str
        Name, for messages.
    min_excitation_rad : float
        Smallest standard deviation of the command over the fitted span [rad].
    min_dead_time_s : float
        Lower bound of the dead time [s] (see :func:`fit_vertical`).

    Returns
    -------
    ResponseFit
        Parameters ``tau_s`` [s], ``dead_time_s`` [s], ``gain`` [-], ``offset_rad`` [rad],
        ``bandwidth_hz`` [Hz] (``1 / (2 pi tau)``, its std propagated); curves in rad.

    Raises
    ------
    NotEnoughExcitation
        When fewer than 30 samples are usable or the command hardly varies.
    """
    t = np.asarray(t_s, dtype=float)
    y = np.asarray(angle_rad, dtype=float)
    tc = np.asarray(t_cmd_s, dtype=float)
    uc = np.asarray(angle_cmd_rad, dtype=float)
    ok_c = np.isfinite(tc) & np.isfinite(uc)
    tc, uc = tc[ok_c], uc[ok_c]
    if tc.size < 10:
        raise NotEnoughExcitation(f"{axis} fit: fewer than 10 commands")
    m = np.isfinite(t) & np.isfinite(y) & (t >= tc[0] + MAX_DEAD_TIME_S) & (t <= tc[-1])
    if mask is not None:
        m &= np.asarray(mask, dtype=bool)
    k = np.nonzero(m)[0]
    if k.size < 30:
        raise NotEnoughExcitation(f"{axis} fit: only {k.size} usable attitude samples (need 30)")
    span = (tc >= t[k[0]] - MAX_DEAD_TIME_S) & (tc <= t[k[-1]])
    exc = float(np.std(uc[span]))
    if exc < min_excitation_rad:
        raise NotEnoughExcitation(
            f"{axis} fit: command std {math.degrees(exc):.2f} deg over the fitted span is below "
            f"{math.degrees(min_excitation_rad):.2g} deg: no {axis} excitation")
    tf = fine_grid(t[k[0]] - 1.0, t[k[-1]])
    u_f = hold(tc, uc, tf)
    ym = y[k]

    def model(x):
        tau, theta, gain, off = x
        yy = delayed(tf, first_order(u_f, tau), theta)
        return gain * np.interp(t[k], tf, yy) + off

    def resid(x):
        return model(x) - ym

    lower = np.array([0.005, min_dead_time_s, 0.3, -0.5])
    upper = np.array([2.0, MAX_DEAD_TIME_S, 2.0, 0.5])
    starts = [(tau, th, 1.0, 0.0) for tau in (0.05, 0.2) for th in (0.01, 0.06)]
    res = _multi_start(resid, starts, lower, upper)
    std = _cov_std(res, k.size)
    tau, tau_sd = float(res.x[0]), float(std[0])
    params = {
        "tau_s": Estimate(tau, tau_sd, "s"),
        "dead_time_s": Estimate(float(res.x[1]), float(std[1]), "s"),
        "gain": Estimate(float(res.x[2]), float(std[2])),
        "offset_rad": Estimate(float(res.x[3]), float(std[3]), "rad"),
        "bandwidth_hz": Estimate(1.0 / (2 * math.pi * tau), tau_sd / (2 * math.pi * tau**2), "Hz"),
    }
    return ResponseFit(
        model=f"{axis} = G lag_tau({axis}_cmd(t - theta)) + offset (first order + dead time)",
        params=params, rms=float(np.sqrt(np.mean(res.fun**2))), r2=_r2(ym, res.fun), n=int(k.size),
        excitation=exc, t_s=t[k], measured=ym, fitted=model(res.x),
    )


# --------------------------------------------------------------------------- delays
def fit_link_delay(rtt_s, speed: float = 1.0) -> Estimate:
    """One-way link delay from TIMESYNC round trips: ``median(RTT) / 2`` in vehicle seconds.

    Parameters
    ----------
    rtt_s : array
        Round trips measured on the wall clock [s].
    speed : float
        Vehicle seconds per wall second (a plant running faster than real time).

    Returns
    -------
    Estimate
        One-way delay [s]; std = the median's standard error (1.2533 sigma / sqrt(n), sigma
        from the median absolute deviation).
    """
    r = np.asarray(rtt_s, dtype=float)
    r = r[np.isfinite(r) & (r >= 0)] * speed
    if r.size == 0:
        return Estimate(math.nan, math.nan, "s")
    med = float(np.median(r))
    sigma = 1.4826 * float(np.median(np.abs(r - med)))
    se = 1.2533 * sigma / math.sqrt(r.size) if r.size > 1 else math.nan
    return Estimate(med / 2.0, se / 2.0, "s")


def fit_echo_delay(t_sent_s, value_sent, t_echo_s, value_echo, *, max_delay_s: float = MAX_DEAD_TIME_S,
                   step_s: float = 0.0005) -> Estimate:
    """Transport delay of a setpoint from its echo (ATTITUDE_TARGET): the shift ``d`` that best
    explains ``echo(t) = sent(t - d)`` with the sent value held between sends.

    Parameters
    ----------
    t_sent_s, value_sent : array
        Vehicle time each value started to be sent (the state it was computed from) and the value.
    t_echo_s, value_echo : array
        Vehicle time stamp of each echo and the echoed value.
    max_delay_s, step_s : float
        Searched range and resolution [s].

    Returns
    -------
    Estimate
        Delay [s] (centre of the best-fitting shifts); std = half the width of that set, or the
        resolution.
    """
    ts = np.asarray(t_sent_s, dtype=float)
    vs = np.asarray(value_sent, dtype=float)
    te = np.asarray(t_echo_s, dtype=float)
    ve = np.asarray(value_echo, dtype=float)
    ok = np.isfinite(te) & np.isfinite(ve) & (te > ts[0] + max_delay_s) & (te < ts[-1])
    te, ve = te[ok], ve[ok]
    if te.size < 10 or np.std(vs) <= 0:
        return Estimate(math.nan, math.nan, "s")
    shifts = np.arange(0.0, max_delay_s + step_s / 2, step_s)
    cost = np.array([np.mean((hold(ts, vs, te - d) - ve) ** 2) for d in shifts])
    best = cost <= cost.min() + 1e-12 + 1e-6 * cost.min()
    good = shifts[best]
    return Estimate(float(0.5 * (good.min() + good.max())),
                    max(step_s, float(0.5 * (good.max() - good.min()))), "s")


def echo_disagreement(t_sent_s, value_sent, t_echo_s, value_echo, delay: Estimate, tol: float) -> np.ndarray:
    """Echo times at which the vehicle was not flying what was sent (a stalled or lost stream).

    Parameters
    ----------
    t_sent_s, value_sent : array
        Sent values and the vehicle time from which each holds [s].
    t_echo_s, value_echo : array
        The vehicle's echo (ATTITUDE_TARGET) of its current setpoint.
    delay : Estimate
        Transport delay (:func:`fit_echo_delay`) [s]: any value sent within its uncertainty
        (plus 10 ms of jitter) of the expected receipt may be the one echoed.
    tol : float
        Largest difference still taken as agreement (value units).

    Returns
    -------
    ndarray
        Times of the echoes that disagree [s].
    """
    ts = np.asarray(t_sent_s, dtype=float)
    vs = np.asarray(value_sent, dtype=float)
    te = np.asarray(t_echo_s, dtype=float)
    ve = np.asarray(value_echo, dtype=float)
    if not math.isfinite(delay.value) or ts.size == 0:
        return np.zeros(0)
    spread = (delay.std if math.isfinite(delay.std) else 0.0) + 0.01
    lo, hi = max(0.0, delay.value - spread), delay.value + spread
    ok = np.isfinite(te) & np.isfinite(ve) & (te > ts[0] + hi) & (te < ts[-1] + lo)
    te, ve = te[ok], ve[ok]
    if te.size == 0:
        return np.zeros(0)
    shifts = np.arange(lo, hi + 0.0025, 0.0025)
    cand = np.stack([hold(ts, vs, te - sh) for sh in shifts])
    return te[np.min(np.abs(cand - ve), axis=0) > tol]


def velocity_noise(t_s, v_m_s, window_s: float = 1.0, order: int = 2) -> Estimate:
    """High-frequency noise of a velocity estimate: the std of the residual after a local
    polynomial fit over ``window_s`` (Savitzky-Golay, the samples taken as uniform at their median
    spacing), divided by ``sqrt(1 - h)`` with ``h`` the fit's weight on the sample itself, so that
    white noise is returned unbiased.

    Parameters
    ----------
    t_s, v_m_s : array
        Sample times [s] and velocity [m/s] of a calm stretch (hover): a manoeuvre the
        polynomial cannot follow counts as noise.
    window_s : float
        Fit window [s].
    order : int
        Polynomial order.

    Returns
    -------
    Estimate
        Noise std [m/s]; std = the std's standard error ``sigma / sqrt(2 n)``.
    """
    t = np.asarray(t_s, dtype=float)
    v = np.asarray(v_m_s, dtype=float)
    ok = np.isfinite(t) & np.isfinite(v)
    t, v = t[ok], v[ok]
    if t.size < 10:
        return Estimate(math.nan, math.nan, "m/s")
    dt = float(np.median(np.diff(t)))
    win = max(order + 3, int(round(window_s / dt)) | 1)
    if win >= t.size:
        return Estimate(math.nan, math.nan, "m/s")
    h0 = float(signal.savgol_coeffs(win, order)[win // 2])
    r = (v - signal.savgol_filter(v, win, order))[win // 2: -(win // 2)]
    sigma = float(np.std(r)) / math.sqrt(1.0 - h0)
    return Estimate(sigma, sigma / math.sqrt(2 * r.size), "m/s")
