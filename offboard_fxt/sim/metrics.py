"""Metrics of control-law.md section 14, computed from a recorded run.

Key names are the ``metrics.json`` keys of the project: ``settle_time_pos_s``,
``settle_time_att_s``, ``rmse_pos_m``, ``iae_pos``, ``peak_pos_m``, ``rmse_att_rad``,
``chatter_index``, ``total_variation``, ``max_abs_torque``, ``energy_torque``,
``observer_max_err_after_tp``, ``observer_rms_err_after_tp``, ``fixed_time_bound_s``, plus a few
diagnostics (guards, thrust energy, per-channel observer errors).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

REQUIRED_KEYS = (
    "settle_time_pos_s",
    "settle_time_att_s",
    "rmse_pos_m",
    "iae_pos",
    "peak_pos_m",
    "rmse_att_rad",
    "chatter_index",
    "total_variation",
    "max_abs_torque",
    "energy_torque",
    "observer_max_err_after_tp",
    "observer_rms_err_after_tp",
    "fixed_time_bound_s",
)
"""Keys every ``metrics.json`` entry holds (section 14)."""

POS_BAND_M = 0.02
"""Position settling band of section 14 [m]."""

ATT_BAND_RAD = 0.01
"""Attitude settling band of section 14 [rad]."""

AFTER_TRANSIENT_S = 5.0
"""Start of the "after transient" window of section 14 [s]."""


def settling_time(t: np.ndarray, err: np.ndarray, band: float) -> float | None:
    """``max_i inf{ t : |e_i(tau)| <= band for all tau >= t }``.

    Parameters
    ----------
    t : ndarray (N,)
        Time [s].
    err : ndarray (N,) or (N, k)
        Errors (unit of ``band``).
    band : float
        Band half-width.

    Returns
    -------
    float or None
        Settling time [s]; None if the last sample is still outside the band.
    """
    e = np.abs(np.asarray(err, dtype=float))
    if e.ndim == 1:
        e = e[:, None]
    out = 0.0
    for i in range(e.shape[1]):
        outside = np.nonzero(~(e[:, i] <= band))[0]
        if outside.size == 0:
            continue
        last = outside[-1]
        if last == len(t) - 1:
            return None
        out = max(out, float(t[last + 1]))
    return out


def compute_metrics(result, *, tp_s: float | None = None, fixed_time_bound_s: float | None = None,
                    after_s: float = AFTER_TRANSIENT_S, pos_band_m: float = POS_BAND_M,
                    att_band_rad: float = ATT_BAND_RAD) -> dict[str, Any]:
    """Section-14 metrics of a :class:`~offboard_fxt.sim.closed_loop.SimResult`.

    Parameters
    ----------
    result : SimResult
        The run (recorded at a uniform step).
    tp_s : float, optional
        Observer predefined time (default: ``result.meta["tp_s"]``, else 2 s).
    fixed_time_bound_s : float, optional
        Theorem-6 bound to report (default: ``result.meta.get("fixed_time_bound_s")``).
    after_s : float
        Start of the after-transient window [s].
    pos_band_m, att_band_rad : float
        Settling bands.

    Returns
    -------
    dict
        The :data:`REQUIRED_KEYS` (floats, or None where undefined) plus ``ts_pos_axes_s``,
        ``observer_max_err_per_channel``, ``observer_rms_err_per_channel``, ``energy_thrust``,
        ``max_tilt_cmd_deg``, ``min_thrust_n``, ``guard_active_fraction``.
    """
    t = result.t
    dt = result.dt_s
    ep = result.err_pos
    ea = result.err_att
    tau = result.torques
    late = t >= after_s
    tp = tp_s if tp_s is not None else float(result.meta.get("tp_s") or 2.0)
    norm_p = np.linalg.norm(ep, axis=1)
    norm_a = np.linalg.norm(ea, axis=1)
    late_idx = np.nonzero(late)[0]
    if late_idx.size >= 2:
        dtau = np.abs(np.diff(tau[late_idx], axis=0))
        chatter = float(np.sum(np.mean(dtau, axis=0) / dt))
        tv = float(np.sum(dtau))
    else:
        chatter = tv = float("nan")
    obs = t >= tp
    dtil = result.d[obs] - result.dhat[obs]
    # only the channels an observer estimates: a controller without a position (or attitude)
    # observer has no estimate there, and the disturbance itself is no observer error
    cfg = result.meta.get("configuration") or {}
    observed = [True] * dtil.shape[1]
    if isinstance(cfg, dict) and dtil.shape[1] == 6:
        observed = [cfg.get("observer") is not None] * 3 + [cfg.get("attitude_observer") is not None] * 3
    dtil_all = dtil
    dtil = dtil[:, [k for k, o in enumerate(observed) if o]]
    ts_axes = [settling_time(t, ep[:, i], pos_band_m) for i in range(3)]
    out: dict[str, Any] = {
        "settle_time_pos_s": settling_time(t, ep, pos_band_m),
        "settle_time_att_s": settling_time(t, ea, att_band_rad),
        "rmse_pos_m": float(np.sqrt(np.mean(norm_p[late] ** 2))) if late.any() else None,
        "iae_pos": float(np.sum(norm_p) * dt),
        "peak_pos_m": float(np.max(norm_p[late])) if late.any() else None,
        "rmse_att_rad": float(np.sqrt(np.mean(norm_a[late] ** 2))) if late.any() else None,
        "chatter_index": chatter,
        "total_variation": tv,
        "max_abs_torque": float(np.max(np.abs(tau))),
        "energy_torque": float(np.sum(tau**2) * dt),
        "observer_max_err_after_tp": float(np.max(np.abs(dtil))) if dtil.size else None,
        "observer_rms_err_after_tp": float(np.sqrt(np.mean(dtil**2))) if dtil.size else None,
        "fixed_time_bound_s": (fixed_time_bound_s if fixed_time_bound_s is not None
                               else result.meta.get("fixed_time_bound_s")),
        "ts_pos_axes_s": ts_axes,
        "observer_max_err_per_channel": ([float(v) if o else None for v, o in
                                          zip(np.max(np.abs(dtil_all), axis=0), observed, strict=True)]
                                         if dtil_all.size else None),
        "observer_rms_err_per_channel": ([float(v) if o else None for v, o in
                                          zip(np.sqrt(np.mean(dtil_all**2, axis=0)), observed, strict=True)]
                                         if dtil_all.size else None),
        "energy_thrust": float(np.sum(result.thrust**2) * dt),
        "max_tilt_cmd_deg": float(np.degrees(np.max(np.abs(result.att_cmd)))),
        "min_thrust_n": float(np.min(result.thrust)),
        "guard_active_fraction": float(np.mean(result.saturated)),
    }
    for key, val in list(out.items()):
        if isinstance(val, float) and not math.isfinite(val):
            out[key] = None
    return out
