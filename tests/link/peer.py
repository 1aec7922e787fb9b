"""A small pymavlink vehicle peer on a real loopback UDP socket, for link tests.

It is a test instrument, not a plant: it sends the messages a test scripts and records what it
receives, so a test can assert on bytes that really crossed a socket.
"""

from __future__ import annotations

import os
import socket
import threading
import time

os.environ.setdefault("MAVLINK20", "1")

from pymavlink.dialects.v20 import common as mavlink2  # noqa: E402


class Peer:
    """A MAVLink 2 endpoint bound to 127.0.0.1 on a free port.

    Parameters
    ----------
    sysid, compid : int
        Identity it sends with.
    """

    def __init__(self, sysid: int = 1, compid: int = 1) -> None:
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind(("127.0.0.1", 0))
        self.sock.settimeout(0.02)
        self.port = self.sock.getsockname()[1]
        self.remote: tuple[str, int] | None = None
        self._out = _Writer(self)
        self.mav = mavlink2.MAVLink(self._out, srcSystem=sysid, srcComponent=compid)
        self.rx = mavlink2.MAVLink(None)
        self.rx.robust_parsing = True
        self.received: list = []
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self.on_message = None
        self._thread = threading.Thread(target=self._run, daemon=True)
        self._thread.start()

    def as_other(self, sysid: int, compid: int = 1) -> mavlink2.MAVLink:
        """A MAVLink encoder sending through this socket with another identity."""
        return mavlink2.MAVLink(self._out, srcSystem=sysid, srcComponent=compid)

    def _run(self) -> None:
        while not self._stop.is_set():
            try:
                data, addr = self.sock.recvfrom(65535)
            except (TimeoutError, OSError):
                continue
            self.remote = addr
            try:
                msgs = self.rx.parse_buffer(data) or []
            except Exception:
                continue
            for m in msgs:
                with self._lock:
                    self.received.append((time.monotonic(), m))
                if self.on_message:
                    self.on_message(self, m)

    def of_type(self, kind: str) -> list:
        """Received messages of one type, in order."""
        with self._lock:
            return [m for _, m in self.received if m.get_type() == kind]

    def wait_for(self, kind: str, timeout_s: float = 2.0, count: int = 1) -> list:
        """Wait until ``count`` messages of ``kind`` arrived; return them."""
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            got = self.of_type(kind)
            if len(got) >= count:
                return got
            time.sleep(0.005)
        return self.of_type(kind)

    def close(self) -> None:
        """Stop the receiver thread and close the socket."""
        self._stop.set()
        self._thread.join(1.0)
        self.sock.close()


class _Writer:
    def __init__(self, peer: Peer) -> None:
        self.peer = peer

    def write(self, data: bytes) -> None:
        if self.peer.remote is not None:
            self.peer.sock.sendto(data, self.peer.remote)
