"""The identification flight over MAVLink: the generated mission, flown by the runtime's
:class:`~offboard_fxt.runtime.flight.Flight` with the excitation added to the controller's
command, plus the telemetry the fits want beyond the per-tick log.

Files written next to ``flight.csv`` / ``summary.json``:

* ``attitude.csv``: every ATTITUDE message (vehicle time, roll/pitch/yaw in the internal ENU/FLU
  convention), at the autopilot's attitude rate (100 Hz on PX4) rather than the state rate;
* ``target.csv``: every ATTITUDE_TARGET echo (vehicle time, thrust, roll, pitch), asked for at
  :data:`FAST_STREAMS_HZ` so that each command's onset on the vehicle is seen to a few ms;
* ``imu.csv``: every HIGHRES_IMU (vehicle time, body FRD specific force), asked for at the same
  rate where the autopilot streams it (PX4; ArduPilot has no HIGHRES_IMU);
* ``link.json``: TIMESYNC round trips (wall seconds) and the plant speed factor;
* ``excitation.csv``: the excitation added on each tick;
* ``identify_mission.yaml``: the mission flown.
"""

from __future__ import annotations

import csv
import dataclasses
import io
import json
import logging
import math
import time
from pathlib import Path

import numpy as np

from offboard_fxt import frames
from offboard_fxt.identify.excite import ExcitationConfig, ExcitedController, make_schedule
from offboard_fxt.identify.mission import SETTLE_S, identification_mission
from offboard_fxt.runtime.rundir import write_atomic

_log = logging.getLogger(__name__)

FAST_STREAMS_HZ = {"ATTITUDE_TARGET": 250.0, "HIGHRES_IMU": 250.0}
"""Streams the identification asks for with SET_MESSAGE_INTERVAL [Hz]: the setpoint's echo
(each command's onset on the vehicle; PX4 streams it at 10 Hz by default, so the commands' real
timing is otherwise known only on average) and the accelerometer (the thrust response without
the estimator's delay). 250 Hz is PX4 SIH's IMU rate. An autopilot that refuses is flown with
its defaults, and the fits fall back."""


class Recorder:
    """Collects the messages the fits use, as they reach the link's telemetry decoder."""

    def __init__(self) -> None:
        self.attitude: list[tuple] = []
        self.target: list[tuple] = []
        self.imu: list[tuple] = []

    def on_message(self, m) -> None:
        kind = m.get_type()
        if kind == "ATTITUDE":
            q_ned = frames.euler_zyx_to_quat(m.roll, m.pitch, m.yaw)
            r, p, y = frames.quat_to_euler_zyx(frames.q_ned_frd_to_enu_flu(q_ned))
            self.attitude.append((m.time_boot_ms * 1e-3, r, p, y))
        elif kind == "ATTITUDE_TARGET":
            q = np.array(m.q, dtype=float)
            if np.all(np.isfinite(q)) and np.linalg.norm(q) > 0.5:
                r, p, _ = frames.quat_to_euler_zyx(frames.q_ned_frd_to_enu_flu(q / np.linalg.norm(q)))
            else:
                r = p = math.nan
            self.target.append((m.time_boot_ms * 1e-3, float(m.thrust), r, p))
        elif kind == "HIGHRES_IMU":
            self.imu.append((m.time_usec * 1e-6, m.xacc, m.yacc, m.zacc))

    def write(self, directory: Path) -> None:
        """Write ``attitude.csv``, ``target.csv`` and (when any came) ``imu.csv``, each whole."""
        files = [("attitude.csv", ("t_s", "roll_rad", "pitch_rad", "yaw_rad"), self.attitude),
                 ("target.csv", ("t_s", "thrust", "roll_rad", "pitch_rad"), self.target)]
        if self.imu:
            files.append(("imu.csv", ("t_s", "xacc_frd_m_s2", "yacc_frd_m_s2", "zacc_frd_m_s2"), self.imu))
        for name, cols, rows in files:
            _write_csv(directory / name, cols, [[f"{v:.10g}" for v in r] for r in rows])


def _write_csv(path: Path, header, rows) -> None:
    buf = io.StringIO(newline="")
    w = csv.writer(buf)
    w.writerow(header)
    w.writerows(rows)
    write_atomic(path, buf.getvalue())


class RecordingLink:
    """A link (pymavlink or MAVSDK) whose decoded messages are also handed to a :class:`Recorder`.

    Everything else is the wrapped link's own.
    """

    def __init__(self, link, recorder: Recorder) -> None:
        self._link = link
        self._recorder = recorder

    def connect(self, timeout_s: float = 15.0) -> None:
        self._link.connect(timeout_s)
        tel = self._link.telemetry
        handle = tel.handle
        rec = self._recorder

        def tapped(msg, wall_s):
            handle(msg, wall_s)
            rec.on_message(msg)

        tel.handle = tapped

    def prepare(self, timeout_s: float = 5.0) -> None:
        """The wrapped link's preparation, then the fast streams (:data:`FAST_STREAMS_HZ`)."""
        self._link.prepare(timeout_s)
        request_streams(self._link, FAST_STREAMS_HZ)

    def __getattr__(self, name):
        return getattr(self._link, name)


def request_streams(link, rates_hz: dict[str, float], timeout_s: float = 1.0) -> dict[str, bool]:
    """Ask for message rates with SET_MESSAGE_INTERVAL, one at a time; the answer per stream.

    A link without COMMAND_LONG access (MAVSDK) or an autopilot that refuses leaves the defaults
    (logged, not an error: the fits fall back to what streams).
    """
    from pymavlink.dialects.v20 import common as mavlink

    out: dict[str, bool] = {}
    if not hasattr(link, "command") or not hasattr(link, "poll"):
        return out
    for name, hz in rates_hz.items():
        h = link.command(f"SET_MESSAGE_INTERVAL {name}", mavlink.MAV_CMD_SET_MESSAGE_INTERVAL,
                         (getattr(mavlink, f"MAVLINK_MSG_ID_{name}"), 1e6 / hz))
        deadline = time.monotonic() + timeout_s
        while not h.done and time.monotonic() < deadline:
            link.poll(0.01)
        out[name] = bool(h.accepted)
        if not h.accepted:
            _log.info("%s at %g Hz not accepted (%s): flying with the default rate", name, hz, h.describe())
    return out


class ExcitationLog:
    """The excitation of every tick (vehicle time), kept in memory and written at the end."""

    def __init__(self) -> None:
        self.rows: list[tuple] = []

    def wrap(self, ctrl: ExcitedController) -> ExcitedController:
        update = ctrl.update

        def logged(t_s, state, ref):
            cmd = update(t_s, state, ref)
            ex = ctrl.last
            self.rows.append((t_s, ex.thrust, ex.roll_rad, ex.pitch_rad, ex.window))
            return cmd

        ctrl.update = logged
        return ctrl

    def write(self, path: Path) -> None:
        _write_csv(path, ("t_s", "d_thrust", "d_roll_rad", "d_pitch_rad", "window"),
                   [[f"{r[0]:.10g}", f"{r[1]:.6g}", f"{r[2]:.6g}", f"{r[3]:.6g}", r[4]] for r in self.rows])


def _hold_start_s(traj) -> float:
    """Trajectory time at which the take-off ends (first non-take-off segment)."""
    t = 0.0
    while t < traj.duration_s:
        if traj.segment_at(t)[1] != "takeoff":
            return t
        t += 0.005
    return traj.duration_s


def build_mission(vehicle: dict, *, height_m: float, excitation: ExcitationConfig,
                  base_dir: str, source: str):
    """The identification mission's YAML text and the Mission it loads as, checked against its
    limits; nothing is written.

    Parameters
    ----------
    source : str
        Name of the mission in messages.

    Returns
    -------
    (str, Mission)

    Raises
    ------
    ConfigError
        Naming ``source`` for a vehicle value the mission cannot fly with (the vehicle or
        airframe file's own name for a problem in that file).
    """
    from offboard_fxt.mission.check import raise_on_violation, summarize
    from offboard_fxt.mission.loader import parse_mission_text

    text = identification_mission(vehicle, height_m=height_m, excitation=excitation)
    mission = parse_mission_text(text, source, base_dir=base_dir)
    raise_on_violation(summarize(mission))
    return text, mission


def build_plan(vehicle: dict, out_dir: Path, *, height_m: float, excitation: ExcitationConfig,
               base_dir: str, runtime=None, excitation_log: ExcitationLog | None = None):
    """The FlightPlan of the identification flight (mission written to ``out_dir``, which is
    created only once the mission is valid).

    Returns
    -------
    (FlightPlan, Mission)
    """
    from offboard_fxt.runtime.plan import plan_from_mission

    path = out_dir / "identify_mission.yaml"
    text, mission = build_mission(vehicle, height_m=height_m, excitation=excitation,
                                  base_dir=base_dir, source=str(path))
    out_dir.mkdir(parents=True, exist_ok=True)
    write_atomic(path, text)
    plan = plan_from_mission(mission, runtime)
    schedule = make_schedule(excitation)
    start = _hold_start_s(mission.trajectory(0.0)) + SETTLE_S
    th = plan.thrust
    newton_per_unit = th.mass_kg * th.g_m_s2 / th.hover_thrust
    inner_make = plan.make_controller

    def make_controller():
        ctrl = ExcitedController(inner_make(), schedule, start, newton_per_unit)
        return excitation_log.wrap(ctrl) if excitation_log is not None else ctrl

    config = dict(plan.config)
    config["identify"] = {"excitation": dataclasses.asdict(excitation), "excitation_start_s": start,
                          "windows_s": {k: [v[0] + start, v[1] + start] for k, v in schedule.windows_s.items()}}
    return dataclasses.replace(plan, name="identify", make_controller=make_controller, config=config), mission


def fly_identification(link, vehicle: dict, out_dir: Path, *, height_m: float = 1.5,
                       excitation: ExcitationConfig | None = None, base_dir: str = ".",
                       runtime=None, status=None) -> tuple[dict | None, Exception | None]:
    """Fly the identification mission on a link; write the log and the extra files.

    Returns
    -------
    summary : dict or None
        The flight's summary (from memory), None if the flight never started.
    error : FlightError or None
        How the flight ended, if not as planned (a :class:`FlightInterrupted` after a signal;
        also when the extra files could not be written).
    """
    from offboard_fxt.errors import FlightError
    from offboard_fxt.runtime.flight import Flight

    excitation = excitation or ExcitationConfig()
    exlog = ExcitationLog()
    plan, _ = build_plan(vehicle, out_dir, height_m=height_m, excitation=excitation, base_dir=base_dir,
                         runtime=runtime, excitation_log=exlog)
    rec = Recorder()
    rlink = RecordingLink(link, rec)
    flight = Flight(rlink, plan, out_dir, status=status)
    err: Exception | None = None
    t0 = time.monotonic()
    try:
        flight.run()
    except FlightError as exc:
        err = exc
    finally:
        tel = getattr(link, "telemetry", None)
        stats = getattr(link, "stats", None)
        try:
            rec.write(out_dir)
            exlog.write(out_dir / "excitation.csv")
            write_atomic(out_dir / "link.json", json.dumps({
                "rtt_s": list(getattr(stats, "rtt_s", []) or []),
                "speed": tel.clock.speed if tel is not None else 1.0,
                "wall_s": time.monotonic() - t0,
            }) + "\n")
        except OSError as exc:
            # the flight's own error says more; without one, the fit cannot run on what is missing
            _log.warning("identification files in %s not written: %s", out_dir, exc.strerror or exc)
            if err is None:
                err = FlightError(f"identification files in {out_dir} not written "
                                  f"({exc.strerror or exc})")
    return flight.last_summary, err
