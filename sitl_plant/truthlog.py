"""Ground-truth log of the plant (``--log DIR``): CSV files, line-buffered so a killed plant
leaves complete rows behind.

* ``truth.csv``: plant time, true position / velocity (NED), attitude (q FRD -> NED, Euler),
  body rate (FRD), rotor thrusts, collective thrust setpoint, mode, armed, landed state, and
  beside them what the plant reports at that time (``est_*``: the airframe's estimate of
  position, velocity and attitude and the measured body rate; equal to the truth without a
  reporting model), then ``crashed`` (1 from the moment the vehicle tipped over); one row every
  ``1 / rate_hz`` of plant time.
* ``events.csv``: every STATUSTEXT the plant sent (plant time, severity, text) and the crash
  itself (severity -1, the plant's description: tilt, tip angle, thrust).
* ``setpoints.csv``: every SET_ATTITUDE_TARGET / SET_POSITION_TARGET_LOCAL_NED received, with
  its plant receive time, sender, type_mask, content and whether it counted as proof of life.
"""

from __future__ import annotations

import math
from pathlib import Path

from offboard_fxt.errors import UserError
from sitl_plant.rotations import quat_to_euler_zyx

TRUTH_COLUMNS = (
    "t_s,x_ned_m,y_ned_m,z_ned_m,vx_ned_m_s,vy_ned_m_s,vz_ned_m_s,qw,qx,qy,qz,"
    "roll_rad,pitch_rad,yaw_rad,p_frd_rad_s,q_frd_rad_s,r_frd_rad_s,"
    "thrust_sp_norm,rotor_thrust_sum_n,on_ground,armed,mode,landed_state,"
    "est_x_ned_m,est_y_ned_m,est_z_ned_m,est_vx_ned_m_s,est_vy_ned_m_s,est_vz_ned_m_s,"
    "est_roll_rad,est_pitch_rad,est_yaw_rad,est_p_frd_rad_s,est_q_frd_rad_s,est_r_frd_rad_s,crashed"
)
EVENT_COLUMNS = "t_s,severity,text"
CRASH_SEVERITY = -1
"""``events.csv`` severity of the plant's own crash record (not a MAVLink severity)."""
SETPOINT_COLUMNS = (
    "t_s,msg,src_sys,src_comp,type_mask,qw,qx,qy,qz,roll_rate_rad_s,pitch_rate_rad_s,"
    "yaw_rate_rad_s,thrust,x_ned_m,y_ned_m,z_ned_m,vx_ned_m_s,vy_ned_m_s,vz_ned_m_s,yaw_rad,counted"
)


class TruthLog:
    """Writes ``truth.csv``, ``setpoints.csv`` and ``events.csv`` into ``directory``.

    Parameters
    ----------
    directory : str or Path
        Created if missing.
    rate_hz : float
        Truth rows per second of plant time.
    """

    def __init__(self, directory, rate_hz: float = 100.0) -> None:
        d = Path(directory)
        try:
            d.mkdir(parents=True, exist_ok=True)
            self._truth = open(d / "truth.csv", "w", buffering=1)  # noqa: SIM115
            self._sp = open(d / "setpoints.csv", "w", buffering=1)  # noqa: SIM115
            self._events = open(d / "events.csv", "w", buffering=1)  # noqa: SIM115
        except OSError as exc:
            raise UserError(f"--log {directory}: cannot write: {exc.strerror}") from None
        self._truth.write(TRUTH_COLUMNS + "\n")
        self._sp.write(SETPOINT_COLUMNS + "\n")
        self._events.write(EVENT_COLUMNS + "\n")
        self._crash_logged = False
        self.period_s = 1.0 / rate_hz
        self._next_t = 0.0

    def state(self, server) -> None:
        """Write a truth row if one is due (called after every physics step)."""
        if server.vehicle.t_s + 1e-9 < self._next_t:
            return
        s = server.vehicle.state
        self._next_t += self.period_s
        if s.t_s > self._next_t:
            self._next_t = s.t_s + self.period_s
        c = server.cmdr
        r, p, y = quat_to_euler_zyx(s.q_wxyz)
        vals = [
            f"{s.t_s:.4f}", *(f"{v:.5f}" for v in s.pos_ned_m), *(f"{v:.5f}" for v in s.vel_ned_m_s),
            *(f"{v:.6f}" for v in s.q_wxyz), f"{r:.6f}", f"{p:.6f}", f"{y:.6f}",
            *(f"{v:.5f}" for v in s.omega_frd_rad_s), f"{server.vehicle.thrust_setpoint:.4f}",
            f"{float(sum(s.rotor_thrust_n)):.4f}", str(int(s.on_ground)), str(int(c.armed)),
            c.mode_name(), str(c.landed_state),
        ]
        e = server.vehicle.reported
        er, ep, ey = quat_to_euler_zyx(e.q_wxyz)
        vals += [*(f"{v:.5f}" for v in e.pos_ned_m), *(f"{v:.5f}" for v in e.vel_ned_m_s),
                 f"{er:.6f}", f"{ep:.6f}", f"{ey:.6f}", *(f"{v:.5f}" for v in e.omega_frd_rad_s),
                 str(int(server.vehicle.crashed))]
        self._truth.write(",".join(vals) + "\n")
        v = server.vehicle
        if v.crashed and not self._crash_logged:
            self._crash_logged = True
            self.event(v.crash_t_s, CRASH_SEVERITY, f"crashed: {v.crash_reason}")

    def event(self, t_s: float, severity: int, text: str) -> None:
        """Write one event (a STATUSTEXT sent, or the crash)."""
        clean = text.replace('"', "'")
        self._events.write(f'{t_s:.4f},{severity},"{clean}"\n')

    def setpoint(self, t_s: float, m, counted: bool) -> None:
        """Write one received setpoint."""
        typ = m.get_type()
        nan = math.nan
        if typ == "SET_ATTITUDE_TARGET":
            q = list(m.q)
            row = [typ, m.get_srcSystem(), m.get_srcComponent(), m.type_mask, *q,
                   m.body_roll_rate, m.body_pitch_rate, m.body_yaw_rate, m.thrust,
                   nan, nan, nan, nan, nan, nan, nan]
        else:
            row = [typ, m.get_srcSystem(), m.get_srcComponent(), m.type_mask, nan, nan, nan, nan,
                   nan, nan, m.yaw_rate, nan, m.x, m.y, m.z, m.vx, m.vy, m.vz, m.yaw]
        self._sp.write(f"{t_s:.4f}," + ",".join(str(v) for v in row) + f",{int(counted)}\n")

    def close(self) -> None:
        """Close the files."""
        self._truth.close()
        self._sp.close()
        self._events.close()
