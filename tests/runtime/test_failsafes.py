"""Failsafes end to end: plant outage -> hold, geofence -> hold then land, offboard refused,
Ctrl-C -> land. Real plant subprocesses (or a scripted peer) over real sockets."""

import csv
import importlib.util
import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

from offboard_fxt.errors import FlightError
from offboard_fxt.link.dialects import px4_custom_mode
from offboard_fxt.link.pymavlink_link import PymavlinkLink
from offboard_fxt.mission.loader import load_mission
from offboard_fxt.runtime.flight import Flight
from offboard_fxt.runtime.flightlog import read_log
from offboard_fxt.runtime.plan import plan_from_mission
from offboard_fxt.runtime.plant_process import PlantProcess, free_port

from .conftest import MISSIONS

pytestmark = [pytest.mark.network, pytest.mark.faults, pytest.mark.timeout(180)]

_spec = importlib.util.spec_from_file_location("link_peer", Path(__file__).parents[1] / "link" / "peer.py")
_peer_mod = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(_peer_mod)
Peer = _peer_mod.Peer


def _truth(path: Path) -> list[dict]:
    with path.open() as f:
        return list(csv.DictReader(f))


def test_plant_outage_of_2s_stops_the_stream_and_commands_hold(fly_plant, tmp_path):
    # GIVEN a hover mission whose fault action is hold, and a 2 s blackout at plant time 13 s
    # (the vehicle is hovering by then: ready 4.5 s + 1 s stream + arming + 4.7 s take-off to 1.5 m)
    summary, err = fly_plant("hold_on_fault.yaml",
                             plant_args=["--outage", "13:2", "--log", str(tmp_path / "plant")])
    # THEN the runtime ended on a telemetry-age fault, having commanded HOLD, without crashing
    assert err is not None and "telemetry" in err and "HOLD" in err, err
    assert summary["fault"]["kind"] == "stale"
    phases = [p["phase"] for p in summary["phases"]]
    assert phases[-2:] == ["hold", "failed"]
    # AND the log is intact and readable
    cfg, cols = read_log(tmp_path / "log")
    assert cols["t_s"].size > 100 and cfg["mission"] == "hover_hold_on_fault"
    # AND the plant's ground truth shows it holding in the air in HOLD (or PX4's POSCTL failsafe),
    # armed, after the outage, and no setpoint arrived later than the blackout start + 0.5 s
    truth = _truth(tmp_path / "plant" / "truth.csv")
    after = [r for r in truth if float(r["t_s"]) > 16.0]
    assert after and after[-1]["mode"] in ("HOLD", "POSCTL") and after[-1]["armed"] in ("1", "True")
    assert -float(after[-1]["z_ned_m"]) > 0.5  # still up: it hovered at 1.5 m; PX4 holds the last setpoint 1 s, then POSCTL
    sps = _truth(tmp_path / "plant" / "setpoints.csv")
    assert max(float(r["t_s"]) for r in sps if r["msg"] == "SET_ATTITUDE_TARGET") < 13.5


def test_geofence_breach_holds_then_lands(fly_plant):
    # GIVEN a mission that flies 2 m east through a 1 m fence (loaded without the path check)
    summary, err = fly_plant("fence_breach.yaml", check_limits=False)
    # THEN the supervisor stopped the controller at the fence, held, then landed and disarmed
    assert err is not None and "geofence" in err and "landed and disarmed" in err, err
    phases = [p["phase"] for p in summary["phases"]]
    assert "hold" in phases and phases[phases.index("hold") + 1] == "autoland"
    assert summary["fault"]["kind"] == "geofence"


class RefusingPx4(threading.Thread):
    """A scripted PX4-like peer that is ready to arm but refuses OFFBOARD like PX4's commander
    (first ACK ACCEPTED from the receiver, second TEMPORARILY_REJECTED), with a STATUSTEXT."""

    def __init__(self, peer):
        super().__init__(daemon=True)
        self.peer = peer
        self.stop = threading.Event()
        peer.on_message = self.on_message

    def on_message(self, p, m):
        if m.get_type() == "COMMAND_LONG":
            if m.command == 176:
                p.mav.command_ack_send(176, 0)
                p.mav.statustext_send(4, b"Switching to Offboard is currently not available")
                p.mav.command_ack_send(176, 1)
            else:
                p.mav.command_ack_send(m.command, 0)

    def run(self):
        k = 0
        bits = 0x10000000
        while not self.stop.is_set():
            if self.peer.remote is None:
                time.sleep(0.01)
                continue
            if k % 25 == 0:
                self.peer.mav.heartbeat_send(2, 12, 29, px4_custom_mode(4, 3), 3)
                self.peer.mav.sys_status_send(bits, bits, bits, 0, 12000, -1, 100, 0, 0, 0, 0, 0, 0)
            self.peer.mav.attitude_quaternion_send(k * 20, 1, 0, 0, 0, 0, 0, 0)
            self.peer.mav.local_position_ned_send(k * 20 + 1, 0, 0, 0, 0, 0, 0)
            k += 1
            time.sleep(0.02)


def test_offboard_refused_gives_a_clear_error_and_never_arms(tmp_path):
    # GIVEN a vehicle that refuses OFFBOARD
    peer = Peer()
    vehicle = RefusingPx4(peer)
    vehicle.start()
    plan = plan_from_mission(load_mission(str(MISSIONS / "hop.yaml")))
    flight = Flight(PymavlinkLink(f"udpout://127.0.0.1:{peer.port}"), plan, tmp_path / "log")
    # WHEN flying / THEN the error names the refusal, the vehicle's reason, and says not armed
    with pytest.raises(FlightError) as ei:
        flight.run()
    vehicle.stop.set()
    msg = str(ei.value)
    assert "refused OFFBOARD" in msg and "TEMPORARILY_REJECTED" in msg and "not armed" in msg
    assert "currently not available" in msg
    # AND no ARM command was ever sent, but the proof-of-life stream was (>= 1 s at 50 Hz)
    assert not [m for m in peer.of_type("COMMAND_LONG") if m.command == 400]
    assert len(peer.of_type("SET_ATTITUDE_TARGET")) >= 45
    peer.close()


def test_ctrl_c_in_flight_lands_the_vehicle(tmp_path):
    # GIVEN `offboard-fxt fly` flying a hover mission against a plant at 5x
    port, plant_port = free_port(), free_port()
    log = tmp_path / "log"
    with PlantProcess(f"udp:{plant_port}:127.0.0.1:{port}", ["--speed", "5", "--quiet"],
                      log_file=tmp_path / "plant.log"):
        proc = subprocess.Popen(
            [sys.executable, "-m", "offboard_fxt.cli", "fly", f"udpin://127.0.0.1:{port}",
             "--mission", str(MISSIONS / "hold_on_fault.yaml"), "--log", str(log), "--quiet"],
            stdout=subprocess.PIPE, stderr=subprocess.PIPE, env=dict(os.environ, MPLBACKEND="Agg"))
        # WHEN it is hovering (the log shows the hold segment), Ctrl-C (SIGINT) is sent once
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline:
            if (log / "flight.csv").exists() and ",tracking," in (log / "flight.csv").read_text():
                break
            time.sleep(0.2)
        proc.send_signal(signal.SIGINT)
        out, errout = proc.communicate(timeout=90)
    # THEN the runtime lands and disarms the vehicle, and reports the flight as interrupted:
    # exit code 130 (the shell's for SIGINT), result "interrupted" in the summary
    import json

    summary = json.loads((log / "summary.json").read_text())
    reasons = [p["reason"] for p in summary["phases"]]
    assert "interrupted: landing" in reasons, (reasons, errout.decode())
    assert summary["phases"][-1]["reason"] == "interrupted by SIGINT: landed and disarmed"
    assert summary["result"] == "interrupted" and proc.returncode == 130
