"""The truth an identification is judged against: the plant's own responses, measured in-process.

``SimVehicle`` (no link, true state at 1 kHz) flies the identification's excitation open loop
around hover; the same models as the flight's (first order + dead time) are fitted to it. No closed
form exists for the attitude loop (P attitude -> PID rate -> mixer -> motor lag), and the motor lag
is asymmetric on some airframes, so this is the reference; the airframe file's hover thrust and
motor time constants are returned too.
"""

from __future__ import annotations

import math
from dataclasses import replace
from pathlib import Path

import numpy as np

from offboard_fxt import frames
from offboard_fxt.identify import fit as F
from offboard_fxt.identify.excite import ExcitationConfig, make_schedule


def plant_truth(airframe: str, autopilot: str = "px4", excitation: ExcitationConfig | None = None) -> dict:
    """The plant's thrust and attitude responses, measured in-process and fitted.

    Returns
    -------
    dict
        ``hover_thrust`` (airframe file), ``lag_s``, ``thrust_dead_time_s``, ``gain_m_s2`` (vertical
        fit on the true state), ``roll_tau_s``, ``roll_dead_time_s``, ``pitch_tau_s``,
        ``pitch_dead_time_s``, the file's motor time constants and ``report_delay_s`` (the
        airframe's estimate delay: what the autopilot reports lags the truth by it), and
        ``report_hold_s`` (half the estimate's refresh period: its mean extra delay).
    """
    from sitl_plant.airframe import load_airframe
    from sitl_plant.params import ARDUPILOT_DEFAULTS, PX4_DEFAULTS, ParamStore
    from sitl_plant.vehicle import SimVehicle

    af = load_airframe(airframe)
    params = ParamStore(PX4_DEFAULTS + (ARDUPILOT_DEFAULTS if autopilot == "ardupilot" else ()),
                        bytewise=autopilot == "px4")
    params.set("MPC_THR_HOVER", af.hover_thrust)
    v = SimVehicle(af, "none", 1, params=params)
    st = v.physics.initial_state(pos_ned_m=(0.0, 0.0, -50.0))
    hover_state = replace(st, rotor_thrust_n=np.full(af.n_rotors, af.mass_kg * af.g_m_s2 / af.n_rotors),
                          on_ground=False)
    v.state = hover_state
    v.arm()
    am = af.arming
    if am.delay_s or am.spool_up_s:
        # wait out the arming delay and spool-up (no thrust, no attitude control: the body would
        # fall and tumble), then start again from the level hover at the present time
        v.step(am.delay_s + am.spool_up_s + 0.05)
        v.state = replace(hover_state, t_s=v.t_s)
    h = af.hover_thrust
    ex = excitation or ExcitationConfig()
    sched = make_schedule(ex)
    t0 = 2.0
    dt = 0.001
    n = int((t0 + sched.duration_s + 0.5) / dt)
    rows = np.zeros((n, 7))
    for i in range(n):
        t = i * dt
        e = sched.at(t - t0)
        q = frames.euler_zyx_to_quat(e.roll_rad, -e.pitch_rad, 0.0)  # FRD pitch = -FLU pitch (same axis x, flipped y)
        v.set_attitude_target(q, h + e.thrust)
        s = v.step(dt)
        r, p, _ = frames.quat_to_euler_zyx(frames.q_ned_frd_to_enu_flu(s.q_wxyz))
        rows[i] = (s.t_s, -s.vel_ned_m_s[2], r, p, h + e.thrust, e.roll_rad, e.pitch_rad)
    t, vz, roll, pitch, u, rc, pc = rows.T
    tc = t - dt  # the setpoint set before the step holds over it
    mask = t > t0 - 1.0
    out = {"hover_thrust": h,
           "motor_tau_up_s": getattr(af, "motor_tau_up_s", math.nan),
           "motor_tau_down_s": getattr(af, "motor_tau_down_s", math.nan),
           "report_delay_s": float(getattr(getattr(af, "estimate", None), "delay_s", 0.0) or 0.0),
           # the estimate is refreshed on a grid and held: on average half a period later still
           "report_hold_s": (0.5 / af.estimate.rate_hz if af.estimate is not None and not af.estimate.is_truth
                             else 0.0)}
    vert = F.fit_vertical(t[::5], vz[::5], tc, u, mask=mask[::5], window_s=2.0)
    out.update(lag_s=vert["lag_s"].value, thrust_dead_time_s=vert["dead_time_s"].value,
               gain_m_s2=vert["gain_m_s2"].value, hover_fit=vert["hover_thrust"].value)
    for axis, y, c in (("roll", roll, rc), ("pitch", pitch, pc)):
        f = F.fit_attitude(t[::5], y[::5], tc, c, mask=mask[::5], axis=axis)
        out[f"{axis}_tau_s"] = f["tau_s"].value
        out[f"{axis}_dead_time_s"] = f["dead_time_s"].value
    return out


def motor_lag_truth(airframe: str, plant_dir: Path) -> float:
    """First-order time constant of the true rotor thrust behind the thrust setpoint the plant
    received, in this flight (the plant's truth and setpoint logs) [s]: the motors' lag as this
    flight exercised them (x500's motors are faster up than down, so its single time constant
    depends on the excitation)."""
    from sitl_plant.airframe import load_airframe

    af = load_airframe(airframe)
    tr = np.genfromtxt(plant_dir / "truth.csv", delimiter=",", names=True, dtype=None, encoding=None)
    sp = np.genfromtxt(plant_dir / "setpoints.csv", delimiter=",", names=True, dtype=None, encoding=None)
    y = np.asarray(tr["rotor_thrust_sum_n"], dtype=float) / (af.mass_kg * af.g_m_s2) * af.hover_thrust
    t = np.asarray(tr["t_s"], dtype=float)
    m = (np.asarray(tr["on_ground"]) == 0) & (t > float(sp["t_s"][0]) + 5.0)
    f = F.fit_attitude(t, y, np.asarray(sp["t_s"], dtype=float), np.asarray(sp["thrust"], dtype=float),
                       mask=m, axis="thrust")
    return f["tau_s"].value


def transport_truth(flight_csv: Path, setpoints_csv: Path) -> float:
    """Median plant time from a state's time stamp to the plant's receipt of the setpoint computed
    from it [s] (the plant's own setpoint log): the loop's transport delay as it really was,
    processing at the plant's speed-up included."""
    from offboard_fxt.runtime.flightlog import read_log

    _, c = read_log(flight_csv)
    sp = np.genfromtxt(setpoints_csv, delimiter=",", names=True, dtype=None, encoding=None)
    ts, us = np.asarray(sp["t_s"], dtype=float), np.asarray(sp["thrust"], dtype=float)
    m = (c["phase"] == "tracking") & np.isfinite(c["thrust_norm"])
    d = []
    for t0, u0 in zip(c["t_s"][m], c["thrust_norm"][m], strict=True):
        j = int(np.searchsorted(ts, t0))
        k = np.nonzero(np.abs(us[j:j + 40] - u0) < 1e-6)[0]
        if k.size:
            d.append(ts[j + k[0]] - t0)
    return float(np.median(d)) if d else math.nan
