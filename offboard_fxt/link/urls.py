"""Connection URLs in both the pymavlink and the MAVSDK styles, parsed into one value.

Accepted (mavlink.md section 5):

* pymavlink style: ``udpin:0.0.0.0:14540``, ``udpout:127.0.0.1:14580``, ``udp:host:port`` (= udpin),
  ``tcp:127.0.0.1:5760``, ``tcpin:0.0.0.0:5760``, ``/dev/ttyUSB0:921600``, ``/dev/ttyACM0``,
  ``COM3:57600``;
* MAVSDK style: ``udpin://0.0.0.0:14540``, ``udpout://127.0.0.1:14580``, ``udp://:14540``,
  ``tcp://127.0.0.1:5760``, ``tcpout://...``, ``tcpin://...``, ``serial:///dev/ttyACM0:57600``,
  ``serial_flowcontrol:///dev/ttyUSB0:921600``.
"""

from __future__ import annotations

import re
from dataclasses import dataclass

from offboard_fxt.errors import UserError

DEFAULT_BAUD = 57600
"""Serial baud rate when the URL gives none (the usual telemetry-radio rate)."""

_KINDS = ("udpin", "udpout", "tcpout", "tcpin", "serial")


@dataclass(frozen=True)
class LinkUrl:
    """A parsed connection address.

    Attributes
    ----------
    kind : str
        ``udpin`` (bind and listen), ``udpout`` (send first), ``tcpout`` (TCP client),
        ``tcpin`` (TCP server) or ``serial``.
    host : str
        Host or bind address (empty for serial).
    port : int
        UDP/TCP port (0 for serial).
    device : str
        Serial device path (empty for sockets).
    baud : int
        Serial baud rate (0 for sockets).
    flow_control : bool
        Serial hardware flow control.
    text : str
        The URL as the user wrote it (for messages).
    """

    kind: str
    host: str = ""
    port: int = 0
    device: str = ""
    baud: int = 0
    flow_control: bool = False
    text: str = ""

    def pymavlink(self) -> str:
        """The device string for ``pymavlink.mavutil.mavlink_connection``."""
        if self.kind == "serial":
            return self.device
        pm = {"udpin": "udpin", "udpout": "udpout", "tcpout": "tcp", "tcpin": "tcpin"}[self.kind]
        return f"{pm}:{self.host}:{self.port}"

    def mavsdk(self) -> str:
        """The connection string for MAVSDK 4.x ``add_any_connection``."""
        if self.kind == "serial":
            scheme = "serial_flowcontrol" if self.flow_control else "serial"
            return f"{scheme}://{self.device}:{self.baud}"
        return f"{self.kind}://{self.host}:{self.port}"


def _port(text: str, value: str) -> int:
    if not value.isdigit() or not 0 < int(value) < 65536:
        raise UserError(f"connection URL {text!r}: port must be 1..65535, got {value!r}")
    return int(value)


def _baud(text: str, value: str) -> int:
    if not value.isdigit() or int(value) <= 0:
        raise UserError(f"connection URL {text!r}: baud rate must be a positive integer, got {value!r}")
    return int(value)


def _host_port(text: str, rest: str, kind: str) -> LinkUrl:
    if ":" not in rest:
        raise UserError(f"connection URL {text!r}: expected HOST:PORT after '{kind}'")
    host, port = rest.rsplit(":", 1)
    host = host.strip("[]")
    if not host:
        # MAVSDK accepts an empty host only in the deprecated udp:// form; binding needs an address
        if kind in ("udpin", "tcpin"):
            host = "0.0.0.0"
        else:
            raise UserError(f"connection URL {text!r}: '{kind}' needs a host to send to")
    if kind in ("udpout", "tcpout") and host == "0.0.0.0":
        raise UserError(f"connection URL {text!r}: cannot send to 0.0.0.0; give the vehicle's address")
    return LinkUrl(kind=kind, host=host, port=_port(text, port), text=text)


def _serial(text: str, rest: str, flow: bool = False) -> LinkUrl:
    device, baud = rest, DEFAULT_BAUD
    tail = rest.rsplit("/", 1)[-1]
    if ":" in tail:
        device, b = rest.rsplit(":", 1)
        baud = _baud(text, b)
    if not device or device.endswith("/"):
        raise UserError(f"connection URL {text!r}: expected DEVICE[:BAUD]")
    return LinkUrl(kind="serial", device=device, baud=baud, flow_control=flow, text=text)


def parse_url(text: str) -> LinkUrl:
    """Parse a connection URL in the pymavlink or the MAVSDK style.

    Parameters
    ----------
    text : str
        The URL (see the module docstring for the accepted forms).

    Returns
    -------
    LinkUrl

    Raises
    ------
    UserError
        If the URL is not understood (one line naming the URL and what was expected).
    """
    if not isinstance(text, str) or not text.strip():
        raise UserError("connection URL is empty; expected e.g. udpin://0.0.0.0:14540")
    t = text.strip()
    m = re.fullmatch(r"([a-z_]+)://(.*)", t)
    if m:
        scheme, rest = m.group(1), m.group(2)
        if scheme in ("serial", "serial_flowcontrol"):
            return _serial(t, rest, flow=scheme == "serial_flowcontrol")
        mapped = {"udp": "udpin", "tcp": "tcpout"}.get(scheme, scheme)
        if mapped not in _KINDS:
            raise UserError(
                f"connection URL {t!r}: unknown scheme {scheme!r}; expected one of "
                "udpin, udpout, tcp, tcpout, tcpin, serial"
            )
        return _host_port(t, rest, mapped)
    if t.startswith("/") or re.match(r"(?i)com\d+", t):
        return _serial(t, t)
    m = re.fullmatch(r"([a-z]+):(.*)", t)
    if m and m.group(1) in ("udpin", "udpout", "udp", "tcp", "tcpin"):
        mapped = {"udp": "udpin", "tcp": "tcpout"}.get(m.group(1), m.group(1))
        return _host_port(t, m.group(2), mapped)
    if re.fullmatch(r"[\w.\-]+:\d+", t):  # bare host:port is pymavlink's legacy udpin
        return _host_port(t, t, "udpin")
    raise UserError(
        f"connection URL {t!r} not understood; expected e.g. udpin://0.0.0.0:14540, "
        "udpout://127.0.0.1:14580, tcp://127.0.0.1:5760 or serial:///dev/ttyACM0:57600"
    )


def resolve_host(url: LinkUrl) -> None:
    """Check that the host of a UDP or TCP URL resolves to an address (a name service lookup).

    A host that does not resolve would otherwise leave a ``udpout`` link sending nowhere and the
    flight ending as "no heartbeat"; this names the cause instead.

    Raises
    ------
    UserError
        ``cannot resolve host 'NAME' of URL (reason)``.
    """
    import socket

    if url.kind == "serial" or not url.host:
        return
    try:
        socket.getaddrinfo(url.host, url.port, type=socket.SOCK_DGRAM
                           if url.kind.startswith("udp") else socket.SOCK_STREAM)
    except (socket.gaierror, UnicodeError) as exc:
        reason = exc.strerror if isinstance(exc, socket.gaierror) and exc.strerror else str(exc)
        raise UserError(f"cannot resolve host {url.host!r} of {url.text or url.pymavlink()} "
                        f"({reason}): check the name, or give an IP address") from None
