"""Fly missions against real ``sitl-plant`` subprocesses over real sockets and pseudo-terminals."""

from __future__ import annotations

import os
import pty
import subprocess
import sys
import tty
from pathlib import Path

import pytest

from offboard_fxt.errors import FlightError
from offboard_fxt.link.pymavlink_link import PymavlinkLink
from offboard_fxt.mission.loader import load_mission
from offboard_fxt.runtime.flight import Flight
from offboard_fxt.runtime.plan import plan_from_mission
from offboard_fxt.runtime.plant_process import PlantProcess, free_port

MISSIONS = Path(__file__).parent / "missions"


_BRIDGE = """
import os, select, sys
m1, m2 = int(sys.argv[1]), int(sys.argv[2])
peer = {m1: m2, m2: m1}
while True:
    r, _, _ = select.select([m1, m2], [], [], 1.0)
    for fd in r:
        try:
            os.write(peer[fd], os.read(fd, 65536))
        except OSError:
            pass
"""


class PtyBridge:
    """Two pseudo-terminals joined back to back (like ``socat pty pty``): the plant opens one
    slave, the runtime the other; a child process copies bytes between the masters (a thread
    would compete with the runtime for the interpreter lock and add latency)."""

    def __init__(self) -> None:
        self.m1, s1 = pty.openpty()
        self.m2, s2 = pty.openpty()
        for fd in (s1, s2):
            tty.setraw(fd)
        self.path1, self.path2 = os.ttyname(s1), os.ttyname(s2)
        self._slaves = (s1, s2)
        self.proc = subprocess.Popen([sys.executable, "-c", _BRIDGE, str(self.m1), str(self.m2)],
                                     pass_fds=(self.m1, self.m2))

    def close(self) -> None:
        self.proc.kill()
        self.proc.wait(5)
        for fd in (self.m1, self.m2, *self._slaves):
            try:
                os.close(fd)
            except OSError:
                pass


def fly(tmp_path: Path, mission: str = "short_helix.yaml", *, plant_args=(), transport: str = "udp",
        backend: str = "pymavlink", check_limits: bool = True, speed: float = 5.0,
        signing_key: bytes | None = None):
    """Start a plant, fly ``mission`` with the runtime, stop the plant.

    Returns
    -------
    summary : dict
    error : str or None
        The FlightError message, if the flight ended in one.
    """
    plan = plan_from_mission(load_mission(str(MISSIONS / mission), check_limits=check_limits))
    bridge = None
    if transport == "udp":
        port, plant_port = free_port(), free_port()
        plant_url, url = f"udp:{plant_port}:127.0.0.1:{port}", f"udpin://127.0.0.1:{port}"
    elif transport == "tcp":
        port = free_port(socket_kind_tcp())
        plant_url, url = f"tcpin:127.0.0.1:{port}", f"tcp://127.0.0.1:{port}"
    elif transport == "serial":
        bridge = PtyBridge()
        plant_url, url = f"{bridge.path1}:921600", f"serial://{bridge.path2}:921600"
    else:
        raise ValueError(transport)
    args = ["--speed", str(speed), "--quiet", *plant_args]
    try:
        with PlantProcess(plant_url, args, log_file=tmp_path / "plant.log"):
            if backend == "mavsdk":
                from offboard_fxt.link.mavsdk_link import MavsdkLink

                link = MavsdkLink(url)
            else:
                link = PymavlinkLink(url, signing_key=signing_key)
            flight = Flight(link, plan, tmp_path / "log")
            err = None
            try:
                summary = flight.run()
            except FlightError as exc:
                err = str(exc)
                summary = flight.summary()
    finally:
        if bridge is not None:
            bridge.close()
    return summary, err


def wait_for_phase(csv_path: Path, phase: str, timeout_s: float, proc) -> None:
    """Until the flight log at ``csv_path`` (flushed every 50 ticks) has a row in ``phase``, while
    the flying subprocess ``proc`` runs."""
    import time

    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if proc.poll() is not None:
            raise AssertionError(f"the flight ended early: {proc.communicate()[1][-2000:]}")
        try:
            if f",{phase}," in csv_path.read_text():
                return
        except OSError:
            pass
        time.sleep(0.1)
    raise AssertionError(f"{csv_path}: no {phase} row within {timeout_s} s")


def socket_kind_tcp():
    import socket

    return socket.SOCK_STREAM


@pytest.fixture
def fly_plant(tmp_path):
    def run(*args, **kw):
        return fly(tmp_path, *args, **kw)

    return run
