"""Disturbances of control-law.md section 13: case 1 (eq (75), sinusoidal) and case 2
(case 1 plus a seeded band-limited random process).

Channels are ordered ``(x, y, z, phi, theta, psi)``; the first three are accelerations in the
ENU world frame [m/s^2], the last three angular accelerations [rad/s^2].
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

CHANNELS = ("x", "y", "z", "phi", "theta", "psi")


def case1(t_s: float | np.ndarray) -> np.ndarray:
    """Case 1 disturbance, eq (75).

    Parameters
    ----------
    t_s : float or ndarray (N,)
        Time [s].

    Returns
    -------
    ndarray (6,) or (N, 6)
        ``(d_x, d_y, d_z)`` [m/s^2] and ``(d_phi, d_theta, d_psi)`` [rad/s^2].
    """
    t = np.asarray(t_s, dtype=float)
    d = np.stack(
        [
            0.5 * np.sin(t),
            0.5 * np.cos(t),
            0.3 * np.sin(0.5 * t) + 0.2,
            0.5 * np.sin(t),
            0.5 * np.cos(t),
            0.3 * np.sin(0.5 * t),
        ],
        axis=-1,
    )
    return d


def band_limited_noise(
    duration_s: float,
    seed: int = 1,
    *,
    hold_s: float = 0.01,
    fc_hz: float = 2.0,
    std: float = 0.2,
    n_channels: int = 6,
) -> np.ndarray:
    """Band-limited random process of case 2, sampled every ``hold_s``.

    Zero-order-held N(0, 1) samples every ``hold_s`` pass through two cascaded first-order
    low-passes at ``fc_hz`` (discretised exactly for the hold, scipy ``cont2discrete`` with
    ``zoh``), scaled so that the stationary process has standard deviation ``std``. The same
    seed gives the same realisation, and a shorter run is a prefix of a longer one.

    Parameters
    ----------
    duration_s : float
        Length of the realisation [s]; one extra sample is generated past the end.
    seed : int
        Seed of ``numpy.random.default_rng``; the same seed gives the same realisation.
    hold_s : float
        Hold interval of the white samples [s].
    fc_hz : float
        Corner frequency of each low-pass [Hz].
    std : float
        Standard deviation after rescaling (units of the channel).
    n_channels : int
        Number of independent channels.

    Returns
    -------
    ndarray (K, n_channels)
        Samples at ``t_k = k * hold_s``, ``K = ceil(duration_s / hold_s) + 2``.
    """
    from scipy import signal  # imported here: it costs seconds at start-up and few runs need it

    n = int(np.ceil(duration_s / hold_s)) + 2
    rng = np.random.default_rng(seed)
    wc = 2 * np.pi * fc_hz
    # Two cascaded 1st-order low-passes: H(s) = wc^2 / (s + wc)^2, discretised with ZOH.
    num, den, _ = signal.cont2discrete(([wc**2], [1.0, 2 * wc, wc**2]), hold_s, method="zoh")
    b = num.ravel()
    # A fixed warm-up (50 time constants) drawn first makes the start stationary and keeps the
    # realisation a prefix of any longer one with the same seed: a 20 s run and a 60 s run see
    # the same first 20 s.
    n_warm = int(np.ceil(50.0 / (wc * hold_s))) + 1
    warm = rng.standard_normal((n_warm, n_channels))
    white = rng.standard_normal((n, n_channels))
    _, zi_end = signal.lfilter(b, den, warm, axis=0, zi=np.zeros((2, n_channels)))
    out, _ = signal.lfilter(b, den, white, axis=0, zi=zi_end)
    # Rescale by the filter's exact stationary standard deviation (sqrt of the impulse
    # response energy for unit white input), not the sample's, so the scale does not depend on
    # the run length.
    impulse = np.zeros(20 * n_warm)
    impulse[0] = 1.0
    h = signal.lfilter(b, den, impulse)
    out *= std / float(np.sqrt(np.sum(h**2)))
    return out


@dataclass(frozen=True)
class DisturbanceTable:
    """A disturbance realisation sampled on a uniform grid, linearly interpolated.

    Attributes
    ----------
    dt_s : float
        Grid step [s].
    values : ndarray (K, 6)
        Samples at ``k * dt_s``.
    """

    dt_s: float
    values: np.ndarray

    def __call__(self, t_s: float) -> np.ndarray:
        """Disturbance at time ``t_s`` [s], shape (6,); held at the last sample past the end."""
        x = max(t_s, 0.0) / self.dt_s
        k = int(x)
        if k >= len(self.values) - 1:
            return self.values[-1].copy()
        f = x - k
        return (1 - f) * self.values[k] + f * self.values[k + 1]


def make_disturbance(case: str | int, duration_s: float, seed: int = 1, dt_s: float = 1e-3):
    """Sampled disturbance of a case of control-law.md section 13.

    Parameters
    ----------
    case : {"none", "1", "2"} or {0, 1, 2}
        Which disturbance.
    duration_s : float
        Length [s].
    seed : int
        Seed of the random part of case 2.
    dt_s : float
        Grid step of the table [s].

    Returns
    -------
    DisturbanceTable
    """
    c = str(case).lower().replace("case", "")
    n = int(np.ceil(duration_s / dt_s)) + 2
    t = np.arange(n) * dt_s
    if c in ("none", "0"):
        vals = np.zeros((n, 6))
    elif c == "1":
        vals = case1(t)
    elif c == "2":
        hold = 0.01
        noise = band_limited_noise(duration_s, seed, hold_s=hold)
        # The noise is sampled every 10 ms; between samples it is linearly interpolated, since
        # it is the output of a low-pass (continuous), not the held white input.
        tn = np.arange(len(noise)) * hold
        interp = np.stack([np.interp(t, tn, noise[:, i]) for i in range(6)], axis=-1)
        vals = case1(t) + interp
    else:
        raise ValueError(f"unknown disturbance case {case!r}: expected none, 1 or 2")
    vals = np.ascontiguousarray(vals)
    vals.setflags(write=False)
    return DisturbanceTable(dt_s, vals)
