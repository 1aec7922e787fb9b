"""What a flight measured: per-step tracking rows, state ages, compute times, sent setpoints,
and the summary sections built from them. No clock, no link: callers pass times and objects.
"""

from __future__ import annotations

import math

import numpy as np

from offboard_fxt.runtime.activity import hold_activity
from offboard_fxt.runtime.flightlog import percentiles, takeoff_metrics, tracking_metrics


class FlightRecorder:
    """Statistics of one flight and the summary's measurement sections.

    Parameters
    ----------
    settle_band_m : float
        Band of the settle-time metric [m].
    """

    def __init__(self, settle_band_m: float) -> None:
        self.settle_band_m = settle_band_m
        self.compute_s: list[float] = []
        self.ages_s: list[float] = []
        self.sent_times_vehicle: list[float] = []
        self.rows: dict[str, list] = {"t": [], "e": [], "phase": [], "hover": [], "seg": [], "z_err": [],
                                      "label": [], "roll": [], "pitch": []}
        self.observer_bound_ticks = 0
        self.observer_z_clip_ticks = 0

    def step(self, t_s: float, err_m: float, phase: str, hover_thrust: float, segment: str,
             z_err_m: float, label: str | None = None, roll_cmd_rad: float = math.nan,
             pitch_cmd_rad: float = math.nan) -> None:
        """Record one control step: vehicle time [s], position error norm [m], phase, the hover
        thrust the observer implies (normalized), segment kind, vertical error [m]; the segment's
        label (``"index:kind"``, so two holds in a row stay two; default the kind) and the
        commanded roll and pitch [rad] (the hold activity)."""
        r = self.rows
        r["t"].append(t_s)
        r["e"].append(err_m)
        r["phase"].append(phase)
        r["hover"].append(hover_thrust)
        r["seg"].append(segment)
        r["z_err"].append(z_err_m)
        r["label"].append(segment if label is None else label)
        r["roll"].append(roll_cmd_rad)
        r["pitch"].append(pitch_cmd_rad)

    def observer(self, estimate_at_clip, gain_at_bound) -> None:
        """Count one control step's observer bounds (:meth:`ControlStep.observer_at_bound`)."""
        if bool(estimate_at_clip[2]):
            self.observer_z_clip_ticks += 1
        if bool(estimate_at_clip.any() or gain_at_bound.any()):
            self.observer_bound_ticks += 1

    def sent(self, t_vehicle_s: float) -> None:
        """Record a setpoint sent while flying, at vehicle time [s]."""
        self.sent_times_vehicle.append(t_vehicle_s)

    @property
    def last_error_m(self) -> float:
        """Position error of the last step [m] (NaN before any)."""
        return self.rows["e"][-1] if self.rows["e"] else math.nan

    def measurements(self, hover_configured: float) -> dict:
        """``tracking``, ``takeoff``, ``hover_thrust``, ``observer`` and ``activity`` sections of
        the summary.

        Tracking metrics are taken after the take-off segment (:func:`tracking_metrics`); the take-off
        has its own section, so no phase is left out. ``activity`` is the commanded roll and
        pitch std in the mission's holds, each about its own mean
        (:func:`~offboard_fxt.runtime.activity.hold_activity`; None without a hold).
        """
        rows = self.rows
        t = np.asarray(rows["t"], dtype=float)
        e = np.asarray(rows["e"], dtype=float)
        seg = np.asarray(rows["seg"], dtype=object)
        after_takeoff = np.zeros(t.size, dtype=bool)
        if t.size:
            idx = np.nonzero(seg == "takeoff")[0]
            start = idx[-1] + 1 if idx.size else 0
            after_takeoff[start:] = True
        hover = np.asarray(rows["hover"], dtype=float)[after_takeoff] if t.size else np.array([])
        return {
            "tracking": tracking_metrics(t, e, after_takeoff, self.settle_band_m),
            "takeoff": takeoff_metrics(t, e, np.asarray(rows["z_err"], dtype=float), seg),
            "hover_thrust": {
                "configured": hover_configured,
                "implied_by_observer": float(np.median(hover)) if hover.size else math.nan,
            },
            "observer": {"ticks": int(t.size), "at_bound_ticks": self.observer_bound_ticks,
                         "z_estimate_at_clip_ticks": self.observer_z_clip_ticks},
            "activity": self._activity(t),
        }

    def _activity(self, t: np.ndarray) -> dict | None:
        rows = self.rows
        act = hold_activity(t, rows["label"], rows["roll"], rows["pitch"])
        if act.n_holds == 0:
            return None
        return {"hold_roll_std_deg": act.roll_std_deg, "hold_pitch_std_deg": act.pitch_std_deg,
                "holds": act.n_holds, "hold_s": act.duration_s}

    def link_section(self, tel, stats, elapsed_wall_s: float) -> dict:
        """The summary's ``link`` statistics (without the autopilot name and saturation count).

        Parameters
        ----------
        tel : Telemetry or None
            The link's telemetry (message rates, speed factor).
        stats : LinkStats
            The link's counters.
        elapsed_wall_s : float
            Wall time since the flight started [s] (for the message rates).
        """
        sent = np.asarray(self.sent_times_vehicle, dtype=float)
        ok = sent.size > 2 and sent[-1] > sent[0]
        sent_rate = float((sent.size - 1) / (sent[-1] - sent[0])) if ok else math.nan
        max_gap = float(np.max(np.diff(sent))) if sent.size > 2 else math.nan
        return {
            "telemetry_rates_hz": ({k: round(v.count / max(elapsed_wall_s, 1e-9), 2)
                                    for k, v in sorted(tel.rates.items())} if tel else {}),
            "state_age_ms": {k: v * 1e3 for k, v in percentiles(self.ages_s).items()},
            "compute_ms": {k: v * 1e3 for k, v in percentiles(self.compute_s).items()},
            "setpoint_rate_hz_vehicle_time": sent_rate,
            "setpoint_max_gap_s_vehicle_time": max_gap,
            "setpoints_sent": stats.setpoints_sent,
            "setpoints_refused": stats.setpoints_refused,
            "rtt_ms_p50": stats.rtt_p50_s() * 1e3,
            "foreign_messages_ignored": stats.foreign_messages,
            "speed_factor": tel.clock.speed if tel else math.nan,
        }
