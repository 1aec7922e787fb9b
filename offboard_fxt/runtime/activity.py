"""Attitude activity in steady flight: how much the commanded roll and pitch vary in holds.

A position loop that chases its estimate's noise tilts the vehicle back and forth while the
reference stands still. The measure is the standard deviation of the commanded roll and pitch
over the ticks of the mission's ``hold`` segments, each hold about its own mean (a steady tilt
holding against wind is not activity), pooled over the holds. The same function reads a flight
log (:func:`hold_activity_from_log`), the arrays of an in-process flight and a bench's series.
Pure: numpy only.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

HOLD_KIND = "hold"
"""Segment kind whose ticks count."""

MIN_HOLD_SAMPLES = 5
"""A hold with fewer usable ticks is left out (its std would say nothing)."""


@dataclass(frozen=True)
class HoldActivity:
    """Roll/pitch command activity in holds (:func:`hold_activity`).

    Attributes
    ----------
    roll_std_deg, pitch_std_deg : float
        Pooled standard deviation of the commanded roll and pitch about each hold's mean [deg]
        (NaN without a usable hold).
    n_holds : int
        Holds that counted.
    n_samples : int
        Ticks that counted.
    duration_s : float
        Time they span [s] (sum over the holds).
    per_hold : tuple of (float, float, float, float)
        ``(t_start_s, duration_s, roll_std_deg, pitch_std_deg)`` of each hold that counted.
    """

    roll_std_deg: float
    pitch_std_deg: float
    n_holds: int
    n_samples: int
    duration_s: float
    per_hold: tuple[tuple[float, float, float, float], ...] = ()

    @property
    def max_std_deg(self) -> float:
        """The larger of the roll and pitch figures [deg]."""
        return max(self.roll_std_deg, self.pitch_std_deg)


def _kind(label) -> str:
    """Segment kind of a label: ``"hold"`` and a log's ``"3:hold"`` are both ``"hold"``."""
    return str(label).rsplit(":", 1)[-1].strip()


def _runs(labels: np.ndarray) -> list[tuple[int, int]]:
    """``[start, end)`` index ranges of consecutive equal labels whose kind is a hold."""
    out = []
    i, n = 0, labels.size
    while i < n:
        j = i + 1
        while j < n and labels[j] == labels[i]:
            j += 1
        if _kind(labels[i]) == HOLD_KIND:
            out.append((i, j))
        i = j
    return out


def hold_activity(t_s, segment, roll_cmd_rad, pitch_cmd_rad, *, settle_s: float = 0.0,
                  min_samples: int = MIN_HOLD_SAMPLES) -> HoldActivity:
    """Roll/pitch command std in the holds of a flight.

    Parameters
    ----------
    t_s : array_like (N,)
        Tick times [s], increasing.
    segment : array_like (N,)
        Segment of each tick: its kind (``"hold"``) or a log's ``"index:kind"``; consecutive
        ticks with the same label are one segment.
    roll_cmd_rad, pitch_cmd_rad : array_like (N,)
        Commanded roll and pitch [rad] (non-finite ticks are left out).
    settle_s : float
        Time at the start of each hold left out [s] (the end of the previous segment's
        transient; 0 counts the whole hold).
    min_samples : int
        Fewest usable ticks for a hold to count.

    Returns
    -------
    HoldActivity

    Raises
    ------
    ValueError
        If the arrays differ in length or ``settle_s`` is negative.

    Examples
    --------
    >>> import numpy as np
    >>> t = np.arange(10) / 10.0
    >>> seg = ["goto"] * 4 + ["hold"] * 6
    >>> roll = np.radians([9, 9, 9, 9, 1, -1, 1, -1, 1, -1])
    >>> round(hold_activity(t, seg, roll, np.zeros(10)).roll_std_deg, 3)
    1.0
    """
    t = np.asarray(t_s, dtype=float).reshape(-1)
    labels = np.asarray(segment, dtype=object).reshape(-1)
    roll = np.asarray(roll_cmd_rad, dtype=float).reshape(-1)
    pitch = np.asarray(pitch_cmd_rad, dtype=float).reshape(-1)
    if not (t.size == labels.size == roll.size == pitch.size):
        raise ValueError(f"hold_activity: arrays differ in length ({t.size}, {labels.size}, "
                         f"{roll.size}, {pitch.size})")
    if not (settle_s >= 0.0 and math.isfinite(settle_s)):
        raise ValueError(f"hold_activity: settle_s must be >= 0, got {settle_s!r}")
    sum_r = sum_p = 0.0
    n_all = 0
    dur = 0.0
    per: list[tuple[float, float, float, float]] = []
    for a, b in _runs(labels):
        keep = (t[a:b] >= t[a] + settle_s) & np.isfinite(roll[a:b]) & np.isfinite(pitch[a:b])
        keep &= np.isfinite(t[a:b])
        if int(keep.sum()) < max(2, int(min_samples)):
            continue
        r, p, tt = roll[a:b][keep], pitch[a:b][keep], t[a:b][keep]
        dr, dp = r - r.mean(), p - p.mean()
        sum_r += float(dr @ dr)
        sum_p += float(dp @ dp)
        n_all += r.size
        span = float(tt[-1] - tt[0])
        dur += span
        per.append((float(tt[0]), span, math.degrees(float(np.sqrt(np.mean(dr * dr)))),
                    math.degrees(float(np.sqrt(np.mean(dp * dp))))))
    if n_all == 0:
        return HoldActivity(math.nan, math.nan, 0, 0, 0.0, ())
    return HoldActivity(math.degrees(math.sqrt(sum_r / n_all)), math.degrees(math.sqrt(sum_p / n_all)),
                        len(per), n_all, dur, tuple(per))


def hold_activity_from_log(columns: dict, **kw) -> HoldActivity:
    """:func:`hold_activity` of a flight log's columns (``offboard_fxt.runtime.flightlog.read_log``:
    ``t_s``, ``segment``, ``roll_cmd_rad``, ``pitch_cmd_rad``); keyword arguments as there."""
    return hold_activity(columns["t_s"], columns["segment"], columns["roll_cmd_rad"],
                         columns["pitch_cmd_rad"], **kw)


__all__ = ["HOLD_KIND", "MIN_HOLD_SAMPLES", "HoldActivity", "hold_activity", "hold_activity_from_log"]
