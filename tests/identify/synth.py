"""Synthetic telemetry with known parameters for the identification tests."""

from __future__ import annotations

import numpy as np

from offboard_fxt.identify.fit import fine_grid, first_order, hold


def steps(t_cmd_s, amplitude, period_s, t_start_s=2.0):
    """A square wave of +-amplitude with the given period, zero before ``t_start_s``."""
    t = np.asarray(t_cmd_s)
    sq = np.where(((t - t_start_s) // (period_s / 2)) % 2 == 0, 1.0, -1.0) * amplitude
    return np.where(t >= t_start_s, sq, 0.0)


def vertical(*, hover=0.5, gain=None, tau=0.05, theta=0.03, drag=0.3, noise=0.02, rate_hz=30.0,
             cmd_rate_hz=None, amp=0.03, period=1.0, duration=20.0, seed=0, g=9.81, jitter=True):
    """Velocity samples and thrust commands of the vertical model with known parameters."""
    rng = np.random.default_rng(seed)
    gain = g / hover if gain is None else gain
    dt = 1.0 / rate_hz
    t = np.cumsum(np.full(int(duration * rate_hz), dt))
    if jitter:
        t = np.round(t + rng.uniform(-0.002, 0.002, t.size), 3)  # ms time stamps
    tc = t.copy() if cmd_rate_hz is None else np.arange(0.0, duration, 1.0 / cmd_rate_hz)
    u = hover + steps(tc, amp, period) + rng.normal(0, 0.004, tc.size)
    tf = fine_grid(0.0, t[-1] + 0.1)
    y = first_order(hold(tc, u, tf), tau)
    y = np.interp(tf - theta, tf, y)
    v = np.zeros(tf.size)
    for i in range(1, tf.size):  # drag feeds back on the velocity: integrate explicitly
        a = gain * (y[i - 1] - hover) - drag * v[i - 1]
        v[i] = v[i - 1] + a * (tf[1] - tf[0])
    vz = np.interp(t, tf, v) + rng.normal(0, noise, t.size)
    return t, vz, tc, u


def attitude(*, tau=0.12, theta=0.02, gain=1.0, noise_rad=0.002, rate_hz=100.0, cmd_rate_hz=30.0,
             amp_rad=0.06, period=1.2, duration=20.0, seed=0):
    """Angle samples and commands of the first-order + dead-time attitude model."""
    rng = np.random.default_rng(seed)
    tc = np.arange(0.0, duration, 1.0 / cmd_rate_hz)
    uc = steps(tc, amp_rad, period) + rng.normal(0, 0.004, tc.size)
    tf = fine_grid(0.0, duration)
    y = gain * np.interp(tf - theta, tf, first_order(hold(tc, uc, tf), tau))
    t = np.arange(0.5, duration, 1.0 / rate_hz)
    return t, np.interp(t, tf, y) + rng.normal(0, noise_rad, t.size), tc, uc


def accel(*, hover=0.5, tau=0.05, theta=0.0, noise=1.4, rate_hz=250.0, cmd_rate_hz=30.0, amp=0.08,
          period=0.3, duration=16.0, seed=0, g=9.81):
    """Body-up specific force samples (an accelerometer) and thrust commands of the model
    ``f_up = K lag_tau(u(t - theta))`` with white noise (PX4 SIH's 1.4 m/s^2 z by default)."""
    rng = np.random.default_rng(seed)
    gain = g / hover
    tc = np.arange(0.0, duration, 1.0 / cmd_rate_hz)
    u = hover + steps(tc, amp, period) + rng.normal(0, 0.004, tc.size)
    tf = fine_grid(0.0, duration)
    y = np.interp(tf - theta, tf, first_order(hold(tc, u, tf), tau))
    t = np.arange(1.0, duration, 1.0 / rate_hz)
    return t, gain * np.interp(t, tf, y) + rng.normal(0, noise, t.size), tc, u


def echo(t_sent_s, value_sent, *, delay_s=0.02, jitter_s=0.03, rate_hz=250.0, seed=0):
    """A setpoint echo: each command received ``delay_s`` plus an exponential jitter (mean
    ``jitter_s``) after it was sent (never overtaking the one before), echoed at ``rate_hz``.

    Returns
    -------
    (t_receipt, t_echo, value_echo)
    """
    rng = np.random.default_rng(seed)
    ts = np.asarray(t_sent_s, dtype=float)
    rx = np.maximum.accumulate(ts + delay_s + rng.exponential(jitter_s, ts.size))
    te = np.arange(rx[0], rx[-1] + 0.1, 1.0 / rate_hz)  # from the first receipt: nothing flown before
    return rx, te, hold(rx, value_sent, te)
