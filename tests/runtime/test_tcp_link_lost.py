"""``fly`` over TCP when the vehicle goes away: a real plant subprocess killed in the air and
while arming. The runtime ends the flight as a lost link at once, with one line, exit code 3,
the metrics table and the summary (before: pymavlink's reconnect path printed "Attempting
reconnect" on every read and ended in ``AttributeError: 'NoneType' object has no attribute
'close'``, exit 1, no table)."""

from __future__ import annotations

import json
import os
import select
import socket
import subprocess
import sys
import threading

import pytest
from pymavlink.dialects.v20 import common as mavlink

from offboard_fxt.runtime.plant_process import PlantProcess, free_port

from .conftest import MISSIONS, socket_kind_tcp, wait_for_phase

pytestmark = [pytest.mark.network, pytest.mark.faults, pytest.mark.timeout(150)]

ENV = dict(os.environ, MPLBACKEND="Agg", PYTHONUNBUFFERED="1")


class ArmWatchingProxy:
    """A TCP relay between the runtime (client) and the plant (server) that calls ``on_arm`` when
    the runtime's COMPONENT_ARM_DISARM(arm) passes, before relaying it."""

    def __init__(self, plant_port: int, on_arm) -> None:
        self.lsock = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
        self.lsock.bind(("127.0.0.1", 0))
        self.lsock.listen(1)
        self.port = self.lsock.getsockname()[1]
        self.plant_port = plant_port
        self.on_arm = on_arm
        self.armed_seen = False
        self._parser = mavlink.MAVLink(None)
        self._parser.robust_parsing = True
        self._stop = False
        self._th = threading.Thread(target=self._run, daemon=True)
        self._th.start()

    def _run(self) -> None:
        client, _ = self.lsock.accept()
        plant = socket.create_connection(("127.0.0.1", self.plant_port))
        peers = {client: plant, plant: client}
        while not self._stop:
            r, _, _ = select.select(list(peers), [], [], 0.2)
            for s in r:
                try:
                    data = s.recv(65536)
                except OSError:
                    data = b""
                if not data:
                    for c in peers:
                        c.close()
                    return
                if s is client and not self.armed_seen:
                    for m in self._parser.parse_buffer(data) or []:
                        if m.get_type() == "COMMAND_LONG" and m.command == 400 and m.param1 == 1.0:
                            self.armed_seen = True
                            self.on_arm()
                try:
                    peers[s].sendall(data)
                except OSError:
                    pass

    def close(self) -> None:
        self._stop = True
        self.lsock.close()


def _fly_tcp(tmp_path, port):
    cmd = [sys.executable, "-m", "offboard_fxt.cli", "fly", f"tcp://127.0.0.1:{port}", "--mission",
           str(MISSIONS / "short_helix.yaml"), "--log", str(tmp_path / "log"), "--quiet"]
    return subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=ENV)


def _assert_clean_lost_link(proc, out: str, err: str, tmp_path, phase: str) -> None:
    assert "Traceback" not in err and "Attempting reconnect" not in out + err, err[-3000:]
    assert proc.returncode == 3, err[-2000:]
    lines = [ln for ln in err.strip().splitlines() if ln.strip()]
    assert len(lines) == 1, err
    assert lines[0].startswith(f"offboard-fxt: error: link lost in {phase}: the vehicle closed the TCP "
                               "connection"), lines[0]
    assert "tracking RMSE after takeoff" in out and "FAILED" in out
    summary = json.loads((tmp_path / "log" / "summary.json").read_text())
    assert not summary["ok"] and summary["final_phase"] == "failed"
    assert "closed the TCP connection" in summary["error"]


def test_plant_killed_in_the_air_over_tcp_ends_as_a_lost_link_with_the_table(tmp_path):
    # GIVEN fly over TCP to a plant (ArduPilot SITL style tcpin) at x2, tracking the helix
    port = free_port(socket_kind_tcp())
    plant = PlantProcess(f"tcpin:127.0.0.1:{port}", ["--speed", "2", "--quiet"], log_file=tmp_path / "plant.log")
    with plant:
        proc = _fly_tcp(tmp_path, port)
        try:
            wait_for_phase(tmp_path / "log" / "flight.csv", "tracking", 90, proc)
            # WHEN the vehicle goes away (the plant process killed outright)
            plant.proc.kill()
            out, err = proc.communicate(timeout=60)
        finally:
            if proc.poll() is None:
                proc.kill()
    # THEN one line naming the lost link in tracking, exit 3, the table and the summary kept
    _assert_clean_lost_link(proc, out, err, tmp_path, "tracking")


def test_plant_killed_while_arming_over_tcp_ends_as_a_lost_link_with_the_table(tmp_path):
    # GIVEN fly over TCP to a plant, through a relay that kills the plant when the ARM passes
    port = free_port(socket_kind_tcp())
    plant = PlantProcess(f"tcpin:127.0.0.1:{port}", ["--speed", "2", "--quiet"], log_file=tmp_path / "plant.log")
    with plant:
        proxy = ArmWatchingProxy(port, on_arm=lambda: plant.proc.kill())
        try:
            proc = _fly_tcp(tmp_path, proxy.port)
            out, err = proc.communicate(timeout=90)
        finally:
            proxy.close()
    # THEN the ARM was seen, and the flight ends in arming as a lost link, cleanly
    assert proxy.armed_seen, err[-2000:]
    _assert_clean_lost_link(proc, out, err, tmp_path, "arming")
