"""Flight log: one CSV row per control tick, a sidecar JSON with the effective configuration, and
a JSON summary.

``flight.csv`` is a plain CSV (one header row, then one row per tick; empty cell = no value), so
any CSV reader gets every column (``pandas.read_csv("flight.csv")``). ``flight.meta.json`` holds
the configuration, the column list and the frame conventions. ``flight.mcap``, written from the
CSV when the log closes, holds the same rows for Foxglove and PlotJuggler
(:mod:`offboard_fxt.runtime.mcaplog`). Every JSON file is strict JSON:
a value that is not finite is written as ``null``. Read a log with :func:`read_log` (which also
reads logs of earlier versions, whose configuration was in ``#`` lines at the top of the CSV).
"""

from __future__ import annotations

import csv
import json
import logging
import math
import os
import threading
from pathlib import Path

import numpy as np

from offboard_fxt.errors import UserError
from offboard_fxt.runtime.rundir import write_atomic

_log = logging.getLogger(__name__)

COLUMNS = (
    "t_s", "t_wall_s", "phase", "segment",
    "x_m", "y_m", "z_m", "vx_m_s", "vy_m_s", "vz_m_s",
    "roll_rad", "pitch_rad", "yaw_rad",
    "xd_m", "yd_m", "zd_m", "vxd_m_s", "vyd_m_s", "vzd_m_s", "yawd_rad",
    "ex_m", "ey_m", "ez_m",
    "dhat_x_m_s2", "dhat_y_m_s2", "dhat_z_m_s2",
    "s_x", "s_y", "s_z",
    "ux_m_s2", "uy_m_s2", "uz_m_s2",
    "thrust_cmd_n", "thrust_sent_n", "thrust_norm",
    "roll_cmd_rad", "pitch_cmd_rad", "yaw_cmd_rad",
    "saturated", "state_age_ms", "compute_ms", "rtt_ms",
    "khat_x", "khat_y", "khat_z",
)
"""Per-tick columns (ENU, positions relative to the arming position)."""

META_NAME = "flight.meta.json"
"""Sidecar of ``flight.csv``: configuration, columns, conventions."""

LOG_FORMAT = {
    "format": "offboard-fxt flight log",
    "version": 2,
    "frame": "ENU world, FLU body; x_m/y_m/z_m and the references relative to the arming position",
    "units": "in each column name's suffix: _s, _m, _m_s, _m_s2, _rad, _n, _ms; thrust_norm 0..1; "
             "saturated 0/1; an empty cell is no value",
    "read_with": "pandas.read_csv('flight.csv'), or csv.DictReader",
}


def strict_json(obj):
    """``obj`` with every non-finite float (NaN, inf) replaced by None, for strict JSON parsers.

    Dicts, lists, tuples, numpy arrays and numpy scalars are walked; anything else is returned
    as it is (``json.dumps``' ``default`` handles dataclasses and the like).
    """
    if isinstance(obj, dict):
        return {k: strict_json(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [strict_json(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return strict_json(obj.tolist())
    if isinstance(obj, np.generic):
        obj = obj.item()
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    return obj


def dumps_strict(obj, **kw) -> str:
    """``json.dumps`` that never writes ``NaN`` or ``Infinity`` (they become ``null``)."""
    def default(o):
        return strict_json(_json_default(o))

    return json.dumps(strict_json(obj), default=default, allow_nan=False, **kw)


class FlightLog:
    """Writes the per-tick CSV as the flight goes (flushed, so a crash leaves a readable file).

    Parameters
    ----------
    directory : Path
        Output directory (created).
    config : dict
        Effective configuration written into the header.
    listeners : sequence of callable (dict) -> None, optional
        Each receives every row as it is logged (the live view); a listener must return at once
        and never raise.
    """

    def __init__(self, directory: Path, config: dict, listeners=()) -> None:
        from offboard_fxt.runtime.mcaplog import MCAP_NAME

        self.dir = Path(directory)
        self.csv_path = self.dir / "flight.csv"
        self.meta_path = self.dir / META_NAME
        self.summary_path = self.dir / "summary.json"
        self.mcap_path = self.dir / MCAP_NAME
        self.error: str | None = None
        """Why logging stopped (a write failed: disk full, file too large...; the file was
        deleted), else None."""
        self.summary_error: str | None = None
        """Why the summary could not be written, else None."""
        self.listeners = tuple(listeners)
        try:
            self.dir.mkdir(parents=True, exist_ok=True)
            meta = {**LOG_FORMAT, "columns": list(COLUMNS), "config": config}
            write_atomic(self.meta_path, dumps_strict(meta, indent=1, sort_keys=True) + "\n")
            self._f = self.csv_path.open("w", newline="")
            self._w = csv.writer(self._f)
            self._w.writerow(COLUMNS)
        except OSError as exc:
            # before take-off: refuse to fly without a log rather than fly blind
            raise UserError(f"flight log {self.dir}: cannot write ({exc.strerror or exc})") from None
        self.rows = 0
        self._modes: list[tuple[int, str]] = []  # (row, the autopilot's mode) at each change
        self._mcap_thread: threading.Thread | None = None

    def _failed(self, exc: OSError | str) -> None:
        # in flight a log failure must not stop the control loop: stop logging, tell the user once
        # (the runtime then ends the flight)
        if self.error is None:
            why = exc if isinstance(exc, str) else f"write failed ({exc.strerror or exc})"
            self.error = f"flight log {self.csv_path}: {why}; logging stopped"
            _log.warning("%s", self.error)

    def row(self, values: dict) -> None:
        """Append one tick (missing columns are written empty) to ``flight.csv`` and
        hand it to the listeners; after a write error, only the listeners."""
        for listener in self.listeners:
            listener(values)
        if self.error is not None:
            return
        try:
            self._w.writerow([_fmt(values.get(c, "")) for c in COLUMNS])
            self.rows += 1
            if self.rows % 50 == 0:
                self._f.flush()
                if os.fstat(self._f.fileno()).st_nlink == 0:
                    # writes into a deleted file succeed and are lost with it
                    self._failed("the file was deleted")
        except OSError as exc:
            self._failed(exc)
            return
        mode = values.get("mode")
        if mode is not None and (not self._modes or self._modes[-1][1] != mode):
            self._modes.append((self.rows - 1, mode))

    def _trim_partial_row(self) -> None:
        """After a failed write (a full disk takes part of a buffer), with the file closed: cut
        it back to its last whole row, so what is on disk is the log up to there (shrinking a
        file needs no space)."""
        try:
            with self.csv_path.open("r+b") as f:
                size = f.seek(0, os.SEEK_END)
                back = min(size, 1 << 16)
                f.seek(size - back)
                end = f.read(back).rfind(b"\n")
                if end >= 0 and end + 1 < back:
                    f.truncate(size - back + end + 1)
        except OSError:
            pass  # the failure is reported; the reader leaves a cut last line out too

    def close(self, wait_mcap: bool = True) -> None:
        """Flush and close the CSV, then write ``flight.mcap`` from it (idempotent; a failure is
        reported, not raised: the CSV is the log that must not be lost).

        Parameters
        ----------
        wait_mcap : bool
            Wait for the MCAP file. False writes it in a thread of its own and returns at once
            (the flight's end is not held up by it); :meth:`wait_mcap` waits for it, and the
            interpreter does not exit before it is written.
        """
        if self._f.closed:
            if wait_mcap:
                self.wait_mcap()
            return
        try:
            self._f.flush()
        except OSError as exc:
            self._failed(exc)
        try:
            self._f.close()
        except OSError:
            pass  # the buffer that could not be flushed is already reported
        if self.error is not None:
            self._trim_partial_row()
        if self.error is None:
            self._mcap_thread = threading.Thread(target=self._write_mcap, name="flight-mcap")
            self._mcap_thread.start()
            if wait_mcap:
                self.wait_mcap()

    def _write_mcap(self) -> None:
        from offboard_fxt.runtime.mcaplog import write_mcap

        try:
            write_mcap(self.csv_path, self.mcap_path, self._modes)
        except Exception as exc:  # a viewer's copy: never an error of the flight
            _log.warning("flight log %s: not written (%s); the CSV is complete", self.mcap_path, exc)

    def wait_mcap(self, timeout_s: float | None = None) -> bool:
        """Wait until ``flight.mcap`` is written (after :meth:`close`); True when it exists."""
        if self._mcap_thread is not None:
            self._mcap_thread.join(timeout_s)
        return self.mcap_path.exists()

    def write_summary(self, summary: dict) -> Path | None:
        """Write the JSON summary next to the CSV, whole (:func:`write_atomic`); return its path,
        or None when it could not be written (:attr:`summary_error` says why)."""
        try:
            write_atomic(self.summary_path, summary_text(summary))
        except OSError as exc:
            self.summary_error = f"{self.summary_path}: {exc.strerror or exc}"
            _log.info("summary not written: %s", self.summary_error)
            return None
        return self.summary_path


def summary_text(summary: dict) -> str:
    """The summary as the strict JSON text of ``summary.json``."""
    return dumps_strict(summary, indent=2) + "\n"


def _fmt(v):
    if isinstance(v, float):
        return "" if math.isnan(v) else f"{v:.10g}"
    if isinstance(v, bool):
        return int(v)
    return v


def _json_default(o):
    if isinstance(o, np.ndarray):
        return o.tolist()
    if isinstance(o, np.generic):
        return o.item()
    if hasattr(o, "__dict__"):
        return {k: v for k, v in vars(o).items() if not k.startswith("_")}
    return str(o)


def read_log(path) -> tuple[dict, dict[str, np.ndarray]]:
    """Read a flight CSV.

    Parameters
    ----------
    path : str or Path
        ``flight.csv``, ``flight.mcap`` or the directory holding them (the CSV if both).

    Returns
    -------
    config : dict
        The configuration (from ``flight.meta.json``, or an older log's ``# config:`` line, or
        the MCAP file's metadata).
    columns : dict of str -> ndarray
        Numeric columns as float arrays (empty cells NaN); ``phase`` and ``segment`` as strings.
    """
    p = Path(path)
    if p.is_dir():
        p = p / "flight.csv" if (p / "flight.csv").exists() or not (p / "flight.mcap").exists() else p / "flight.mcap"
    if p.suffix == ".mcap":
        from offboard_fxt.runtime.mcaplog import read_mcap

        return read_mcap(p)
    config: dict = {}
    meta = p.with_name(p.stem + ".meta.json")  # flight.csv -> flight.meta.json
    if meta.exists():
        config = json.loads(meta.read_text()).get("config", {})
    with p.open(newline="") as f:
        lines = []
        for line in f:
            if line.startswith("# config: "):
                config = json.loads(line[len("# config: "):])
            elif not line.startswith("#"):
                lines.append(line)
    if len(lines) > 1 and not lines[-1].endswith("\n"):
        # every row is written whole with its line end: a last line without one was cut by a
        # full disk or a killed process, and is left out rather than misread
        lines.pop()
    rows = list(csv.reader(lines))
    if not rows:
        raise ValueError(f"{p}: no header row")
    header, data = rows[0], rows[1:]
    cols: dict[str, np.ndarray] = {}
    for i, name in enumerate(header):
        vals = [r[i] if i < len(r) else "" for r in data]
        if name in ("phase", "segment"):
            cols[name] = np.array(vals, dtype=object)
        else:
            cols[name] = np.array([float(v) if v not in ("",) else math.nan for v in vals])
    return config, cols


def tracking_metrics(t_s, err_norm_m, flying_mask, settle_band_m: float) -> dict:
    """Tracking metrics over the ticks after takeoff.

    Parameters
    ----------
    t_s : array
        Vehicle time of each tick [s].
    err_norm_m : array
        Position error norm [m].
    flying_mask : array of bool
        Ticks that count (after the takeoff segment, while our controller flies).
    settle_band_m : float
        Band of the settle time [m].

    Returns
    -------
    dict
        ``rmse_m``, ``peak_m``, ``settle_s`` (from the first counted tick until the error stays
        inside the band; NaN if it never does), ``n``, ``duration_s``.
    """
    t = np.asarray(t_s, dtype=float)[flying_mask]
    e = np.asarray(err_norm_m, dtype=float)[flying_mask]
    if e.size == 0:
        return {"rmse_m": math.nan, "peak_m": math.nan, "settle_s": math.nan, "n": 0,
                "duration_s": 0.0, "settle_band_m": settle_band_m}
    outside = np.nonzero(e > settle_band_m)[0]
    if outside.size == 0:
        settle = 0.0
    elif outside[-1] == e.size - 1:
        settle = math.nan
    else:
        settle = float(t[outside[-1] + 1] - t[0])
    return {
        "rmse_m": float(np.sqrt(np.mean(e**2))),
        "peak_m": float(np.max(e)),
        "settle_s": settle,
        "settle_band_m": settle_band_m,
        "n": int(e.size),
        "duration_s": float(t[-1] - t[0]),
    }


def percentiles(values, qs=(50, 99)) -> dict:
    """``{"p50": ..., "p99": ...}`` of a sample (NaN when empty)."""
    a = np.asarray(values, dtype=float)
    a = a[np.isfinite(a)]
    return {f"p{q}": (float(np.percentile(a, q)) if a.size else math.nan) for q in qs}


TAKEOFF_SETTLE_S = 3.0
"""Window after the take-off segment in which a vertical overshoot still counts [s]."""


def takeoff_metrics(t_s, err_norm_m, err_z_m, seg_kinds, settle_s: float = TAKEOFF_SETTLE_S) -> dict:
    """The take-off's own figures, so tracking metrics after it do not hide it.

    Parameters
    ----------
    t_s : array
        Vehicle time of each tick [s].
    err_norm_m : array
        Position error norm [m].
    err_z_m : array
        Vertical error ``z - z_d`` (ENU, up) [m].
    seg_kinds : array of str
        Segment kind per tick (``takeoff`` for the take-off ticks).
    settle_s : float
        Time after the take-off segment that still counts for the overshoot [s].

    Returns
    -------
    dict
        ``overshoot_m`` (largest height above the reference during the take-off and the
        ``settle_s`` after it, 0 if never above), ``rmse_m`` and ``peak_m`` of the error norm
        over the take-off segment, ``duration_s``, ``n``; NaN without take-off ticks.
    """
    t = np.asarray(t_s, dtype=float)
    e = np.asarray(err_norm_m, dtype=float)
    ez = np.asarray(err_z_m, dtype=float)
    kinds = np.asarray(seg_kinds, dtype=object)
    idx = np.nonzero(kinds == "takeoff")[0]
    if idx.size == 0:
        return {"overshoot_m": math.nan, "rmse_m": math.nan, "peak_m": math.nan, "duration_s": 0.0,
                "n": 0, "settle_window_s": settle_s}
    seg = slice(idx[0], idx[-1] + 1)
    window = (t >= t[idx[0]]) & (t <= t[idx[-1]] + settle_s)
    return {
        "overshoot_m": float(max(0.0, np.max(ez[window]))),
        "rmse_m": float(np.sqrt(np.mean(e[seg] ** 2))),
        "peak_m": float(np.max(e[seg])),
        "duration_s": float(t[idx[-1]] - t[idx[0]]),
        "n": int(idx.size),
        "settle_window_s": settle_s,
    }
