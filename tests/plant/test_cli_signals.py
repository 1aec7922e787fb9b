"""The plant stops on SIGINT even when it was started with SIGINT ignored (what a background
job of a non-interactive shell inherits), since its parent's PlantProcess.stop sends SIGINT
first and would otherwise wait its 5 s timeout before SIGTERM."""

from __future__ import annotations

import signal
import subprocess
import sys
import time

import pytest

from .conftest import free_udp_port

pytestmark = pytest.mark.network


def test_plant_started_with_sigint_ignored_still_stops_on_sigint():
    # GIVEN a plant whose parent ignored SIGINT, running (its status line printed)
    cmd = [sys.executable, "-m", "sitl_plant.cli", "--port", str(free_udp_port()),
           "--remote-port", str(free_udp_port()), "--log-level", "info", "--quiet"]
    p = subprocess.Popen(cmd, stderr=subprocess.PIPE, text=True,
                         preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_IGN))
    try:
        # the kernels-ready line: past boot, in the serving loop
        deadline = time.monotonic() + 60
        line = ""
        while time.monotonic() < deadline and "kernels ready" not in line:
            line = p.stderr.readline()
        assert "kernels ready" in line
        # WHEN SIGINT is sent THEN it exits within 2 s (one loop iteration is <= 50 ms)
        p.send_signal(signal.SIGINT)
        assert p.wait(2.0) == 0
    finally:
        if p.poll() is None:
            p.kill()
            p.wait(5)
