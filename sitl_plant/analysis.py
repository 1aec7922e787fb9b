"""Measurements that compare the plant with flights on real autopilots (scipy.signal).

The same functions measure the real-SITL logs (``docs/real-sitl``) and the plant's
flights, so a number in ``sitl_plant/README.md`` means the same on both:

* :func:`hf_noise_std`: high-frequency noise of a signal, the standard deviation of its residual
  after a 1 s local polynomial fit (order 2) on the samples' own time stamps;
* :func:`limit_cycle`: dominant frequency of the thrust command (Welch), its standard deviation,
  and the phase lag of the vertical acceleration behind it at that frequency (cross spectrum).
"""

from __future__ import annotations

import numpy as np
from scipy import signal
from scipy.linalg import lstsq


def uniform(t_s, values, fs_hz: float) -> tuple[np.ndarray, np.ndarray]:
    """``values`` (n,) or (n, k) sampled at increasing ``t_s`` [s], linearly interpolated onto a
    uniform grid of ``fs_hz`` [Hz]; returns the grid and the resampled values."""
    t = np.asarray(t_s, dtype=float)
    v = np.asarray(values, dtype=float)
    tu = np.arange(t[0], t[-1], 1.0 / fs_hz)
    if v.ndim == 1:
        return tu, np.interp(tu, t, v)
    return tu, np.column_stack([np.interp(tu, t, v[:, i]) for i in range(v.shape[1])])


def hf_noise_std(t_s, y, window_s: float = 1.0, order: int = 2) -> float:
    """Standard deviation of ``y`` minus its local polynomial fit over ``window_s`` [s].

    At every sample a polynomial of ``order`` in time is fitted by least squares
    (``scipy.linalg.lstsq``) to the samples within ``window_s / 2`` either side, on their own
    time stamps (no resampling: interpolating jittered samples onto a grid would average
    neighbours and hide part of the noise); the residual is the sample minus the fit there.

    Parameters
    ----------
    t_s, y : array_like
        Sample times [s] (increasing) and values (e.g. a velocity in m/s: the result is in m/s).
    window_s : float
        Length of the fit window [s].
    order : int
        Polynomial order of the fit.

    Returns
    -------
    float
        Residual standard deviation over the samples at least half a window from either end;
        NaN if fewer than three windows of data.
    """
    t = np.asarray(t_s, dtype=float)
    v = np.asarray(y, dtype=float)
    h = 0.5 * window_s
    if t.size < 3 or t[-1] - t[0] < 3 * window_s:
        return float("nan")
    lo = np.searchsorted(t, t - h, side="left")
    hi = np.searchsorted(t, t + h, side="right")
    res = []
    for i in np.nonzero((t - t[0] >= h) & (t[-1] - t >= h))[0]:
        tt = t[lo[i]:hi[i]] - t[i]
        a = np.vander(tt, order + 1)
        coef = lstsq(a, v[lo[i]:hi[i]])[0]
        res.append(v[i] - coef[-1])
    return float(np.std(res))


def limit_cycle(t_s, thrust_norm, vz_up_m_s, fs_hz: float = 30.0, nperseg: int = 256) -> dict:
    """Limit cycle of the thrust command and the vertical response.

    Parameters
    ----------
    t_s : array_like
        Times of the controller ticks [s].
    thrust_norm : array_like
        Normalised thrust command sent at each tick [-].
    vz_up_m_s : array_like
        Vertical velocity (up positive) seen at each tick [m/s]; differentiated on the grid
        (central differences) to the vertical acceleration.
    fs_hz : float
        Uniform grid [Hz].
    nperseg : int
        Welch segment length [samples] (256 at 30 Hz: 0.12 Hz resolution).

    Returns
    -------
    dict
        ``freq_hz`` (dominant frequency of the thrust command, DC excluded), ``thrust_std``,
        ``phase_lag_deg`` (phase of the vertical acceleration behind the thrust command at
        ``freq_hz``; positive = lags).
    """
    _, thr = uniform(t_s, thrust_norm, fs_hz)
    _, vz = uniform(t_s, vz_up_m_s, fs_hz)
    az = np.gradient(vz, 1.0 / fs_hz)
    nps = min(nperseg, thr.size)
    f, p = signal.welch(thr - thr.mean(), fs_hz, nperseg=nps)
    i = int(np.argmax(p[1:])) + 1
    _, pxy = signal.csd(thr - thr.mean(), az - az.mean(), fs_hz, nperseg=nps)
    return {"freq_hz": float(f[i]), "thrust_std": float(np.std(thr)),
            "phase_lag_deg": float(-np.degrees(np.angle(pxy[i])))}
