"""A bare pymavlink peer of a plant subprocess, for the security and hostile-input tests."""

from __future__ import annotations

import os
import time
from pathlib import Path

os.environ.setdefault("MAVLINK20", "1")

from pymavlink import mavutil  # noqa: E402

from offboard_fxt.runtime.plant_process import PlantProcess, free_port  # noqa: E402

from .harness import read_setpoints  # noqa: E402


class PlantPeer:
    """A plant subprocess (``--log``) and a pymavlink connection it talks to.

    Parameters
    ----------
    tmp_path : Path
        Working directory (plant log in ``plant/``).
    plant_args : list of str
        Extra plant arguments.
    """

    def __init__(self, tmp_path: Path, plant_args=(), source_system: int = 255):
        self.port, self.plant_port = free_port(), free_port()
        self.log_dir = tmp_path / "plant"
        self.plant = PlantProcess(f"udp:{self.plant_port}:127.0.0.1:{self.port}",
                                  ["--speed", "2", "--quiet", "--ready-after", "0.5", "--log",
                                   str(self.log_dir), *plant_args], log_file=tmp_path / "plant.out")
        self.conn = None
        self.source_system = source_system

    def __enter__(self) -> PlantPeer:
        self.plant.start()
        self.conn = mavutil.mavlink_connection(f"udpin:127.0.0.1:{self.port}",
                                               source_system=self.source_system, source_component=190)
        hb = self.conn.wait_heartbeat(timeout=10)
        assert hb is not None, "no heartbeat from the plant"
        return self

    def __exit__(self, *exc) -> None:
        self.conn.close()
        self.plant.stop()

    def heartbeat(self, timeout_s: float = 3.0):
        """The next plant HEARTBEAT (after draining what is queued)."""
        deadline = time.monotonic() + timeout_s
        last = None
        while time.monotonic() < deadline:
            m = self.conn.recv_match(type="HEARTBEAT", blocking=True, timeout=0.2)
            if m is not None and m.get_srcSystem() == 1:
                last = m
                # drain: the newest heartbeat counts
                while True:
                    n = self.conn.recv_match(type="HEARTBEAT", blocking=False)
                    if n is None:
                        break
                    if n.get_srcSystem() == 1:
                        last = n
                return last
        return last

    def armed(self) -> bool:
        return bool(self.heartbeat().base_mode & 128)

    def alive(self) -> bool:
        return self.plant.proc.poll() is None

    def setpoints(self) -> list[dict]:
        return read_setpoints(self.log_dir)

    def arm_cmd(self, target_system: int = 1):
        return self.conn.mav.command_long_encode(target_system, 1, 400, 0, 1, 0, 0, 0, 0, 0, 0)

    def setpoint_msg(self, thrust: float, target_system: int = 1):
        return self.conn.mav.set_attitude_target_encode(0, target_system, 1, 7, [1, 0, 0, 0], 0, 0, 0, thrust)

    def send_packed(self, msg) -> bytes:
        buf = bytes(msg.pack(self.conn.mav))
        self.conn.write(buf)
        return buf


def wait_ready(peer: PlantPeer, timeout_s: float = 10.0) -> None:
    """Wait until the plant's estimate is valid (SYS_STATUS prearm bit)."""
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        m = peer.conn.recv_match(type="SYS_STATUS", blocking=True, timeout=0.5)
        if m is not None and m.onboard_control_sensors_health & 0x10000000:
            return
    raise AssertionError("plant never ready")
