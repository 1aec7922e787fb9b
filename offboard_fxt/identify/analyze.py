"""From a flight log (and the identification flight's extra files, when present) to the fits.

Reads ``flight.csv`` (the runtime's per-tick log) and, next to it, ``attitude.csv``,
``target.csv``, ``imu.csv``, ``link.json`` and ``excitation.csv`` (written by the identification
flight); a plain flight log works too, with the attitude at the state rate and no setpoint echo.

The commands' timing: where the setpoint echo streams fast enough
(:data:`FAST_ECHO_MAX_PERIOD_S`), each command is placed at its onset on the vehicle
(:func:`~offboard_fxt.identify.fit.applied_times`), so the loop's transport delay and its jitter
(0-45 ms between the 5th and 95th percentile in the bundled plant's flights at x2, tails past
150 ms on a loaded machine) do not enter the fitted lags and dead times (which then hold the
vehicle's own delays: the estimate's, the attitude loop's); else at the time stamp of the state
that produced it, with the spans where the echo shows a stale setpoint left out. Where HIGHRES_IMU was recorded, the lag comes from the accelerometer
(:func:`~offboard_fxt.identify.fit.fit_thrust_accel`) and the velocity fit holds it.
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
on the bundled airframes: 0.95-1.00 vertical, 0.89-0.999 attitude; a steady helix log: 0.19)."""
STALE_BEFORE_S = 0.3
STALE_AFTER_S = 1.0
"""Data left out before and after an echo that shows the vehicle flying a stale setpoint [s]:
the 10 Hz echo period and the dead time before; after, also the time the fitted models take to
forget the wrong input they were driven with (several time constants)."""
FAST_ECHO_MAX_PERIOD_S = 0.02
"""Longest median echo period at which the echo times each command's onset [s] (the default
10 Hz echo does not)."""
ONSET_MIN_SHARE = 0.9
"""Least share of a window's commands the echo must show for their onsets to time its fits (the
plant's PX4 flights: 99.7-100 %; the ArduPilot-like one 98 % in the thrust window, 10-12 % in the
tilt windows: the thrust it echoes carries the angle boost while tilted)."""
STALE_CHECK_PERIOD_S = 0.1
"""Period of the echo samples the stale-setpoint check reads [s] (PX4's default echo rate)."""
IMU_LAG_MAX_REL_STD = 0.3
"""Largest relative one-sigma uncertainty of the accelerometer's lag for it to be used alone."""
ONSET_MIN_DEAD_TIME_S = -0.005
"""Lower bound of the thrust dead time behind commands timed by their echoed onset [s]: the
onset is known to half an echo period (2 ms at 250 Hz), so the fitted dead time may come out a
little below zero where the true one is zero."""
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
    thrust_accel : ResponseFit or None
        The thrust lag fitted on the accelerometer (when HIGHRES_IMU was recorded).
    thrust_timing, attitude_timing : str
        How the commands were timed in the thrust and the attitude fits: ``onset`` (on the
        vehicle, from the fast echo) or ``state`` (the time stamp of the state that produced
        each).
    roll, pitch : ResponseFit or None
        Attitude response per axis.
    link_delay : Estimate
        One-way link delay from TIMESYNC [s].
    echo_delay : Estimate
        Setpoint transport delay from the ATTITUDE_TARGET echo [s] (state time -> applied).
    velocity_noise : Estimate
        High-frequency noise of the velocity estimate in the calm hover before the excitation
        (the largest of the three axes: it drives the busiest attitude axis) [m/s].
    position_noise : Estimate
        The same of the position estimate [m].
    problems : list of str
        Why a quantity could not be identified (one line each).
    source : str
        The log read.
    speed : float
        Plant speed factor during the flight.
    autopilot : str
    """

    vertical: F.ResponseFit | None = None
    thrust_accel: F.ResponseFit | None = None
    roll: F.ResponseFit | None = None
    pitch: F.ResponseFit | None = None
    link_delay: F.Estimate = field(default_factory=lambda: F.Estimate(math.nan, math.nan, "s"))
    echo_delay: F.Estimate = field(default_factory=lambda: F.Estimate(math.nan, math.nan, "s"))
    velocity_noise: F.Estimate = field(default_factory=lambda: F.Estimate(math.nan, math.nan, "m/s"))
    position_noise: F.Estimate = field(default_factory=lambda: F.Estimate(math.nan, math.nan, "m"))
    problems: list[str] = field(default_factory=list)
    source: str = ""
    speed: float = 1.0
    autopilot: str = ""
    config: dict = field(default_factory=dict)
    thrust_timing: str = "state"
    attitude_timing: str = "state"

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
        round trip where the commands were timed by their state (TIMESYNC; the loop's delay
        compensation handles that part; timed by their onset, the dead time holds none of it) [s]."""
        rtt = 2 * self.link_delay.value if (math.isfinite(self.link_delay.value)
                                            and self.attitude_timing == "state") else 0.0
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
    if cols["t_s"].size == 0:
        raise UserError(f"{csv_path}: the flight log has a header and no rows (nothing was flown)")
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
    tgt = d / "target.csv"
    echo = _read_csv(tgt) if tgt.exists() else {}
    # when each command holds from, in the thrust and the attitude fits
    tc_thrust = tc_att = tc
    if echo.get("t_s", np.zeros(0)).size >= 10 and np.median(np.diff(echo["t_s"])) <= FAST_ECHO_MAX_PERIOD_S:
        tc_on, seen = F.applied_times(tc, u, echo["t_s"], echo["thrust"])
        share = {k: float(np.mean(seen[_in_window(tc, windows.get(k))])) if _in_window(tc, windows.get(k)).any()
                 else 0.0 for k in ("thrust", "roll", "pitch")}
        if share["thrust"] >= ONSET_MIN_SHARE:
            tc_thrust, out.thrust_timing = tc_on, "onset"
        if min(share["roll"], share["pitch"]) >= ONSET_MIN_SHARE:
            tc_att, out.attitude_timing = tc_on, "onset"
        low = [f"{k} {100 * v:.0f} %" for k, v in share.items() if v < ONSET_MIN_SHARE]
        if low:
            out.problems.append("the setpoint echo showed fewer of the commands as sent than "
                                f"{100 * ONSET_MIN_SHARE:.0f} % in: {', '.join(low)} (those fits time the "
                                "commands by their state)")
    if echo.get("t_s", np.zeros(0)).size >= 10:
        out.echo_delay = F.fit_echo_delay(tc, u, echo["t_s"], echo["thrust"])
        # the stale-setpoint check at the default 10 Hz echo: at a faster one, the transport's
        # jitter alone would leave most of the data out
        slow = _every(echo, STALE_CHECK_PERIOD_S)
        stale = _stale_spans(out.echo_delay, tc, u, c, flying, slow)
        if stale.size and "state" in (out.thrust_timing, out.attitude_timing):
            out.problems.append(f"the vehicle's setpoint echo disagreed with what was sent {stale.size} "
                                f"time(s) (a stalled or lost stream): {STALE_BEFORE_S:g} s before to "
                                f"{STALE_AFTER_S:g} s after each left out of the fits that time the "
                                "commands by their state")
    else:
        stale = np.zeros(0)
    # the samples go, the commands stay: the models are driven by everything sent
    fit_ok = flying & ~_near(t, stale) if out.thrust_timing == "state" else flying
    vmask = fit_ok & _in_window(t, windows.get("thrust"))
    calm = flying & (t < windows["thrust"][0]) if "thrust" in windows else flying
    for attr, keys, unit in (("velocity_noise", ("vx_m_s", "vy_m_s", "vz_m_s"), "m/s"),
                             ("position_noise", ("x_m", "y_m", "z_m"), "m")):
        noise = [F.velocity_noise(t[calm], c[k][calm]) for k in keys if k in c]
        noise = [n for n in noise if math.isfinite(n.value)]
        if noise:
            top = max(noise, key=lambda n: n.value)
            setattr(out, attr, F.Estimate(top.value, top.std, unit))
    u_v, tc_v = u, tc_thrust
    dmin = ONSET_MIN_DEAD_TIME_S if out.thrust_timing == "onset" else 0.0
    try:
        out.vertical = F.fit_vertical(t, c["vz_m_s"], tc_v, u_v, tilt_cos=tilt_cos, mask=vmask,
                                      window_s=VELOCITY_WINDOW_S, min_dead_time_s=dmin)
    except F.NotEnoughExcitation as exc:
        out.problems.append(str(exc))
    imu = d / "imu.csv"
    if imu.exists() and out.thrust_timing == "onset" and out.vertical is not None:
        a = _read_csv(imu)
        ti = a.get("t_s", np.zeros(0))
        if ti.size >= 100:
            try:
                out.thrust_accel = F.fit_thrust_accel(ti, -a["zacc_frd_m_s2"], tc_v, u_v,
                                                      v_up_m_s=np.interp(ti, t, c["vz_m_s"]),
                                                      mask=_inside(ti, t, vmask), window_s=VELOCITY_WINDOW_S,
                                                      min_dead_time_s=dmin)
            except F.NotEnoughExcitation as exc:
                out.problems.append(str(exc))
        if out.thrust_accel is not None:
            _combine_lags(out, t, c["vz_m_s"], tc_v, u_v, tilt_cos, vmask, dmin)
    att = d / "attitude.csv"
    if att.exists():
        a = _read_csv(att)
        ta, ra, pa = a.get("t_s", np.zeros(0)), a.get("roll_rad", np.zeros(0)), a.get("pitch_rad", np.zeros(0))
        amask = _inside(ta, t, flying) & (~_near(ta, stale) if out.attitude_timing == "state" else True)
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
            setattr(out, axis, F.fit_attitude(
                ta, meas, tc_att, cmd[flying], mask=amask & _in_window(ta, windows.get(axis)), axis=axis,
                min_dead_time_s=ONSET_MIN_DEAD_TIME_S if out.attitude_timing == "onset" else 0.0))
        except F.NotEnoughExcitation as exc:
            out.problems.append(str(exc))
    _quality(out)
    out.link_delay = F.fit_link_delay(rtt, out.speed)
    if not math.isfinite(out.link_delay.value):
        out.problems.append("no TIMESYNC round trips: link delay unknown")
    if not math.isfinite(out.echo_delay.value):
        out.problems.append("no ATTITUDE_TARGET echo: setpoint transport delay not measured")
    return out


def _combine_lags(out: Identification, t, vz, tc, u, tilt_cos, vmask, min_dead_time_s: float) -> None:
    """The thrust lag from the accelerometer when it resolves it, and the velocity fit again with
    that lag held (its dead time is then the estimate's reporting delay).

    The accelerometer's lag is preferred to the velocity's: its noise does not feed back through
    the controller flying the vehicle (the velocity's does, which biased the velocity's lag low by
    about 2 sigma in the bundled plant's flights: 44.6 and 45.5 ms for 50 ms motors), it is not
    delayed by the estimator, and it streams at 250 Hz against 30. Where it does not resolve the
    lag, the two are weighted by their inverse variances.
    """
    lv, la = out.vertical["lag_s"], out.thrust_accel["lag_s"]
    if la.std <= IMU_LAG_MAX_REL_STD * la.value:
        lag = F.Estimate(la.value, la.std, "s")
    elif lv.std > 0 and la.std > 0 and math.isfinite(lv.std) and math.isfinite(la.std):
        wv, wa = lv.std ** -2, la.std ** -2
        lag = F.Estimate((wv * lv.value + wa * la.value) / (wv + wa), (wv + wa) ** -0.5, "s")
    else:
        return
    if abs(lv.value - la.value) > 3 * math.hypot(lv.std, la.std):
        out.problems.append(f"thrust lag from the velocity ({lv}) and the accelerometer ({la}) disagree by more "
                            "than 3 sigma: the response is not the first-order lag the models assume")
    try:
        vert = F.fit_vertical(t, vz, tc, u, tilt_cos=tilt_cos, mask=vmask, window_s=VELOCITY_WINDOW_S,
                              lag_s=lag.value, min_dead_time_s=min_dead_time_s)
    except F.NotEnoughExcitation:
        return
    p = vert.params
    p["lag_s"] = lag
    p["lag_from_velocity_s"], p["lag_from_accelerometer_s"] = lv, la
    p["lag_plus_dead_time_s"] = F.Estimate(lag.value + p["dead_time_s"].value,
                                           math.hypot(lag.std, p["dead_time_s"].std), "s")
    out.vertical = vert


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


def _every(cols: dict, period_s: float) -> dict:
    """The rows of a stream at most one per ``period_s`` (the first in each period)."""
    t = cols["t_s"]
    keep = np.concatenate(([True], np.diff(np.floor(t / period_s)) > 0)) if t.size else np.zeros(0, bool)
    return {k: v[keep] for k, v in cols.items()}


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
