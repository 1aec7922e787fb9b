"""Fixtures: sitl-plant as a real subprocess on loopback, a pymavlink client."""

from __future__ import annotations

import os
import socket
import subprocess
import sys
import time

os.environ.setdefault("MAVLINK20", "1")

import pytest  # noqa: E402
from pymavlink import mavutil  # noqa: E402


def free_udp_port() -> int:
    """A UDP port nobody uses right now on 127.0.0.1."""
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def free_tcp_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class Plant:
    """A running ``sitl-plant`` subprocess and a pymavlink client on its offboard port."""

    def __init__(self, *args: str, speed: float = 5.0, ready_after: float = 0.0, client=True):
        self.local_port = free_udp_port()
        self.remote_port = free_udp_port()
        self.speed = speed
        cmd = [sys.executable, "-m", "sitl_plant.cli", "--quiet", "--speed", str(speed),
               "--ready-after", str(ready_after), *args]
        if not any(a.startswith("--mavlink") for a in args):
            cmd += ["--port", str(self.local_port), "--remote-port", str(self.remote_port)]
        self.conn = None
        if client:
            self.conn = mavutil.mavlink_connection(
                f"udpin:127.0.0.1:{self.remote_port}", source_system=255, source_component=190
            )
        self.proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)

    def wait_heartbeat(self, timeout: float = 20.0):
        """First HEARTBEAT, then wait until the plant has booted (streams flow: ATTITUDE)."""
        hb = self.conn.wait_heartbeat(timeout=timeout)
        assert hb is not None, "no HEARTBEAT from the plant"
        self.conn.target_system, self.conn.target_component = 1, 1
        assert self.recv("ATTITUDE", timeout) is not None, "the plant sent HEARTBEAT but never booted"
        return hb

    def recv(self, types, timeout: float = 2.0, cond=None):
        """Next message of ``types`` (satisfying ``cond``) within ``timeout`` wall seconds."""
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            m = self.conn.recv_match(type=types, blocking=True, timeout=max(0.0, end - time.monotonic()))
            if m is not None and (cond is None or cond(m)):
                return m
        return None

    def drain(self) -> None:
        """Discard what is already buffered, so the next recv is fresh."""
        while self.conn.recv_match(blocking=False) is not None:
            pass

    def acks(self, command: int, n: int = 1, timeout: float = 2.0):
        out = []
        end = time.monotonic() + timeout
        while len(out) < n and time.monotonic() < end:
            m = self.recv("COMMAND_ACK", max(0.0, end - time.monotonic()), lambda m: m.command == command)
            if m is not None:
                out.append(m)
        return out

    def command(self, command: int, *params: float, target_system: int = 1):
        p = list(params) + [0.0] * (7 - len(params))
        self.conn.mav.command_long_send(target_system, 1, command, 0, *p)

    def close(self):
        if self.proc.poll() is None:
            self.proc.terminate()
            try:
                self.proc.wait(5)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()
        if self.conn is not None:
            self.conn.close()


@pytest.fixture
def plant_factory():
    plants = []

    def make(*args, **kw) -> Plant:
        p = Plant(*args, **kw)
        plants.append(p)
        return p

    yield make
    for p in plants:
        p.close()
