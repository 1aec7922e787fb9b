"""pymavlink backend: MAVLink 2 over UDP, TCP or serial, optional signing.

Locks on the first autopilot HEARTBEAT (its system and component become the target; traffic from
any other system is counted and ignored), decodes telemetry into :class:`Telemetry`, sends
SET_ATTITUDE_TARGET and COMMAND_LONGs with ACK tracking, and measures the link round trip with
TIMESYNC.
"""

from __future__ import annotations

import errno
import logging
import math
import os
import select
import struct
import time

os.environ.setdefault("MAVLINK20", "1")  # before mavutil is imported: speak MAVLink 2

from pymavlink import mavutil  # noqa: E402

from offboard_fxt.errors import FlightError, UserError  # noqa: E402
from offboard_fxt.link.base import (  # noqa: E402
    ARM_FORCE_MAGIC,
    CommandHandle,
    LinkStats,
)
from offboard_fxt.link.dialects import (  # noqa: E402
    GUID_OPTIONS_THRUST_IS_THRUST,
    Dialect,
    ModeRequest,
    dialect_for,
)
from offboard_fxt.link.setpoint import AttitudeSetpoint, check_setpoint  # noqa: E402
from offboard_fxt.link.telemetry import Telemetry  # noqa: E402
from offboard_fxt.link.urls import LinkUrl, parse_url  # noqa: E402
from offboard_fxt.ports import bind_error, bind_udp, lock_device  # noqa: E402
from offboard_fxt.signing import load_signing_key  # noqa: F401  (re-exported)

mavlink = mavutil.mavlink
_log = logging.getLogger(__name__)

# ArduPilot streams only what is asked for (mavlink.md 3): the messages the runtime reads [Hz]
_ARDUPILOT_STREAMS = {
    "ATTITUDE_QUATERNION": 50.0,
    "LOCAL_POSITION_NED": 30.0,
    "SYS_STATUS": 5.0,
    "EXTENDED_SYS_STATE": 5.0,
    "EKF_STATUS_REPORT": 5.0,
    "ATTITUDE": 50.0,
}


_STATE_MESSAGES = ("LOCAL_POSITION_NED", "ODOMETRY")

TCP_CONNECT_RETRY_S = 10.0
"""How long a refused TCP connection is retried, quietly (a SITL just started may not listen
yet) [wall s]."""

UNANSWERED_TIMESYNC_S = 2.0
"""A TIMESYNC request unanswered this long (or a measured round trip this long) is named as the
likely cause when the vehicle does not answer a command [wall s]: a healthy link answers in
milliseconds, a radio link in well under a second."""


class TermiosSerial(mavutil.mavfile):
    """A serial port (or pseudo-terminal) in raw mode through POSIX termios.

    pymavlink's own serial class needs pyserial; this one needs only the standard library, so a
    serial URL works on any POSIX machine with the project's dependencies. The device is taken
    with an exclusive ``flock`` (:func:`offboard_fxt.ports.lock_device`, pyserial's
    ``exclusive=True``) before its settings change: a second ``fly`` on it is refused, naming the
    first.

    Parameters
    ----------
    device : str
        Device path (``/dev/ttyACM0``, ``/dev/pts/3``).
    baud : int
        Baud rate.
    """

    def __init__(self, device: str, baud: int, source_system: int = 255, source_component: int = 0):
        import termios
        import tty

        fd = os.open(device, os.O_RDWR | os.O_NOCTTY | os.O_NONBLOCK)
        try:
            # the device alone before its settings change under a program that holds it
            lock_device(fd, device)
            tty.setraw(fd)
            attrs = termios.tcgetattr(fd)
            speed = getattr(termios, f"B{baud}", None)
            if speed is None:
                raise UserError(f"serial device {device}: baud rate {baud} is not supported here")
            attrs[4] = attrs[5] = speed
            attrs[2] |= termios.CLOCAL | termios.CREAD
            termios.tcsetattr(fd, termios.TCSANOW, attrs)
        except (termios.error, OSError) as exc:
            os.close(fd)
            raise UserError(f"serial device {device}: cannot configure ({exc})") from exc
        except UserError:
            os.close(fd)
            raise
        self.device, self.baud = device, baud
        mavutil.mavfile.__init__(self, fd, device, source_system=source_system,
                                 source_component=source_component)

    def recv(self, n=None) -> bytes:
        # read what is there, not just the bytes the parser asks for next (one call per chunk)
        try:
            return os.read(self.fd, 4096)
        except (BlockingIOError, InterruptedError):
            return b""

    def write(self, buf) -> int:
        data = bytes(buf)
        sent = 0
        deadline = time.monotonic() + 0.05
        while sent < len(data) and time.monotonic() < deadline:
            try:
                sent += os.write(self.fd, data[sent:])
            except BlockingIOError:
                select.select([], [self.fd], [], 0.005)
        return sent

    def close(self) -> None:
        try:
            os.close(self.fd)
        except OSError:
            pass


class ExclusiveUdpIn(mavutil.mavudp):
    """pymavlink's listening UDP socket, bound to its port alone.

    ``mavutil.mavudp`` sets ``SO_REUSEADDR`` before it binds a ``udpin`` port, so a second
    program listening on a live flight's port binds it as well and takes part of the vehicle's
    telemetry (Linux hands each datagram to one of the sockets). Here the socket is bound
    without it (:func:`offboard_fxt.ports.bind_udp`): the second program is refused, with the
    holder named. The rest is pymavlink's server behaviour (reply to every peer heard).

    Parameters
    ----------
    host, port : str, int
        Local address to bind.
    """

    def __init__(self, host: str, port: int, *, source_system: int = 255, source_component: int = 0,
                 what: str = "", sock=None):
        # sock: the socket already bound to (host, port) by :func:`offboard_fxt.ports.bind_udp`
        sock = sock if sock is not None else bind_udp(host, port, what or f"udpin://{host}:{port}")
        # pymavlink's constructor as a sender (it binds nothing then), turned into the server
        super().__init__(f"{host}:{port}", input=False, source_system=source_system,
                         source_component=source_component)
        self.port.close()
        self.port = sock
        self.fd = sock.fileno()
        self.udp_server = True
        self.destination_addr = None

    def discard_pending(self) -> int:
        """Drop every datagram queued on the socket; return how many (stale before a connect)."""
        n = 0
        while True:
            try:
                self.port.recvfrom(65535)
            except (BlockingIOError, InterruptedError, ConnectionRefusedError):
                return n
            except OSError:
                return n
            n += 1


class TcpClient(mavutil.mavtcp):
    """pymavlink's TCP client without its reconnect path.

    ``mavutil.mavtcp`` with ``autoreconnect`` prints a line and reconnects with a blocking
    ``connect`` on every read and write once the peer has gone (and its ``close`` then fails on the
    socket it dropped). A vehicle that closes the connection here ends the link: the reason is
    kept in :attr:`closed_reason`, reads return nothing, writes are dropped, and the runtime ends
    the flight as a lost link at once.
    """

    def __init__(self, host: str, port: int, *, source_system: int = 255, source_component: int = 0):
        self.closed_reason: str | None = None
        # retries=0: one attempt, silent (pymavlink prints and sleeps 1 s per retry); the link
        # retries a refused connection itself
        super().__init__(f"{host}:{port}", autoreconnect=False, source_system=source_system,
                         source_component=source_component, retries=0)

    def _failed(self, exc: OSError) -> None:
        if exc.errno in (errno.ECONNRESET, errno.EPIPE, errno.ECONNABORTED):
            self._lost(f"the vehicle closed the TCP connection ({exc.strerror or exc})")
        else:
            self._lost(f"the TCP connection failed ({exc.strerror or exc})")

    def _lost(self, why: str) -> None:
        if self.closed_reason is None:
            self.closed_reason = why
        self.close()
        self.fd = None

    def recv(self, n=None) -> bytes:
        # what is there, not the few bytes the parser asks for next (one call per chunk)
        if self.port is None:
            return b""
        try:
            data = self.port.recv(4096)
        except (BlockingIOError, InterruptedError):
            return b""
        except OSError as exc:
            self._failed(exc)
            return b""
        if not data:
            self._lost("the vehicle closed the TCP connection")
        return data

    def write(self, buf) -> None:
        if self.port is None:
            return
        try:
            self.port.send(buf)
        except (BlockingIOError, InterruptedError):
            pass  # send buffer full: dropped, as a radio would
        except OSError as exc:
            self._failed(exc)

    def close(self) -> None:
        """Close the socket (idempotent; pymavlink's fails once the socket is gone)."""
        if self.port is not None:
            try:
                self.port.close()
            except OSError:
                pass
            self.port = None


class PymavlinkLink:
    """Connection to one autopilot through pymavlink.

    Parameters
    ----------
    url : str or LinkUrl
        Connection URL (either style, see :mod:`offboard_fxt.link.urls`).
    source_system, source_component : int
        Our MAVLink identity (default 255 / 191, an onboard computer next to a GCS).
    signing_key : bytes, optional
        32-byte MAVLink 2 signing key: outgoing messages are signed and unsigned input dropped.
    sock : socket.socket, optional
        For a ``udpin`` URL: the UDP socket already bound to its address alone
        (:func:`offboard_fxt.ports.bind_udp`), taken over by the link.
    """

    def __init__(
        self,
        url: str | LinkUrl,
        *,
        source_system: int = 255,
        source_component: int = 191,
        signing_key: bytes | None = None,
        sock=None,
    ) -> None:
        self.url = url if isinstance(url, LinkUrl) else parse_url(url)
        self.source_system, self.source_component = source_system, source_component
        self.signing_key = signing_key
        self.stats = LinkStats()
        self.dialect: Dialect | None = None
        self.telemetry: Telemetry | None = None
        self.target_system = 0
        self.target_component = 0
        self.autopilot_type = 0
        self._pending: list[CommandHandle] = []
        self._params: dict[str, float] = {}
        self._last_hb_sent = -math.inf
        self._last_timesync = -math.inf
        self._timesync_sent: dict[int, float] = {}
        self._t0 = time.monotonic()
        self._more = False
        self._sock = sock
        self.conn = self._open()

    # ------------------------------------------------------------------ open / close
    def _open(self):
        u = self.url
        kwargs = dict(
            source_system=self.source_system,
            source_component=self.source_component,
            autoreconnect=True,
        )
        window_s = TCP_CONNECT_RETRY_S if u.kind == "tcpout" else 0.0
        deadline = time.monotonic() + window_s
        while True:
            try:
                return self._open_once(u, kwargs)
            except UserError as exc:
                # a TCP server (a SITL just started) may not listen yet: retry for a while
                if "refused" not in str(exc).lower():
                    raise
                if time.monotonic() >= deadline:
                    _log.debug("%s: connection refused, giving up after %g s", u.text, window_s)
                    if window_s:
                        raise UserError(f"{exc} (retried for {window_s:g} s; is the autopilot or "
                                        "SITL running and listening there?)") from None
                    raise
                _log.debug("%s: connection refused, retrying", u.text)
                time.sleep(0.25)

    def _open_once(self, u: LinkUrl, kwargs: dict):
        ids = dict(source_system=self.source_system, source_component=self.source_component)
        try:
            if u.kind == "serial" and os.name == "posix":
                conn = TermiosSerial(u.device, u.baud, self.source_system, self.source_component)
            elif u.kind == "serial":
                conn = mavutil.mavlink_connection(u.device, baud=u.baud, **kwargs)
            elif u.kind == "tcpout":
                conn = TcpClient(u.host, u.port, **ids)
            elif u.kind == "udpin":
                conn = ExclusiveUdpIn(u.host, u.port, what=u.text or u.pymavlink(), sock=self._sock, **ids)
            else:
                conn = mavutil.mavlink_connection(u.pymavlink(), **kwargs)
        except (OSError, ValueError) as exc:
            if isinstance(exc, OSError) and exc.errno == errno.EADDRINUSE and u.kind == "tcpin":
                raise bind_error(exc, "tcp", u.host, u.port, u.text or u.pymavlink()) from None
            reason = getattr(exc, "strerror", None) or str(exc)
            raise UserError(f"cannot open {u.text or u.pymavlink()}: {reason}") from exc
        if u.kind == "tcpin":
            # pymavlink reads a stream a few bytes at a time (what the parser asks for next): two
            # or more system calls per message. Read what is there; the parser keeps the rest.
            _recv = conn.recv
            conn.recv = lambda n=None: _recv(4096)
        conn.WIRE_PROTOCOL_VERSION = "2.0"
        if hasattr(conn.mav, "WIRE_PROTOCOL_VERSION"):
            conn.mav.WIRE_PROTOCOL_VERSION = "2.0"
        if self.signing_key is not None:
            conn.setup_signing(self.signing_key, sign_outgoing=True, allow_unsigned_callback=None)
        return conn

    @property
    def closed_reason(self) -> str | None:
        """Why the connection ended by itself (the vehicle closed a TCP connection), else None."""
        return getattr(self.conn, "closed_reason", None)

    def close(self) -> None:
        """Close the connection (idempotent)."""
        try:
            self.conn.close()
        except OSError:
            pass

    # ------------------------------------------------------------------ receiving
    def _fd(self):
        port = getattr(self.conn, "port", None)
        fd = getattr(self.conn, "fd", None)
        if fd is not None:
            return fd
        if port is not None and hasattr(port, "fileno"):
            try:
                return port.fileno()
            except (OSError, ValueError):
                return None
        return None

    def _wait_readable(self, timeout_s: float) -> None:
        fd = self._fd()
        if fd is None or timeout_s <= 0:
            if timeout_s > 0:
                time.sleep(min(timeout_s, 0.001))
            return
        try:
            select.select([fd], [], [], timeout_s)
        except (OSError, ValueError):
            time.sleep(min(timeout_s, 0.001))

    def _recv_all(self, stop_on_state: bool = False):
        """Messages waiting on the link; with ``stop_on_state`` the batch ends right after a
        position message, so the controller runs on it before the rest is decoded."""
        out = []
        while True:
            try:
                m = self.conn.recv_msg()
            except (OSError, struct.error, ValueError):
                break
            if m is None:
                break
            if m.get_type() == "BAD_DATA":
                if "signature" in str(getattr(m, "reason", "")).lower():
                    self.stats.bad_signature += 1
                continue
            out.append(m)
            if stop_on_state and m.get_type() in _STATE_MESSAGES:
                break
        return out

    def connect(self, timeout_s: float = 15.0) -> None:
        """Wait for the first autopilot HEARTBEAT and lock on its system and component.

        Raises
        ------
        FlightError
            If no PX4 or ArduPilot heartbeat arrives within ``timeout_s`` (wall seconds).
        """
        deadline = time.monotonic() + timeout_s
        seen_other = set()
        if isinstance(self.conn, ExclusiveUdpIn):
            # what queued while the mission loaded is old: stamped now, it would skew the clocks
            dropped = self.conn.discard_pending()
            if dropped:
                _log.debug("dropped %d datagrams queued before the connection", dropped)
        while time.monotonic() < deadline:
            if self.closed_reason:
                raise FlightError(f"{self.url.text or self.url.pymavlink()}: {self.closed_reason} "
                                  "before its first heartbeat")
            self._heartbeat_out(time.monotonic())
            self._wait_readable(0.05)
            for m in self._recv_all():
                if m.get_type() != "HEARTBEAT":
                    continue
                if m.type == mavlink.MAV_TYPE_GCS or m.autopilot == mavlink.MAV_AUTOPILOT_INVALID:
                    continue
                d = dialect_for(int(m.autopilot))
                if d is None:
                    if int(m.autopilot) not in seen_other:
                        _log.debug("ignoring heartbeats of autopilot type %d (neither PX4 nor "
                                   "ArduPilot)", int(m.autopilot))
                    seen_other.add(int(m.autopilot))
                    continue
                self.target_system = m.get_srcSystem()
                self.target_component = m.get_srcComponent()
                self.autopilot_type = int(m.autopilot)
                self.dialect = d
                self.telemetry = Telemetry(d)
                self.conn.target_system = self.target_system
                self.conn.target_component = self.target_component
                self.telemetry.handle(m, time.monotonic())
                _log.info("%s: %s autopilot, system %d component %d", self.url.text or self.url.pymavlink(),
                          d.name, self.target_system, self.target_component)
                return
        extra = f" (heartbeats from unsupported autopilot types {sorted(seen_other)})" if seen_other else ""
        diag = self.diagnosis()
        raise FlightError(
            f"no autopilot heartbeat on {self.url.text or self.url.pymavlink()} within {timeout_s:.0f} s{extra}"
            + (f": {diag}" if diag else "")
        )

    def diagnosis(self) -> str:
        """What the link saw that explains a vehicle that is silent, or does not answer: messages
        dropped for their signature, a vehicle that signs while we do not, TIMESYNC requests
        left unanswered (a round trip longer than their age). Empty when nothing points anywhere.
        """
        parts = []
        n_bad = self.stats.bad_signature
        if n_bad:
            parts.append(f"{n_bad} message(s) arrived {'unsigned or ' if self.signing_key else ''}"
                         "signed with another key and were dropped: the vehicle's MAVLink 2 "
                         "signing key is not this --signing-key")
        signing = getattr(getattr(self.conn, "mav", None), "signing", None)
        if self.signing_key is None and getattr(signing, "sig_count", 0):
            parts.append("the vehicle signs its messages (MAVLink 2 signing) and drops unsigned "
                         "ones: give its key with --signing-key")
        if not self.stats.rtt_s and self._timesync_sent:
            age = time.monotonic() - min(self._timesync_sent.values())
            if age >= UNANSWERED_TIMESYNC_S:
                parts.append(f"no TIMESYNC answer in {age:.1f} s: the link's round trip is at "
                             "least that long (latency), or the vehicle does not answer TIMESYNC")
        elif self.stats.rtt_s and self.stats.rtt_p50_s() >= UNANSWERED_TIMESYNC_S:
            parts.append(f"the link's round trip is {self.stats.rtt_p50_s():.1f} s (TIMESYNC): "
                         "far too slow for offboard control")
        return "; ".join(parts)

    def poll(self, timeout_s: float) -> int:
        """Receive and decode everything that has arrived, waiting at most ``timeout_s`` [s].

        Returns
        -------
        int
            Number of messages of the target system handled.
        """
        now = time.monotonic()
        self._heartbeat_out(now)
        self._timesync_out(now)
        if not self._more:
            self._wait_readable(timeout_s)
        n = 0
        batch = self._recv_all(stop_on_state=True)
        # a batch cut at a state may leave data in pymavlink's buffer, which select cannot see
        self._more = bool(batch) and batch[-1].get_type() in _STATE_MESSAGES
        for m in batch:
            if m.get_srcSystem() != self.target_system:
                self.stats.foreign_messages += 1
                continue
            wall = time.monotonic()
            kind = m.get_type()
            if kind == "COMMAND_ACK":
                self._on_ack(m, wall)
            elif kind == "PARAM_VALUE":
                pid = m.param_id if isinstance(m.param_id, str) else m.param_id.decode()
                self._params[pid.rstrip("\x00")] = float(m.param_value)
            elif kind == "TIMESYNC":
                self._on_timesync(m, wall)
            if kind == "HEARTBEAT" and m.get_srcComponent() != self.target_component:
                continue  # other components' heartbeats (camera, gimbal) carry no vehicle mode
            self.telemetry.handle(m, wall)
            n += 1
        now = time.monotonic()
        for h in self._pending:
            if h.on_time(now):
                self._send_command(h)
        self._pending = [h for h in self._pending if not h.done]
        return n

    def _on_ack(self, m, wall_s: float) -> None:
        tgt_sys = getattr(m, "target_system", 0)
        if tgt_sys not in (0, self.source_system):
            return
        for h in self._pending:
            if h.command == m.command and not h.done:
                h.on_ack(int(m.result), wall_s)
                break

    def _on_timesync(self, m, wall_s: float) -> None:
        if m.tc1 == 0:
            # the vehicle asks for our clock: answer so it can map our timestamps
            self.conn.mav.timesync_send(time.monotonic_ns(), m.ts1)
            return
        sent = self._timesync_sent.pop(int(m.ts1), None)
        if sent is not None:
            self.stats.rtt_s.append(wall_s - sent)
            if len(self.stats.rtt_s) > 10000:
                del self.stats.rtt_s[:5000]

    # ------------------------------------------------------------------ sending
    def _heartbeat_out(self, now: float) -> None:
        if now - self._last_hb_sent >= 1.0:
            self._last_hb_sent = now
            self.conn.mav.heartbeat_send(mavlink.MAV_TYPE_ONBOARD_CONTROLLER, mavlink.MAV_AUTOPILOT_INVALID,
                                        0, 0, mavlink.MAV_STATE_ACTIVE)

    def _timesync_out(self, now: float) -> None:
        if self.telemetry is None or now - self._last_timesync < 1.0:
            return
        self._last_timesync = now
        ts = time.monotonic_ns()
        self._timesync_sent[ts] = now
        if len(self._timesync_sent) > 20:
            self._timesync_sent.pop(next(iter(self._timesync_sent)))
        self.conn.mav.timesync_send(0, ts)

    def _time_boot_ms(self) -> int:
        return int((time.monotonic() - self._t0) * 1000) & 0xFFFFFFFF

    def send_setpoint(self, sp: AttitudeSetpoint) -> None:
        """Send one SET_ATTITUDE_TARGET after the final finiteness/range check.

        Raises
        ------
        SetpointRefused
            If the setpoint is non-finite or out of range (nothing is sent).
        """
        try:
            check_setpoint(sp)
        except Exception:
            self.stats.setpoints_refused += 1
            raise
        q = [float(x) for x in sp.q_wxyz_ned_frd]
        r = [float(x) for x in sp.body_rate_frd_rad_s]
        self.conn.mav.set_attitude_target_send(
            self._time_boot_ms(),
            self.target_system,
            self.target_component,
            sp.type_mask,
            q,
            r[0],
            r[1],
            r[2],
            float(sp.thrust_norm),
        )
        self.stats.setpoints_sent += 1

    def _send_command(self, h: CommandHandle) -> None:
        p = list(h.params) + [0.0] * (7 - len(h.params))
        self.conn.mav.command_long_send(
            self.target_system, self.target_component, h.command, h.tries - 1, *p
        )
        _log.debug("sent %s (MAV_CMD %d, try %d)", h.name, h.command, h.tries)
        self.stats.commands_sent += 1

    def command(self, name: str, command: int, params, *, expect_acks: int = 1) -> CommandHandle:
        """Send a COMMAND_LONG (retried every 0.5 s, 4 tries) and return its handle at once."""
        h = CommandHandle(name=name, command=command, params=tuple(float(x) for x in params),
                          expect_acks=expect_acks)
        # a new request supersedes a pending one of the same command
        for old in self._pending:
            if old.command == command and not old.done:
                old.done, old.result = True, -1
        self._pending.append(h)
        h.on_time(time.monotonic())
        self._send_command(h)
        return h

    def set_mode(self, mode: ModeRequest) -> CommandHandle:
        """``DO_SET_MODE(1, main/mode, sub)``; confirmed by the dialect's last ACK."""
        return self.command(
            f"SET_MODE {mode.name}",
            mavlink.MAV_CMD_DO_SET_MODE,
            (mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, mode.param2, mode.param3),
            expect_acks=self.dialect.set_mode_acks,
        )

    def arm(self, arm: bool, force: bool = False) -> CommandHandle:
        """``COMPONENT_ARM_DISARM``; ``force`` adds the 21196 magic (in-air disarm)."""
        return self.command(
            "ARM" if arm else "DISARM",
            mavlink.MAV_CMD_COMPONENT_ARM_DISARM,
            (1.0 if arm else 0.0, ARM_FORCE_MAGIC if force else 0.0),
        )

    def land(self) -> CommandHandle:
        """``NAV_LAND`` here (PX4: AUTO.LAND; params NaN = current position, mavlink.md 1.5)."""
        if self.dialect.name == "ardupilot":
            return self.set_mode(self.dialect.land)
        nan = math.nan
        return self.command("LAND", mavlink.MAV_CMD_NAV_LAND, (0.0, 0.0, 0.0, nan, nan, nan, nan))

    # ------------------------------------------------------------------ parameters
    def _param_wait(self, name: str, timeout_s: float) -> float | None:
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            if name in self._params:
                return self._params[name]
            self.poll(0.02)
        return self._params.get(name)

    def read_param(self, name: str, timeout_s: float = 3.0) -> float | None:
        """Read a parameter by name (PARAM_REQUEST_READ, 3 tries); None if no answer."""
        self._params.pop(name, None)
        for _ in range(3):
            self.conn.mav.param_request_read_send(
                self.target_system, self.target_component, name.encode(), -1
            )
            v = self._param_wait(name, timeout_s / 3)
            if v is not None:
                return v
            _log.debug("no PARAM_VALUE for %s yet", name)
        _log.info("parameter %s: no answer to 3 reads in %g s", name, timeout_s)
        return None

    def set_param_int(self, name: str, value: int, timeout_s: float = 3.0) -> float | None:
        """Set an INT32 parameter (ArduPilot encoding: the integer as a float); return the echo."""
        self._params.pop(name, None)
        for _ in range(3):
            self.conn.mav.param_set_send(
                self.target_system, self.target_component, name.encode(), float(value),
                mavlink.MAV_PARAM_TYPE_INT32,
            )
            v = self._param_wait(name, timeout_s / 3)
            if v is not None:
                return v
        return None

    # ------------------------------------------------------------------ preparation
    def prepare(self, timeout_s: float = 5.0) -> None:
        """Dialect set-up before flight.

        ArduPilot: ask for the streams the runtime reads and make sure ``GUID_OPTIONS`` bit 3 is
        set so SET_ATTITUDE_TARGET thrust is thrust, not a climb rate (mavlink.md 3).

        Raises
        ------
        FlightError
            If ArduPilot's GUID_OPTIONS cannot be read or set.
        """
        if self.dialect.name != "ardupilot":
            return
        for name, hz in _ARDUPILOT_STREAMS.items():
            # one at a time: an ACK names only the command id, so two outstanding requests of
            # the same command cannot be told apart (and the MAVLink command protocol forbids it)
            msg_id = getattr(mavutil.mavlink, f"MAVLINK_MSG_ID_{name}")
            h = self.command(
                f"SET_MESSAGE_INTERVAL {name}", mavlink.MAV_CMD_SET_MESSAGE_INTERVAL,
                (msg_id, 1e6 / hz),
            )
            deadline = time.monotonic() + timeout_s
            while not h.done and time.monotonic() < deadline:
                self.poll(0.01)
            if not h.accepted:
                _log.info("ArduPilot did not accept %s at %g Hz (%s); flying with its default "
                          "rate", name, hz, h.describe())
        opts = self.read_param("GUID_OPTIONS", timeout_s)
        if opts is None:
            raise FlightError("ArduPilot did not answer a read of GUID_OPTIONS; refusing to fly "
                              "(without bit 3 the thrust field is a climb rate)")
        iopts = int(round(opts))
        if not iopts & GUID_OPTIONS_THRUST_IS_THRUST:
            _log.info("GUID_OPTIONS %d lacks bit 3 (thrust is thrust): setting %d", iopts,
                      iopts | GUID_OPTIONS_THRUST_IS_THRUST)
            echo = self.set_param_int("GUID_OPTIONS", iopts | GUID_OPTIONS_THRUST_IS_THRUST, timeout_s)
            if echo is None or not int(round(echo)) & GUID_OPTIONS_THRUST_IS_THRUST:
                raise FlightError(
                    f"could not set GUID_OPTIONS bit 3 (value {iopts} -> {echo}); refusing to fly "
                    "(without it the thrust field is a climb rate)"
                )
        self.guid_options = int(round(self._params.get("GUID_OPTIONS", iopts)))
