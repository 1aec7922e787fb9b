"""MAVLink server of the plant: owns the link, is handed a :class:`Commander` (vehicle + modes).

Usage (for an offboard process under test)::

    sitl-plant --speed 1                      # PX4 SITL style: binds UDP 14580, sends to 14540
    sitl-plant --port 14581 --remote-port 14541   # a second instance, like px4_instance 1
    sitl-plant --mavlink udpin:127.0.0.1:14580    # bind only, reply to whoever sends
    sitl-plant --mavlink tcpin:127.0.0.1:5760 --autopilot ardupilot

The client listens on ``udpin:0.0.0.0:14540`` (pymavlink) or ``udpin://0.0.0.0:14540``
(MAVSDK); the plant is sysid 1, compid 1, speaks MAVLink 2 and streams PX4's onboard-mode
rates (HEARTBEAT 1 Hz, ATTITUDE 100, ATTITUDE_QUATERNION 50, LOCAL_POSITION_NED 30, ODOMETRY 30,
GLOBAL_POSITION_INT 50, SYS_STATUS 5, EXTENDED_SYS_STATE 5, ALTITUDE 10, ESTIMATOR_STATUS 1,
BATTERY_STATUS 0.5, HOME_POSITION 0.5 once home is set, TIMESYNC 10) in plant time.
Readiness as PX4 v1.16: HOME_POSITION, ESTIMATOR_STATUS position flags and the SYS_STATUS
PREARM_CHECK bit appear ``--ready-after`` plant seconds after boot (4.5 s); arming is refused before.
Offboard: stream SET_ATTITUDE_TARGET (type_mask 7, q body FRD -> NED, thrust 0..1, hover =
MPC_THR_HOVER = airframe hover thrust, 0.60 for x500), then DO_SET_MODE(1, 6, 0) (answered by two
COMMAND_ACKs, read the second), then arm. A gap longer than COM_OF_LOSS_T (1 s plant time) while
armed in OFFBOARD switches to POSCTL (position hold). ``--log DIR`` writes the true state and
every received setpoint to CSV (see :mod:`sitl_plant.truthlog`).

Boot: the numba kernels are compiled (first start after installation, ~5 s of CPU) or loaded
from the cache while HEARTBEAT already goes out at 1 Hz; plant time starts once booted, so wait
for the first ATTITUDE (or the PREARM_CHECK bit) rather than the first HEARTBEAT.

The server loop is the only place that looks at the wall clock: it advances the plant in fixed
physics steps to ``speed x wall time`` and waits on the link in between.
"""

from __future__ import annotations

import logging
import math
import os
import select
import sys
import threading
import time

os.environ.setdefault("MAVLINK20", "1")

import numpy as np  # noqa: E402
from pymavlink.dialects.v20 import ardupilotmega as mavlink2  # noqa: E402

from sitl_plant import streams  # noqa: E402
from sitl_plant.clock import PlantClock  # noqa: E402
from sitl_plant.commander import ACCEPTED, DENIED, FAILED, FORCE_MAGIC, UNSUPPORTED  # noqa: E402
from sitl_plant.impairments import DelayLine, ImpairmentSpec  # noqa: E402
from sitl_plant.streams import HOME_ALT_M, OPTIONAL_STREAMS, PX4_STREAMS  # noqa: E402,F401
from sitl_plant.transport import Transport  # noqa: E402

M = mavlink2
log = logging.getLogger(__name__)
# Incoming messages that command the vehicle (signing applies to these).
_CONTROL_MSGS = {
    M.MAVLINK_MSG_ID_COMMAND_LONG, M.MAVLINK_MSG_ID_COMMAND_INT, M.MAVLINK_MSG_ID_SET_ATTITUDE_TARGET,
    M.MAVLINK_MSG_ID_SET_POSITION_TARGET_LOCAL_NED, M.MAVLINK_MSG_ID_SET_POSITION_TARGET_GLOBAL_INT,
    M.MAVLINK_MSG_ID_SET_MODE, M.MAVLINK_MSG_ID_PARAM_SET, M.MAVLINK_MSG_ID_REQUEST_DATA_STREAM,
    M.MAVLINK_MSG_ID_MANUAL_CONTROL, M.MAVLINK_MSG_ID_RC_CHANNELS_OVERRIDE,
}


class _Sink:
    """File-like target for pymavlink's encoder: hands packed bytes to the server."""

    def __init__(self, server: MavlinkServer) -> None:
        self.server = server

    def write(self, buf: bytes) -> None:
        self.server._out(bytes(buf))


class MavlinkServer:
    """MAVLink server for a plant (see the module docstring).

    Parameters
    ----------
    commander : Commander
        Vehicle and flight modes.
    transport : Transport
        Open link.
    speed : float
        Plant seconds per wall second.
    impair_in, impair_out : ImpairmentSpec
        Impairments of the uplink (client -> plant) and downlink (plant -> client).
    seed : int
        Seed of the impairment draws.
    signing_key : bytes or None
        32-byte MAVLink 2 signing secret; when set, outgoing packets are signed and unsigned or
        wrongly signed commands and setpoints are dropped (counted in ``counters``).
    truth_log : TruthLog or None
        Ground-truth logger.
    status : bool
        Print a status line on stderr.
    sysid : int
        System id (PX4: ``MAV_SYS_ID``).
    z_offset_m : float
        Offset added to the local z the plant reports (LOCAL_POSITION_NED, ODOMETRY, ALTITUDE
        local) and removed from received local setpoints: PX4's local z at rest is not 0
        (mavlink.md 8.1 saw -0.46 to +0.5 m). The truth log stays true.
    """

    def __init__(
        self,
        commander,
        transport: Transport,
        *,
        speed: float = 1.0,
        impair_in: ImpairmentSpec | None = None,
        impair_out: ImpairmentSpec | None = None,
        seed: int = 1,
        signing_key: bytes | None = None,
        truth_log=None,
        status: bool = False,
        sysid: int = 1,
        z_offset_m: float = 0.0,
    ) -> None:
        self.cmdr = commander
        self.vehicle = commander.vehicle
        self.transport = transport
        self.clock = PlantClock(speed)
        self.sysid = sysid
        self.z_offset_m = float(z_offset_m)
        self.ardupilot = commander.autopilot == "ardupilot"
        self.mav = mavlink2.MAVLink(_Sink(self), srcSystem=sysid, srcComponent=1)
        self.mav.robust_parsing = True
        self.parser = mavlink2.MAVLink(None, srcSystem=sysid, srcComponent=1)
        self.parser.robust_parsing = True
        self.in_line = DelayLine(impair_in or ImpairmentSpec(), seed)
        self.out_line = DelayLine(impair_out or ImpairmentSpec(), seed + 1)
        self.truth_log = truth_log
        self.status = status
        self.counters = {
            "rx_msgs": 0, "tx_msgs": 0, "rx_setpoints": 0, "unsigned_dropped": 0,
            "bad_target": 0, "rx_bad": 0,
        }
        self._rx_window: list[float] = []
        self._stop = False
        self.streams: dict[int, list] = {}  # id -> [name, interval_s, next_t, default_interval]
        defaults = self._default_streams()
        for name, (mid, hz) in PX4_STREAMS.items():
            iv = 1.0 / hz if hz > 0 else math.inf
            cur = defaults.get(name, iv if not self.ardupilot else math.inf)
            self.streams[mid] = [name, cur, 0.0, cur]
        for name, mid in OPTIONAL_STREAMS.items():
            if name != "AUTOPILOT_VERSION":
                self.streams[mid] = [name, math.inf, 0.0, math.inf]
        self._next_stream_t = 0.0
        # name -> encoder bound to this server (sitl_plant.streams)
        self._encoders = {name: (lambda f=f: f(self)) for name, f in streams.ENCODERS.items()}
        self.signing_key = signing_key
        if signing_key is not None:
            self._setup_signing(signing_key)
        self._imu_rng = np.random.default_rng([int(seed), 0x1B1])
        self._boot_unix_us = int(time.time() * 1e6)
        self._last_status_wall = 0.0
        self._status_counts = (0, 0, 0.0)
        self.rate_in_hz = 0.0
        self.rate_out_hz = 0.0

    # ------------------------------------------------------------------ setup
    def _default_streams(self) -> dict[str, float]:
        if not self.ardupilot:
            return {}
        return dict(streams.ARDUPILOT_DEFAULT_INTERVALS_S)

    def _setup_signing(self, key: bytes) -> None:
        for m in (self.mav, self.parser):
            m.signing.secret_key = key
            m.signing.sign_outgoing = m is self.mav
            m.signing.link_id = 0
            m.signing.timestamp = int((time.time() - 1420070400) * 1e5)
            m.signing.allow_unsigned_callback = self._allow_unsigned

    def _allow_unsigned(self, mav, msg_id: int) -> bool:
        if msg_id in _CONTROL_MSGS:
            if not self.counters["unsigned_dropped"]:
                log.warning("unsigned or wrongly signed command/setpoint dropped (message id %d)", msg_id)
            self.counters["unsigned_dropped"] += 1
            return False
        return True

    @property
    def t_s(self) -> float:
        """Plant time [s]."""
        return self.vehicle.t_s

    def time_boot_ms(self) -> int:
        """Plant time since boot [ms]."""
        return int(self.t_s * 1000.0)

    def time_usec(self) -> int:
        """Plant time since boot [us]."""
        return int(self.t_s * 1e6)

    # ------------------------------------------------------------------ loop
    def stop(self) -> None:
        """Ask :meth:`run` to return after the current iteration."""
        self._stop = True

    def run(self, duration_s: float | None = None) -> None:
        """Serve until :meth:`stop`, Ctrl-C, or ``duration_s`` of plant time."""
        dt = self.vehicle.dt_s
        sel = self.transport.selectables
        try:
            self._boot()
            clock = self.clock = PlantClock(self.clock.speed)  # plant time starts after boot
            while not self._stop:
                target = clock.target()
                t = self.t_s
                n = 0
                while t + dt <= target + 1e-9 and n < 200:
                    self._tick(dt)
                    t = self.t_s
                    n += 1
                if target - t > clock.max_lag_s:
                    log.warning("plant time %.2f s is %.2f s behind schedule: resynchronised", t, target - t)
                    clock.resync(t)
                if duration_s is not None and t >= duration_s:
                    break
                wait = clock.wall_at(t + dt) - clock.now_wall()
                if n >= 200:
                    wait = 0.0
                r, _, _ = select.select(sel(), [], [], max(0.0, min(wait, 0.05)))
                for obj in r:
                    for data in self.transport.read(obj):
                        self._on_bytes(data)
                if self.status:
                    self._status_line()
        except KeyboardInterrupt:
            pass
        finally:
            if self.status:
                sys.stderr.write("\n")
            if self.truth_log is not None:
                self.truth_log.close()

    def _boot(self) -> None:
        """Compile the physics kernels (seconds on the first run after installation, then loaded
        from numba's cache) while sending HEARTBEAT at 1 Hz, as an autopilot does while it boots;
        plant time does not advance meanwhile."""
        from sitl_plant._kernels import warm_up

        t0 = time.monotonic()
        worker = threading.Thread(target=warm_up, name="sitl-plant-compile", daemon=True)
        worker.start()
        next_hb = 0.0
        pending: list[bytes] = []
        while worker.is_alive() and not self._stop:
            now = time.monotonic()
            if now >= next_hb:
                self._send(streams.heartbeat(self))
                next_hb = now + 1.0
            r, _, _ = select.select(self.transport.selectables(), [], [], 0.05)
            for obj in r:
                # The reply address is learnt now; the requests are handled once booted.
                pending.extend(self.transport.read(obj))
        worker.join()
        log.info("kernels ready after %.1f s; %d packets received meanwhile", time.monotonic() - t0, len(pending))
        for data in pending[-1000:]:
            self._on_bytes(data)

    def _tick(self, dt: float) -> None:
        t = self.t_s
        if len(self.in_line):
            for data in self.in_line.pop_due(t):
                self._handle_bytes(data)
        self.cmdr.step(dt)
        t = self.t_s
        if self.cmdr.events:
            for sev, text in self.cmdr.events:
                self._send(self.mav.statustext_encode(sev, text.encode()[:50]))
                if self.truth_log is not None:
                    self.truth_log.event(t, sev, text)
            self.cmdr.events.clear()
        if t >= self._next_stream_t:
            self._run_streams(t)
        if self.truth_log is not None:
            self.truth_log.state(self)
        if len(self.out_line):
            for data in self.out_line.pop_due(t):
                self.transport.send(data)

    def _run_streams(self, t: float) -> None:
        nxt = math.inf
        for mid, st in self.streams.items():
            name, iv, due, _ = st
            if iv == math.inf:
                continue
            if t + 1e-9 >= due:
                msg = self._encoders[name]()
                if msg is not None:
                    self._send(msg)
                # Keep a fixed grid in plant time; if far behind, restart from now.
                due = due + iv if t - due < iv else t + iv
                st[2] = due
            nxt = min(nxt, due)
            del mid
        self._next_stream_t = nxt

    def _on_bytes(self, data: bytes) -> None:
        if self.in_line.spec.active:
            self.in_line.push(self.t_s, data)
        else:
            self._handle_bytes(data)

    def _handle_bytes(self, data: bytes) -> None:
        try:
            msgs = self.parser.parse_buffer(data) or []
        except Exception as exc:  # noqa: BLE001 - a garbled or badly signed packet must not stop the plant
            log.debug("undecodable packet of %d bytes: %s", len(data), exc)
            self.counters["rx_bad"] += 1
            return
        for m in msgs:
            self.counters["rx_msgs"] += 1
            if m.get_type() == "BAD_DATA":
                self.counters["rx_bad"] += 1
                continue
            self._handle(m)

    # ------------------------------------------------------------------ output
    def _send(self, msg) -> None:
        self.mav.send(msg)

    def _out(self, buf: bytes) -> None:
        self.counters["tx_msgs"] += 1
        if self.out_line.spec.active:
            self.out_line.push(self.t_s, buf)
        else:
            self.transport.send(buf)

    # ------------------------------------------------------------------ input
    def _for_me(self, m) -> bool:
        ts = getattr(m, "target_system", 0)
        tc = getattr(m, "target_component", 0)
        ok = ts in (0, self.sysid) and tc in (0, 1)
        if not ok:
            log.debug("%s for system %s component %s ignored", m.get_type(), ts, tc)
            self.counters["bad_target"] += 1
        return ok

    def _handle(self, m) -> None:
        typ = m.get_type()
        h = getattr(self, f"_on_{typ.lower()}", None)
        if h is not None:
            h(m)

    def _on_command_long(self, m) -> None:
        if not self._for_me(m):
            return
        p = (m.param1, m.param2, m.param3, m.param4, m.param5, m.param6, m.param7)
        self._command(m, m.command, p)

    def _on_command_int(self, m) -> None:
        if not self._for_me(m):
            return
        p = (m.param1, m.param2, m.param3, m.param4, m.x / 1e7, m.y / 1e7, m.z)
        self._command(m, m.command, p)

    def _ack(self, m, command: int, result: int) -> None:
        self._send(
            self.mav.command_ack_encode(command, result, 0, 0, m.get_srcSystem(), m.get_srcComponent())
        )

    def _command(self, m, cmd: int, p) -> None:
        c = self.cmdr
        if cmd == M.MAV_CMD_COMPONENT_ARM_DISARM:
            if p[0] not in (0.0, 1.0):
                return self._ack(m, cmd, DENIED)
            force = abs(p[1] - FORCE_MAGIC) < 0.5
            return self._ack(m, cmd, c.cmd_arm(p[0] == 1.0, force))
        if cmd == M.MAV_CMD_DO_SET_MODE:
            if not self.ardupilot:
                # PX4: the MAVLink receiver ACKs first, the commander sends the real result.
                self._ack(m, cmd, ACCEPTED)
            return self._ack(m, cmd, c.cmd_set_mode(p[0], p[1], p[2]))
        if cmd == M.MAV_CMD_NAV_TAKEOFF:
            return self._ack(m, cmd, c.cmd_takeoff(p[6], HOME_ALT_M))
        if cmd == M.MAV_CMD_NAV_LAND:
            return self._ack(m, cmd, c.cmd_land())
        if cmd == M.MAV_CMD_SET_MESSAGE_INTERVAL:
            return self._ack(m, cmd, self._set_interval(p[0], p[1]))
        if cmd == M.MAV_CMD_REQUEST_MESSAGE:
            return self._request_message(m, cmd, int(p[0]) if math.isfinite(p[0]) else -1)
        if cmd == M.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES:
            return self._request_message(m, cmd, M.MAVLINK_MSG_ID_AUTOPILOT_VERSION)
        if cmd == M.MAV_CMD_GET_HOME_POSITION:
            return self._request_message(m, cmd, M.MAVLINK_MSG_ID_HOME_POSITION)
        name = M.enums["MAV_CMD"][cmd].name if cmd in M.enums["MAV_CMD"] else str(cmd)
        log.info("command %s unsupported", name)
        return self._ack(m, cmd, UNSUPPORTED)

    def _set_interval(self, msg_id: float, interval_us: float) -> int:
        if not (math.isfinite(msg_id) and math.isfinite(interval_us)):
            return DENIED
        mid = int(msg_id)
        st = self.streams.get(mid)
        if st is None or (mid == M.MAVLINK_MSG_ID_HEARTBEAT and not self.ardupilot):
            return FAILED  # PX4 refuses to change HEARTBEAT
        if interval_us < 0:
            st[1] = math.inf
        elif interval_us == 0:
            st[1] = st[3]
        else:
            st[1] = max(interval_us * 1e-6, 1e-3)
        st[2] = self.t_s
        self._next_stream_t = self.t_s
        return ACCEPTED

    def _request_message(self, m, cmd: int, mid: int) -> None:
        name = None
        for st_id, st in self.streams.items():
            if st_id == mid:
                name = st[0]
        if mid == M.MAVLINK_MSG_ID_AUTOPILOT_VERSION:
            name = "AUTOPILOT_VERSION"
        if name is None:
            return self._ack(m, cmd, FAILED)
        msg = self._encoders[name]()
        if msg is None:
            return self._ack(m, cmd, FAILED)
        self._ack(m, cmd, ACCEPTED)
        self._send(msg)

    def _on_set_attitude_target(self, m) -> None:
        if not self._for_me(m):
            return
        self.counters["rx_setpoints"] += 1
        self._rx_window.append(self.t_s)
        tb = getattr(m, "thrust_body", None)
        rates = (m.body_roll_rate, m.body_pitch_rate, m.body_yaw_rate)
        counted = self.cmdr.on_attitude_target(m.type_mask, list(m.q), rates, m.thrust, tb)
        if self.truth_log is not None:
            self.truth_log.setpoint(self.t_s, m, counted)

    def _on_set_position_target_local_ned(self, m) -> None:
        if not self._for_me(m):
            return
        self.counters["rx_setpoints"] += 1
        self._rx_window.append(self.t_s)
        counted = self.cmdr.on_position_target(
            m.type_mask, m.coordinate_frame, (m.x, m.y, m.z - self.z_offset_m), (m.vx, m.vy, m.vz), m.yaw
        )
        if self.truth_log is not None:
            self.truth_log.setpoint(self.t_s, m, counted)

    def _on_ping(self, m) -> None:
        if m.target_system == 0 and m.target_component == 0:
            self._send(self.mav.ping_encode(m.time_usec, m.seq, m.get_srcSystem(), m.get_srcComponent()))

    def _on_timesync(self, m) -> None:
        if m.tc1 == 0:
            self._send(self.mav.timesync_encode(int(self.t_s * 1e9), m.ts1))

    def _on_param_request_list(self, m) -> None:
        if not self._for_me(m):
            return
        ps = self.cmdr.params
        for i in range(len(ps)):
            self._param_value(ps.by_index(i), i)

    def _on_param_request_read(self, m) -> None:
        if not self._for_me(m):
            return
        ps = self.cmdr.params
        name = m.param_id.rstrip("\x00") if isinstance(m.param_id, str) else m.param_id.decode()
        if m.param_index >= 0:
            if m.param_index >= len(ps):
                return
            p = ps.by_index(m.param_index)
        else:
            p = ps.by_name(name)
            if p is None:
                return
        self._param_value(p, ps.index(p.name))

    def _on_param_set(self, m) -> None:
        if not self._for_me(m):
            return
        ps = self.cmdr.params
        name = m.param_id.rstrip("\x00") if isinstance(m.param_id, str) else m.param_id.decode()
        p = ps.by_name(name)
        if p is None:
            return
        try:
            ps.set(name, ps.decode(name, m.param_value, m.param_type))
        except ValueError:
            pass  # non-finite: PX4 keeps the old value and echoes it
        self._param_value(p, ps.index(name))

    def _param_value(self, p, index: int) -> None:
        ps = self.cmdr.params
        self._send(self.mav.param_value_encode(p.name.encode(), ps.encode(p), p.type, len(ps), index))

    def _on_mission_request_list(self, m) -> None:
        if self._for_me(m):
            self._send(self.mav.mission_count_encode(m.get_srcSystem(), m.get_srcComponent(), 0, m.mission_type))

    def _on_request_data_stream(self, m) -> None:
        if not self._for_me(m):
            return
        groups = {
            M.MAV_DATA_STREAM_ALL: list(PX4_STREAMS),
            M.MAV_DATA_STREAM_RAW_SENSORS: ["SYS_STATUS", "BATTERY_STATUS"],
            M.MAV_DATA_STREAM_EXTENDED_STATUS: ["SYS_STATUS", "EXTENDED_SYS_STATE"],
            M.MAV_DATA_STREAM_POSITION: ["GLOBAL_POSITION_INT", "LOCAL_POSITION_NED"],
            M.MAV_DATA_STREAM_EXTRA1: ["ATTITUDE"],
            M.MAV_DATA_STREAM_EXTRA2: ["VFR_HUD"],
            M.MAV_DATA_STREAM_EXTRA3: ["SYSTEM_TIME"],
        }
        for name in groups.get(m.req_stream_id, []):
            mid = PX4_STREAMS[name][0]
            if mid == M.MAVLINK_MSG_ID_HEARTBEAT:
                continue
            st = self.streams[mid]
            st[1] = 1.0 / m.req_message_rate if (m.start_stop and m.req_message_rate > 0) else math.inf
            st[2] = self.t_s
        self._next_stream_t = self.t_s

    # ------------------------------------------------------------------ status
    def _status_line(self) -> None:
        now = time.monotonic()
        tty = sys.stderr.isatty()
        if now - self._last_status_wall < (1.0 if tty else 5.0):
            return
        rx, tx, t0 = self._status_counts
        dt = now - t0 if t0 else 0.0
        if dt > 0:
            self.rate_in_hz = (self.counters["rx_msgs"] - rx) / dt
            self.rate_out_hz = (self.counters["tx_msgs"] - tx) / dt
        self._status_counts = (self.counters["rx_msgs"], self.counters["tx_msgs"], now)
        self._last_status_wall = now
        c = self.cmdr
        p = self.vehicle.state.pos_ned_m
        line = (
            f"t={self.t_s:8.1f}s {c.mode_name():<9} {'ARMED' if c.armed else 'disarmed':<8} "
            f"NED=({p[0]:6.2f},{p[1]:6.2f},{p[2]:6.2f}) m  in {self.rate_in_hz:5.0f}/s "
            f"out {self.rate_out_hz:5.0f}/s  peer {self.transport.peer() or '-'}"
        )
        if self.signing_key is not None:
            line += f"  unsigned dropped {self.counters['unsigned_dropped']}"
        if self.clock.slips:
            line += f"  behind schedule {self.clock.slipped_s:.1f}s"
        if tty:
            sys.stderr.write("\r" + line)
        else:
            sys.stderr.write(line + "\n")
        sys.stderr.flush()
