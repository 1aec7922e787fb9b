"""The plant's disturbances: control-law.md section 13's case 1 (eq (75)) and case 2, and the
gusts of ``--disturbance wind``.

The plant computes these itself rather than borrowing the controller's generator: a wrong
disturbance would otherwise be agreed on by the controller's simulation and the plant. The
realisation is the one control-law.md fixes (ZOH N(0, 1) samples every 10 ms, two cascaded
first-order low-passes, rescaled to a standard deviation, a seed), drawn in the same order as
``offboard_fxt.disturbances`` so that both give the same numbers for the same seed;
tests/plant/test_disturbance.py checks that they do.

Channels are ``(x, y, z, phi, theta, psi)``: accelerations in the ENU world frame [m/s^2] and
angular accelerations about the body roll, pitch, yaw axes (FLU) [rad/s^2], as in the paper.
"""

from __future__ import annotations

import math

import numpy as np


def case1(t_s) -> np.ndarray:
    """Case 1, eq (75): ``(d_x, d_y, d_z)`` [m/s^2] and ``(d_phi, d_theta, d_psi)`` [rad/s^2].

    Parameters
    ----------
    t_s : float or ndarray (N,)
        Time [s].

    Returns
    -------
    ndarray (6,) or (N, 6)
    """
    t = np.asarray(t_s, dtype=float)
    s1, c1, sh = np.sin(t), np.cos(t), np.sin(0.5 * t)
    return np.stack([0.5 * s1, 0.5 * c1, 0.3 * sh + 0.2, 0.5 * s1, 0.5 * c1, 0.3 * sh], axis=-1)


def _lowpass2_zoh(fc_hz: float, hold_s: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Exact zero-order-hold discretisation of ``wc^2 / (s + wc)^2`` as a state-space model.

    Two first-order stages ``x1' = wc (u - x1)``, ``x2' = wc (x1 - x2)``, ``y = x2``; the
    discrete ``(Ad, Bd)`` come from the matrix exponential of the augmented ``[[A, B], [0, 0]]``.
    """
    from scipy.linalg import expm

    wc = 2 * math.pi * fc_hz
    m = np.zeros((3, 3))
    m[:2, :2] = [[-wc, 0.0], [wc, -wc]]
    m[0, 2] = wc
    e = expm(m * hold_s)
    return e[:2, :2], e[:2, 2:], np.array([[0.0, 1.0]])


def band_limited_noise(duration_s: float, seed: int = 1, *, hold_s: float = 0.01,
                       fc_hz: float = 2.0, std: float = 0.2, n_channels: int = 6) -> np.ndarray:
    """Band-limited random process of case 2, sampled every ``hold_s``.

    White N(0, 1) samples held for ``hold_s`` drive two cascaded first-order low-passes at
    ``fc_hz`` (exact for the hold), scaled by the stationary standard deviation of the filter
    (discrete Lyapunov equation) so the process has standard deviation ``std``. A warm-up of 50
    time constants is drawn first, so the output is stationary from the start and a shorter run
    is a prefix of a longer one with the same seed.

    Parameters
    ----------
    duration_s : float
        Length [s]; ``ceil(duration_s / hold_s) + 2`` samples are returned.
    seed : int
        Seed of ``numpy.random.default_rng``.
    hold_s : float
        Hold interval of the white samples [s].
    fc_hz : float
        Corner frequency of each low-pass [Hz].
    std : float
        Standard deviation of the result (unit of the channel).
    n_channels : int
        Number of independent channels.

    Returns
    -------
    ndarray (K, n_channels)
        Samples at ``k * hold_s``.
    """
    from scipy import signal
    from scipy.linalg import solve_discrete_lyapunov

    ad, bd, c = _lowpass2_zoh(fc_hz, hold_s)
    wc = 2 * math.pi * fc_hz
    n = int(np.ceil(duration_s / hold_s)) + 2
    n_warm = int(np.ceil(50.0 / (wc * hold_s))) + 1
    rng = np.random.default_rng(seed)
    white = np.vstack([rng.standard_normal((n_warm, n_channels)), rng.standard_normal((n, n_channels))])
    # The recursion x[k+1] = Ad x[k] + Bd u[k], y[k] = C x[k] from rest, run as its transfer
    # function (lfilter) for speed.
    b, a = signal.ss2tf(ad, bd, c, np.zeros((1, 1)))
    y = signal.lfilter(b.ravel(), a, white, axis=0)[n_warm:]
    var = float((c @ solve_discrete_lyapunov(ad, bd @ bd.T) @ c.T)[0, 0])
    return y * (std / math.sqrt(var))


def case_table(case: str, duration_s: float, seed: int = 1, dt_s: float = 1e-3) -> np.ndarray:
    """Disturbance of ``case`` (``"1"`` or ``"2"``) sampled at ``k * dt_s``, shape (K, 6).

    Case 2's noise, sampled every 10 ms, is linearly interpolated onto the grid: it is the
    output of a low-pass (continuous), not the held white input.

    Raises
    ------
    ValueError
        For any other case.
    """
    n = int(np.ceil(duration_s / dt_s)) + 2
    t = np.arange(n) * dt_s
    if case == "1":
        return case1(t)
    if case == "2":
        hold = 0.01
        noise = band_limited_noise(duration_s, seed, hold_s=hold)
        tn = np.arange(len(noise)) * hold
        return case1(t) + np.column_stack([np.interp(t, tn, noise[:, i]) for i in range(6)])
    raise ValueError(f"unknown disturbance case {case!r}: expected 1 or 2")
