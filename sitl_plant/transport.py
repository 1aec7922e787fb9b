"""Byte transports of the plant's MAVLink link: UDP (PX4 SITL style, udpin, udpout), TCP
server and serial devices (a pseudo-terminal works), chosen by a URL.

URLs (``--mavlink``):

* ``udpin:HOST:PORT``: bind, stay silent until a peer sends, then reply to the last sender;
* ``udpout:HOST:PORT``: send to HOST:PORT from an ephemeral port, accept replies;
* ``udp:LOCAL_PORT:REMOTE_HOST:REMOTE_PORT`` (the default, PX4 SITL style): bind LOCAL_PORT
  on loopback only (listening on other interfaces is an explicit ``udpin:0.0.0.0:PORT``), send
  to the remote until a peer answers, then reply to that peer;
* ``tcpin:HOST:PORT``: TCP server (ArduPilot SITL style), every connected client gets all output;
* ``/dev/ttyX:BAUD`` or ``serial:/dev/ttyX:BAUD``: serial device in raw mode.
"""

from __future__ import annotations

import logging
import os
import socket
from dataclasses import dataclass

from offboard_fxt.errors import UserError
from offboard_fxt.ports import bind_error, bind_udp

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class LinkUrl:
    """Parsed ``--mavlink`` URL."""

    kind: str  # "px4udp", "udpin", "udpout", "tcpin", "serial"
    host: str = ""
    port: int = 0
    remote_host: str = ""
    remote_port: int = 0
    device: str = ""
    baud: int = 0

    def __str__(self) -> str:
        if self.kind == "px4udp":
            return f"udp:{self.port}->{self.remote_host}:{self.remote_port}"
        if self.kind == "serial":
            return f"serial:{self.device}:{self.baud}"
        return f"{self.kind}:{self.host}:{self.port}"


def _port(text: str, url: str) -> int:
    try:
        p = int(text)
    except ValueError:
        p = -1
    if not 0 < p < 65536:
        raise UserError(f"--mavlink {url!r}: bad port {text!r} (expected 1..65535)")
    return p


def parse_url(url: str) -> LinkUrl:
    """Parse a link URL (see the module docstring).

    Raises
    ------
    UserError
        One line naming the bad URL.
    """
    u = url.strip()
    if u.startswith("serial:"):
        u = u[len("serial:"):]
        if u.startswith("//"):
            u = u[2:]
    if u.startswith("/") or u.upper().startswith("COM"):
        dev, _, baud = u.rpartition(":")
        if not dev:
            dev, baud = u, "115200"
        try:
            b = int(baud)
        except ValueError:
            raise UserError(f"--mavlink {url!r}: bad baud rate {baud!r}") from None
        return LinkUrl("serial", device=dev, baud=b)
    scheme, _, rest = u.partition(":")
    if scheme in ("udpin", "udpout", "tcpin"):
        if rest.startswith("//"):
            rest = rest[2:]
        host, _, port = rest.rpartition(":")
        if not host:
            raise UserError(f"--mavlink {url!r}: expected {scheme}:HOST:PORT")
        return LinkUrl(scheme, host=host, port=_port(port, url))
    if scheme == "udp":
        parts = rest.split(":")
        if len(parts) == 3:
            return LinkUrl("px4udp", host="127.0.0.1", port=_port(parts[0], url),
                           remote_host=parts[1], remote_port=_port(parts[2], url))
        raise UserError(f"--mavlink {url!r}: expected udp:LOCAL_PORT:REMOTE_HOST:REMOTE_PORT")
    raise UserError(
        f"--mavlink {url!r}: unknown link (expected udpin:, udpout:, udp:, tcpin: or a serial device)"
    )


class Transport:
    """Common interface: selectable objects, reads, one send to the current peer(s)."""

    def selectables(self) -> list:
        """Objects to wait on with ``select``."""
        raise NotImplementedError

    def read(self, obj) -> list[bytes]:
        """Read what is available on ``obj`` (one of :meth:`selectables`)."""
        raise NotImplementedError

    def send(self, data: bytes) -> bool:
        """Send to the peer(s); False when there is nobody to send to or the send failed."""
        raise NotImplementedError

    def peer(self) -> str | None:
        """Description of the current peer, None before one is known."""
        raise NotImplementedError

    def close(self) -> None:
        """Release the OS resources."""


class UdpTransport(Transport):
    """UDP socket bound to ``bind``; replies go to the last sender, or to ``default_remote``."""

    def __init__(self, bind: tuple[str, int], default_remote: tuple[str, int] | None = None) -> None:
        # the port alone (no SO_REUSEADDR): a second plant or runtime on it is refused, naming
        # the holder, instead of sharing the datagrams
        self.sock = bind_udp(bind[0], bind[1], rcvbuf=1 << 20)
        self.remote = default_remote
        self.heard = False

    @property
    def local_port(self) -> int:
        """Bound local port."""
        return self.sock.getsockname()[1]

    def selectables(self) -> list:
        return [self.sock]

    def read(self, obj) -> list[bytes]:
        out = []
        while True:
            try:
                data, addr = self.sock.recvfrom(65535)
            except (BlockingIOError, InterruptedError):
                break
            except ConnectionRefusedError:
                continue  # ICMP port unreachable from an earlier send: nobody listens yet
            if addr != self.remote or not self.heard:
                log.info("UDP peer %s:%d", addr[0], addr[1])
            self.remote = addr
            self.heard = True
            out.append(data)
        return out

    def send(self, data: bytes) -> bool:
        if self.remote is None:
            return False
        try:
            self.sock.sendto(data, self.remote)
            return True
        except OSError:
            return False

    def peer(self) -> str | None:
        return f"{self.remote[0]}:{self.remote[1]}" if self.heard and self.remote else None

    def close(self) -> None:
        self.sock.close()


class TcpServerTransport(Transport):
    """TCP server; every client receives all output, input from all clients is merged."""

    def __init__(self, bind: tuple[str, int]) -> None:
        self.lsock = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
        # SO_REUSEADDR on TCP only skips TIME_WAIT: Linux still refuses a second listener
        self.lsock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        try:
            self.lsock.bind(bind)
        except OSError as exc:
            self.lsock.close()
            raise bind_error(exc, "tcp", bind[0], bind[1]) from None
        self.lsock.listen(4)
        self.lsock.setblocking(False)
        self.clients: list[socket.socket] = []

    def selectables(self) -> list:
        return [self.lsock, *self.clients]

    def read(self, obj) -> list[bytes]:
        if obj is self.lsock:
            try:
                c, _ = self.lsock.accept()
            except OSError:
                return []
            c.setblocking(False)
            c.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
            self.clients.append(c)
            log.info("TCP client %s connected", c.getpeername()[:2])
            return []
        try:
            data = obj.recv(65536)
        except (BlockingIOError, InterruptedError):
            return []
        except OSError:
            data = b""
        if not data:
            self._drop(obj)
            return []
        return [data]

    def _drop(self, c) -> None:
        log.info("TCP client dropped")
        if c in self.clients:
            self.clients.remove(c)
        c.close()

    def send(self, data: bytes) -> bool:
        ok = False
        for c in list(self.clients):
            try:
                c.sendall(data)
                ok = True
            except BlockingIOError:
                pass  # client not reading: drop this packet for it, as a radio would
            except OSError:
                self._drop(c)
        return ok

    def peer(self) -> str | None:
        if not self.clients:
            return None
        try:
            h, p = self.clients[0].getpeername()[:2]
            return f"tcp {h}:{p}"
        except OSError:
            return "tcp"

    def close(self) -> None:
        for c in self.clients:
            c.close()
        self.lsock.close()


class SerialTransport(Transport):
    """A serial device (or pseudo-terminal) in raw mode."""

    def __init__(self, device: str, baud: int) -> None:
        import termios
        import tty

        try:
            self.fd = os.open(device, os.O_RDWR | os.O_NOCTTY | os.O_NONBLOCK)
        except OSError as exc:
            raise UserError(f"cannot open serial device {device}: {exc.strerror}") from None
        try:
            tty.setraw(self.fd)
            attrs = termios.tcgetattr(self.fd)
            speed = getattr(termios, f"B{baud}", None)
            if speed is not None:
                attrs[4] = attrs[5] = speed
            termios.tcsetattr(self.fd, termios.TCSANOW, attrs)
        except termios.error:
            pass  # not a tty (e.g. a FIFO): raw bytes still work
        self.device = device
        self.got_data = False

    def selectables(self) -> list:
        return [self.fd]

    def read(self, obj) -> list[bytes]:
        try:
            data = os.read(self.fd, 65536)
        except (BlockingIOError, InterruptedError):
            return []
        except OSError:
            return []
        if data:
            self.got_data = True
        return [data] if data else []

    def send(self, data: bytes) -> bool:
        try:
            os.write(self.fd, data)
            return True
        except OSError:
            return False  # nobody on the other end of the pty yet, or buffer full

    def peer(self) -> str | None:
        return self.device if self.got_data else None

    def close(self) -> None:
        os.close(self.fd)


def open_transport(url: LinkUrl) -> Transport:
    """Open the transport described by ``url``."""
    if url.kind == "px4udp":
        return UdpTransport((url.host, url.port), (url.remote_host, url.remote_port))
    if url.kind == "udpin":
        return UdpTransport((url.host, url.port), None)
    if url.kind == "udpout":
        t = UdpTransport(("0.0.0.0", 0), (url.host, url.port))
        t.heard = True  # the destination is known from the start
        return t
    if url.kind == "tcpin":
        return TcpServerTransport((url.host, url.port))
    if url.kind == "serial":
        return SerialTransport(url.device, url.baud)
    raise UserError(f"unsupported link {url}")
