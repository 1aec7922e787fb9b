"""Per-flight metrics of the study, from the arrays either flight path records (one function,
so the single and the batched path are judged alike).

Every metric covers the whole flight unless its name says ``tail`` (the second half, after the
initial error has been taken out: what the disturbance and the noise leave).
"""

from __future__ import annotations

import math

import numpy as np

from offboard_fxt.sim.metrics import settling_time

SETTLE_BAND_M = 0.1
"""Settling band of the position error norm [m]: a few times what the estimate's noise and the
disturbances leave on PX4 SIH (the paper's 0.02 m is for its noise-free model)."""

DIVERGED_M = 3.0
"""A flight whose position error norm exceeds this diverged [m] (six times the initial error)."""

SPECTRUM_MIN_HZ = 1.0
"""Peaks are looked for above this frequency [Hz]."""

SPECTRUM_PEAK_DB = 10.0
"""A peak more than this over its neighbourhood is a limit cycle [dB]."""

SPECTRUM_NEIGHBOURHOOD_HZ = 1.0
"""Half-width of the neighbourhood whose median PSD a bin is compared with [Hz]."""

THRUST_PEAK_FLOOR_PCT_HOVER = 0.5
"""A thrust peak counts only with an RMS amplitude of at least this % of the hover thrust."""

TILT_PEAK_FLOOR_DEG = 0.2
"""A tilt peak counts only with an RMS amplitude of at least this [deg]."""

COLUMNS: dict[str, str] = {
    "rmse_m": "m", "peak_m": "m", "settle_s": "s", "rmse_tail_m": "m", "peak_tail_m": "m",
    "saturated_frac": "-", "thrust_peak_db": "dB", "thrust_peak_hz": "Hz", "tilt_peak_db": "dB",
    "tilt_peak_hz": "Hz", "limit_cycle": "bool", "chatter_thrust_1_s": "1/s",
    "chatter_axis_rad_s": "rad/s", "control_energy_m2_s4": "m^2/s^4", "diverged": "bool",
    "ground_contact": "bool",
}
"""Metric columns of the study table and their units.

``settle_s``: last time the error norm leaves :data:`SETTLE_BAND_M` (NaN: not settled by the end);
``thrust_peak_db``/``tilt_peak_db``: largest spectral excess of the commanded thrust / tilt over
its 1 Hz neighbourhood above 1 Hz among bins above an amplitude floor (NaN: no bin above the
floor), ``limit_cycle`` when either exceeds :data:`SPECTRUM_PEAK_DB`; ``chatter_thrust_1_s``: total
variation of the commanded thrust per second, in hover thrusts; ``chatter_axis_rad_s``: angle
the commanded thrust axis travels per second; ``control_energy_m2_s4``: mean square of the
commanded acceleration ``T/m z_b - g e3``; ``diverged``: error norm above :data:`DIVERGED_M` or a
non-finite value; ``ground_contact``: the vehicle touched the ground after the start."""


def spectrum_peak(t_s, x, *, floor_rms: float = 0.0, fmin_hz: float = SPECTRUM_MIN_HZ,
                  half_width_hz: float = SPECTRUM_NEIGHBOURHOOD_HZ) -> dict:
    """Largest excess of a PSD bin above ``fmin_hz`` over the median of its neighbourhood,
    among bins whose RMS amplitude (PSD x Hann noise bandwidth) is at least ``floor_rms``.

    The series is resampled on a uniform grid at its median tick rate (vehicle time), then
    ``scipy.signal.welch`` (Hann, 4 s segments, half overlap).

    Parameters
    ----------
    t_s : array_like (N,)
        Sample times [s].
    x : array_like (N,)
        Series (any unit).
    floor_rms : float
        Smallest RMS amplitude of a bin that counts (unit of ``x``).
    fmin_hz, half_width_hz : float
        Lowest frequency searched and neighbourhood half-width [Hz].

    Returns
    -------
    dict
        ``excess_db`` (largest counted bin / neighbourhood median, dB; -inf if none counts),
        ``freq_hz`` and ``rms`` of that bin, ``raw_excess_db`` / ``raw_freq_hz`` / ``raw_rms``
        without the floor, ``fs_hz`` the resampling rate (NaN entries when too short).
    """
    from scipy.signal import welch

    t = np.asarray(t_s, dtype=float)
    x = np.asarray(x, dtype=float)
    good = np.isfinite(t) & np.isfinite(x)
    t, x = t[good], x[good]
    if t.size < 64 or t[-1] - t[0] < 8.0:
        return {"excess_db": math.nan, "freq_hz": math.nan, "rms": math.nan, "raw_excess_db": math.nan,
                "raw_freq_hz": math.nan, "raw_rms": math.nan, "fs_hz": math.nan}
    fs = 1.0 / float(np.median(np.diff(t)))
    grid = np.arange(t[0], t[-1], 1.0 / fs)
    xu = np.interp(grid, t, x)
    f, p = welch(xu - xu.mean(), fs=fs, nperseg=min(xu.size, int(4 * fs)), detrend="linear")
    p = np.maximum(p, 1e-30)
    df = f[1] - f[0]
    best = raw = (-math.inf, math.nan, math.nan)
    idx = np.nonzero(f > fmin_hz)[0]
    # every bin's neighbourhood at once: (bins, frequencies), the same test per pair
    dist = np.abs(f[None, :] - f[idx][:, None])
    near = (dist <= half_width_hz) & (dist > 1.5 * df) & (f > 0)[None, :]
    counts = near.sum(axis=1)
    with np.errstate(all="ignore"):
        med = np.nanmedian(np.where(near, p[None, :], np.nan), axis=1) if idx.size else np.zeros(0)
    for i, n_near, m in zip(idx, counts, med, strict=True):
        if n_near < 2:
            continue
        ex = 10.0 * math.log10(p[i] / float(m))
        rms = math.sqrt(p[i] * 1.5 * df)  # Hann window: equivalent noise bandwidth 1.5 bins
        if ex > raw[0]:
            raw = (ex, float(f[i]), rms)
        if rms >= floor_rms and ex > best[0]:
            best = (ex, float(f[i]), rms)
    return {"excess_db": best[0], "freq_hz": best[1], "rms": best[2], "raw_excess_db": raw[0],
            "raw_freq_hz": raw[1], "raw_rms": raw[2], "fs_hz": fs}


def _finite_or_nan(v: float) -> float:
    return float(v) if math.isfinite(v) else math.nan


def flight_metrics(log: dict, *, mass_kg: float, g_m_s2: float, hover_thrust: float) -> dict:
    """The study's metrics of one flight (:data:`COLUMNS`).

    Parameters
    ----------
    log : dict
        Per-tick arrays: ``t_s`` (N,) [s], ``err_enu_m`` (N, 3) true position minus reference
        [m], ``thrust_norm`` (N,) sent [-], ``thrust_n`` (N,) sent [N], ``axis_enu`` (N, 3)
        commanded thrust axis, ``tilt_rad`` (N,) commanded tilt [rad], ``saturated`` (N,),
        ``ground`` (N,) the plant on the ground.
    mass_kg, g_m_s2, hover_thrust : float
        The controller's mass [kg], gravity [m/s^2] and hover thrust [-].

    Returns
    -------
    dict
    """
    t = np.asarray(log["t_s"], dtype=float)
    e3 = np.asarray(log["err_enu_m"], dtype=float).reshape(-1, 3)
    e = np.sqrt(np.sum(e3 * e3, axis=1))
    thr = np.asarray(log["thrust_norm"], dtype=float)
    tilt = np.asarray(log["tilt_rad"], dtype=float)
    axis = np.asarray(log["axis_enu"], dtype=float).reshape(-1, 3)
    dur = float(t[-1] - t[0]) if t.size > 1 else math.nan
    finite = bool(np.all(np.isfinite(e)))
    tail = t >= t[0] + 0.5 * dur
    settle = settling_time(t - t[0], e, SETTLE_BAND_M) if finite else None
    sp_thr = spectrum_peak(t, thr, floor_rms=THRUST_PEAK_FLOOR_PCT_HOVER / 100.0 * hover_thrust)
    sp_tilt = spectrum_peak(t, tilt, floor_rms=math.radians(TILT_PEAK_FLOOR_DEG))
    worst = max(sp_thr["excess_db"], sp_tilt["excess_db"])
    cosang = np.clip(np.sum(axis[1:] * axis[:-1], axis=1), -1.0, 1.0)
    acc = np.asarray(log["thrust_n"], dtype=float)[:, None] / mass_kg * axis
    acc[:, 2] -= g_m_s2
    ground = np.asarray(log["ground"], dtype=bool)
    return {
        "rmse_m": float(np.sqrt(np.mean(e * e))),
        "peak_m": float(np.max(e)),
        "settle_s": math.nan if settle is None else float(settle),
        "rmse_tail_m": float(np.sqrt(np.mean(e[tail] ** 2))),
        "peak_tail_m": float(np.max(e[tail])),
        "saturated_frac": float(np.mean(np.asarray(log["saturated"], dtype=bool))),
        "thrust_peak_db": _finite_or_nan(sp_thr["excess_db"]),
        "thrust_peak_hz": _finite_or_nan(sp_thr["freq_hz"]),
        "tilt_peak_db": _finite_or_nan(sp_tilt["excess_db"]),
        "tilt_peak_hz": _finite_or_nan(sp_tilt["freq_hz"]),
        "limit_cycle": bool(math.isfinite(worst) and worst > SPECTRUM_PEAK_DB),
        "chatter_thrust_1_s": float(np.sum(np.abs(np.diff(thr))) / dur / hover_thrust),
        "chatter_axis_rad_s": float(np.sum(np.arccos(cosang)) / dur),
        "control_energy_m2_s4": float(np.mean(np.sum(acc * acc, axis=1))),
        "diverged": bool(not finite or np.max(e) > DIVERGED_M),
        "ground_contact": bool(np.any(ground[1:])),
    }
