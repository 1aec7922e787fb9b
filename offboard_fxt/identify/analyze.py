"""From a flight log (and the identification flight's extra files, when present) to the fits.

Reads ``flight.csv`` (the runtime's per-tick log) and, next to it, ``attitude.csv``,
``target.csv``, ``link.json`` and ``excitation.csv`` (written by the identification flight);
a plain flight log works too, with the attitude at the state rate and no setpoint echo.
"""

from __future__ import annotations

import csv
import json
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from offboard_fxt.errors import UserError
from offboard_fxt.identify import fit as F

VELOCITY_WINDOW_S = 1.0
"""Windows of the vertical fit's free velocity offsets [s]: short enough that the closed loop's
slow corrections and the estimate's slow bias do not enter the fit."""
WINDOW_TAIL_S = 0.4
"""Time after an excitation window still used (the response to its last step) [s]."""
AIRBORNE_MIN_Z_M = 0.3
MIN_R2_VERTICAL = 0.6
MIN_R2_ATTITUDE = 0.8
"""Least share of the data's variance a fit must explain to be used (the identification flights
on the bundled airframes: 0.83-0.998 vertical, 0.91-0.999 attitude; a steady helix log: 0.19)."""
STALE_BEFORE_S = 0.3
STALE_AFTER_S = 1.0
"""Data left out before and after an echo that shows the vehicle flying a stale setpoint [s]:
the 10 Hz echo period and the dead time before; after, also the time the fitted models take to
forget the wrong input they were driven with (several time constants)."""
ECHO_TOL_THRUST = 0.01
ECHO_TOL_ANGLE_RAD = 0.01
"""Samples below this height (arming point = 0) are left out: ground contact holds the vehicle."""


@dataclass
class Identification:
    """Everything identified from one flight.

    Attributes
    ----------
    vertical : ResponseFit or None
        Vertical thrust response (hover thrust, gain, lag, dead time, drag).
    roll, pitch : ResponseFit or None
        Attitude response per axis.
    link_delay : Estimate
        One-way link delay from TIMESYNC [s].
    echo_delay : Estimate
        Setpoint transport delay from the ATTITUDE_TARGET echo [s] (state time -> applied).
    velocity_noise : Estimate
        High-frequency noise of the velocity estimate in the calm hover before the excitation
        (mean over the three axes) [m/s].
    problems : list of str
        Why a quantity could not be identified (one line each).
    source : str
        The log read.
    speed : float
        Plant speed factor during the flight.
    autopilot : str
    """

    vertical: F.ResponseFit | None = None
    roll: F.ResponseFit | None = None
    pitch: F.ResponseFit | None = None
    link_delay: F.Estimate = field(default_factory=lambda: F.Estimate(math.nan, math.nan, "s"))
    echo_delay: F.Estimate = field(default_factory=lambda: F.Estimate(math.nan, math.nan, "s"))
    velocity_noise: F.Estimate = field(default_factory=lambda: F.Estimate(math.nan, math.nan, "m/s"))
    problems: list[str] = field(default_factory=list)
    source: str = ""
    speed: float = 1.0
    autopilot: str = ""
    config: dict = field(default_factory=dict)

    @property
    def complete(self) -> bool:
        """True when the vertical response and both attitude axes were identified."""
        return self.vertical is not None and self.roll is not None and self.pitch is not None

    @property
    def attitude_tau_s(self) -> float:
        """Mean of the roll and pitch time constants identified [s] (NaN if neither)."""
        v = [f["tau_s"].value for f in (self.roll, self.pitch) if f is not None]
        return float(np.mean(v)) if v else math.nan

    @property
    def attitude_rise_s(self) -> float:
        """The attitude loop's own 63 % rise time: time constant + dead time, less the link's
        round trip (TIMESYNC; the loop's delay compensation handles that part) [s]."""
        rtt = 2 * self.link_delay.value if math.isfinite(self.link_delay.value) else 0.0
        tau = self.attitude_tau_s
        return max(tau, tau + self.attitude_dead_time_s - rtt) if math.isfinite(tau) else math.nan

    @property
    def attitude_dead_time_s(self) -> float:
        """Mean of the roll and pitch dead times identified [s]."""
        v = [f["dead_time_s"].value for f in (self.roll, self.pitch) if f is not None]
        return float(np.mean(v)) if v else math.nan


def _read_csv(path: Path) -> dict[str, np.ndarray]:
    with path.open(newline="") as f:
        rows = list(csv.reader(f))
    if not rows:
        return {}
    head, data = rows[0], rows[1:]
    out = {}
    for i, name in enumerate(head):
        vals = [r[i] if i < len(r) else "" for r in data]
        try:
            out[name] = np.array([float(v) if v != "" else math.nan for v in vals])
        except ValueError:
            out[name] = np.array(vals, dtype=object)
    return out


def load(path) -> tuple[dict, dict, Path]:
    """Read a flight log: ``(config, columns, directory)``."""
    from offboard_fxt.runtime.flightlog import read_log

    p = Path(path)
    csv_path = p / "flight.csv" if p.is_dir() else p
    if not csv_path.exists():
        raise UserError(f"{csv_path}: no such flight log")
    try:
        config, cols = read_log(csv_path)
    except (ValueError, KeyError, json.JSONDecodeError, OSError) as exc:
        raise UserError(f"{csv_path}: not a readable offboard-fxt flight log ({exc})") from None
    for need in ("t_s", "vz_m_s", "thrust_norm", "roll_cmd_rad", "pitch_cmd_rad", "phase", "z_m"):
        if need not in cols:
            raise UserError(f"{csv_path}: column {need!r} missing: not an offboard-fxt flight log")
    return config, cols, csv_path.parent


def identify_log(path) -> Identification:
    """Run every fit on a flight log.

    Parameters
    ----------
    path : str or Path
        ``flight.csv`` or its directory.

    Returns
    -------
    Identification
        With ``problems`` naming what could not be identified and why.
    """
    config, c, d = load(path)
    out = Identification(source=str(d), autopilot=str(config.get("autopilot", "")), config=config)
    link_file = d / "link.json"
    rtt = []
    if link_file.exists():
        info = json.loads(link_file.read_text())
        rtt = info.get("rtt_s", [])
        out.speed = float(info.get("speed", 1.0) or 1.0)
    else:
        out.speed = float(config.get("runtime", {}).get("speed", 1.0) or 1.0) if isinstance(
            config.get("runtime"), dict) else 1.0
        r = c.get("rtt_ms", np.zeros(0))
        if r.size:
            # one value per tick repeats the last round trip: keep the changes only
            r = r[np.isfinite(r)]
            rtt = (r[np.concatenate(([True], np.diff(r) != 0))] * 1e-3).tolist() if r.size else []
    t = c["t_s"]
    flying = np.isin(c["phase"], ["tracking"]) & (c["z_m"] > AIRBORNE_MIN_Z_M) & np.isfinite(c["thrust_norm"])
    if "segment" in c:
        flying &= np.array([not str(s).endswith((":takeoff", ":land")) for s in c["segment"]])
    if flying.sum() < 30:
        out.problems.append(f"only {int(flying.sum())} airborne ticks under our controller (need 30)")
        return out
    tc, u = t[flying], c["thrust_norm"][flying]
    roll, pitch = c["roll_rad"], c["pitch_rad"]
    tilt_cos = np.cos(roll) * np.cos(pitch)
    windows = _windows(config, c)
    fit_ok = flying.copy()
    tgt = d / "target.csv"
    echo = _read_csv(tgt) if tgt.exists() else {}
    if echo.get("t_s", np.zeros(0)).size >= 10:
        out.echo_delay = F.fit_echo_delay(tc, u, echo["t_s"], echo["thrust"])
        stale = _stale_spans(out.echo_delay, tc, u, c, flying, echo)
        if stale.size:
            out.problems.append(f"the vehicle's setpoint echo disagreed with what was sent {stale.size} "
                                f"time(s) (a stalled or lost stream): {STALE_BEFORE_S:g} s before to "
                                f"{STALE_AFTER_S:g} s after each left out")
            # the samples go, the commands stay: the models are driven by everything sent
            fit_ok = fit_ok & ~_near(t, stale)
    else:
        stale = np.zeros(0)
    vmask = fit_ok & _in_window(t, windows.get("thrust"))
    calm = flying & (t < windows["thrust"][0]) if "thrust" in windows else flying
    noise = [F.velocity_noise(t[calm], c[k][calm]) for k in ("vx_m_s", "vy_m_s", "vz_m_s") if k in c]
    vals = [n.value for n in noise if math.isfinite(n.value)]
    if vals:
        out.velocity_noise = F.Estimate(float(np.mean(vals)), float(np.mean([n.std for n in noise])), "m/s")
    try:
        out.vertical = F.fit_vertical(t, c["vz_m_s"], tc, u, tilt_cos=tilt_cos, mask=vmask,
                                      window_s=VELOCITY_WINDOW_S)
    except F.NotEnoughExcitation as exc:
        out.problems.append(str(exc))
    att = d / "attitude.csv"
    if att.exists():
        a = _read_csv(att)
        ta, ra, pa = a.get("t_s", np.zeros(0)), a.get("roll_rad", np.zeros(0)), a.get("pitch_rad", np.zeros(0))
        amask = _inside(ta, t, flying) & ~_near(ta, stale)
    else:
        ta, ra, pa = t, roll, pitch
        amask = flying
        out.problems.append("no attitude.csv: attitude taken at the state rate from the flight log "
                            "(its sample time is that of the position message, up to one attitude "
                            "period late)")
    for axis, meas, cmd in (("roll", ra, c["roll_cmd_rad"]), ("pitch", pa, c["pitch_cmd_rad"])):
        # the axis's own step window when the log says where it is (a first-order fit of a
        # higher-order loop depends on the input's spectrum: the steps are what the reference
        # measures), else the whole airborne span (the closed loop's commands excite it too)
        try:
            setattr(out, axis, F.fit_attitude(ta, meas, t[flying], cmd[flying],
                                              mask=amask & _in_window(ta, windows.get(axis)), axis=axis))
        except F.NotEnoughExcitation as exc:
            out.problems.append(str(exc))
    _quality(out)
    out.link_delay = F.fit_link_delay(rtt, out.speed)
    if not math.isfinite(out.link_delay.value):
        out.problems.append("no TIMESYNC round trips: link delay unknown")
    if not math.isfinite(out.echo_delay.value):
        out.problems.append("no ATTITUDE_TARGET echo: setpoint transport delay not measured")
    return out


def _quality(out: Identification) -> None:
    """Drop fits that explain too little of their data, and say so; note an unresolved lag."""
    v = out.vertical
    if v is not None and not v.r2 >= MIN_R2_VERTICAL:
        out.problems.append(f"vertical fit explains r2 {v.r2:.2f} (< {MIN_R2_VERTICAL:g}) of the velocity: "
                            f"no thrust excitation the model can use (command std {v.excitation:.3f}); "
                            "not used")
        out.vertical = None
    elif v is not None and not v["lag_s"].std <= 0.5 * v["lag_s"].value:
        out.problems.append(f"thrust lag not resolved ({v['lag_s']}): shorter than the data can "
                            f"separate from the dead time; their sum is {v['lag_plus_dead_time_s']}")
    for axis in ("roll", "pitch"):
        f = getattr(out, axis)
        if f is not None and not f.r2 >= MIN_R2_ATTITUDE:
            out.problems.append(f"{axis} fit explains r2 {f.r2:.2f} (< {MIN_R2_ATTITUDE:g}) of the angle: "
                                f"no {axis} excitation the model can use; not used")
            setattr(out, axis, None)


def _stale_spans(delay: F.Estimate, tc, u, c, flying, echo) -> np.ndarray:
    """Echo times where thrust, roll or pitch echoed differ from what was sent."""
    t = c["t_s"][flying]
    bad = [F.echo_disagreement(tc, u, echo["t_s"], echo["thrust"], delay, ECHO_TOL_THRUST)]
    for axis in ("roll", "pitch"):
        if f"{axis}_rad" in echo:
            bad.append(F.echo_disagreement(t, c[f"{axis}_cmd_rad"][flying], echo["t_s"], echo[f"{axis}_rad"],
                                           delay, ECHO_TOL_ANGLE_RAD))
    return np.unique(np.concatenate(bad))


def _near(t, times) -> np.ndarray:
    """Samples from STALE_BEFORE_S before to STALE_AFTER_S after any of ``times``."""
    t = np.asarray(t, dtype=float)
    out = np.zeros(t.size, dtype=bool)
    for x in np.asarray(times, dtype=float):
        out |= (t >= x - STALE_BEFORE_S) & (t <= x + STALE_AFTER_S)
    return out


def _windows(config: dict, c) -> dict[str, tuple[float, float]]:
    """Excitation windows in vehicle time, from the identification flight's log header."""
    ident = config.get("identify") if isinstance(config.get("identify"), dict) else None
    if not ident or "windows_s" not in ident:
        return {}
    idx = np.nonzero(c["phase"] == "takeoff")[0]
    if not idx.size:
        return {}
    t0 = float(c["t_s"][idx[0]])  # the trajectory's zero: the first tick under our controller
    return {k: (t0 + v[0], t0 + v[1] + WINDOW_TAIL_S) for k, v in ident["windows_s"].items()}


def _in_window(t, window) -> np.ndarray:
    t = np.asarray(t, dtype=float)
    if window is None:
        return np.ones(t.size, dtype=bool)
    return (t >= window[0]) & (t <= window[1])


def _inside(t_other, t, mask) -> np.ndarray:
    """Samples of another stream whose time falls between two consecutive flying ticks."""
    ok = np.zeros(len(t_other), dtype=bool)
    if not len(t_other):
        return ok
    i = np.searchsorted(t, t_other, side="right") - 1
    good = (i >= 0) & (i < len(t) - 1)
    ii = np.clip(i, 0, len(t) - 2)
    ok[good] = mask[ii[good]] & mask[ii[good] + 1]
    return ok
