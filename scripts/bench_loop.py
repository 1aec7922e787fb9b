"""Benchmarks of the offboard loop (one JSON line per result on stdout).

1. ``compute``: state arrival -> setpoint sent, isolated: a real LOCAL_POSITION_NED datagram is
   received on a loopback UDP socket, decoded, the controller runs, the setpoint is encoded,
   checked and sent back over UDP; p50/p99 over many iterations (target p99 < 1 ms).
2. ``tracking``: the mission flown over MAVLink against ``sitl-plant`` at ``--speed`` (default 1)
   versus the same mission in-process on the same plant model (no sockets); RMSE ratio (target
   <= 1.3), and again with 20 ms latency + 2 % loss (target <= 2). Each flight also reports the
   in-flight compute p50/p99.

Usage::

    python scripts/bench_loop.py                       # everything, paper_helix at speed 1
    python scripts/bench_loop.py --only compute
    python scripts/bench_loop.py --mission tests/runtime/missions/short_helix.yaml --speed 2
"""

from __future__ import annotations

import argparse
import json
import os
import socket
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

os.environ.setdefault("MAVLINK20", "1")
os.environ.setdefault("MPLBACKEND", "Agg")

from pymavlink.dialects.v20 import common as mavlink2  # noqa: E402

from offboard_fxt.errors import FlightError  # noqa: E402
from offboard_fxt.flights.mission import fly_in_process  # noqa: E402
from offboard_fxt.link.dialects import PX4  # noqa: E402
from offboard_fxt.link.pymavlink_link import PymavlinkLink  # noqa: E402
from offboard_fxt.link.setpoint import encode_step_output  # noqa: E402
from offboard_fxt.link.telemetry import Telemetry  # noqa: E402
from offboard_fxt.mission.loader import load_mission  # noqa: E402
from offboard_fxt.runtime.flight import Flight  # noqa: E402
from offboard_fxt.runtime.plan import plan_from_mission  # noqa: E402
from offboard_fxt.runtime.plant_process import PlantProcess, free_port  # noqa: E402
from offboard_fxt.runtime.supervisor import Supervisor  # noqa: E402
from offboard_fxt.types import Reference  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]


def emit(record: dict) -> None:
    """Print one JSON line."""
    print(json.dumps(record, default=float), flush=True)


def bench_compute(plan, n: int = 3000) -> dict:
    """Isolated state -> setpoint path over real loopback UDP sockets."""
    rx = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    rx.bind(("127.0.0.1", 0))
    tx = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    tx.bind(("127.0.0.1", 0))
    tx.connect(rx.getsockname())
    rx.connect(tx.getsockname())

    class _W:
        def __init__(self, s):
            self.s = s

        def write(self, b):
            self.s.send(b)

    vehicle = mavlink2.MAVLink(_W(tx), srcSystem=1, srcComponent=1)
    parser = mavlink2.MAVLink(_W(rx), srcSystem=255, srcComponent=191)
    tel = Telemetry(PX4)
    step = plan.make_step()
    traj = plan.make_trajectory(0.0)
    sup = Supervisor(plan.safety)
    vehicle.attitude_quaternion_send(0, 1, 0, 0, 0, 0, 0, 0)
    for m in parser.parse_buffer(rx.recv(512)) or []:
        tel.handle(m, time.monotonic())
    lat = []
    for k in range(n + 200):
        t_ms = 20 * (k + 1)
        vehicle.local_position_ned_send(t_ms, 0.01 * np.sin(k / 50), 0.0, -1.0, 0.0, 0.0, 0.0)
        data = rx.recv(512)  # the datagram has arrived: the clock starts here
        t0 = time.perf_counter()
        for m in parser.parse_buffer(data) or []:
            tel.handle(m, time.monotonic())
        s = tel.take_state().state
        r = traj.sample(s.t_s)
        ref = Reference(t_s=s.t_s, pos_enu_m=r.pos_enu_m, vel_enu_m_s=r.vel_enu_m_s,
                        acc_enu_m_s2=r.acc_enu_m_s2, yaw_rad=r.yaw_rad)
        if k == 0:
            step.reset(s, ref)
        out = step.update(s, ref)
        sp = encode_step_output(out)
        sup.check_command(out.q_wxyz, out.thrust_norm)
        sup.check_state(s.pos_enu_m, s.pos_enu_m - ref.pos_enu_m)
        parser.set_attitude_target_send(t_ms, 1, 1, sp.type_mask, [float(x) for x in sp.q_wxyz_ned_frd],
                                        0.0, 0.0, 0.0, float(sp.thrust_norm))
        dt = time.perf_counter() - t0
        tx.recv(512)
        if k >= 200:  # warm-up
            lat.append(dt)
    rx.close()
    tx.close()
    a = np.asarray(lat) * 1e3
    return {"bench": "compute", "what": "state datagram received -> setpoint sent, isolated",
            "n": int(a.size), "p50_ms": float(np.percentile(a, 50)), "p99_ms": float(np.percentile(a, 99)),
            "max_ms": float(a.max()), "target_p99_ms": 1.0, "pass": bool(np.percentile(a, 99) < 1.0),
            "load_avg_1min": os.getloadavg()[0]}


def fly_mavlink(plan, speed: float, plant_args: list[str]) -> dict:
    """One flight over loopback UDP against a sitl-plant subprocess."""
    port, plant_port = free_port(), free_port()
    tmp = Path(tempfile.mkdtemp(prefix="bench-loop-"))
    with PlantProcess(f"udp:{plant_port}:127.0.0.1:{port}", ["--speed", str(speed), "--quiet", *plant_args],
                      log_file=tmp / "plant.log"):
        flight = Flight(PymavlinkLink(f"udpin://127.0.0.1:{port}"), plan, tmp / "log")
        try:
            s = flight.run()
        except FlightError:
            s = flight.summary()
    return s


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--mission", default=str(ROOT / "missions" / "paper_helix.yaml"))
    p.add_argument("--speed", type=float, default=1.0)
    p.add_argument("--only", choices=("compute", "tracking"), default=None)
    args = p.parse_args(argv)
    plan = plan_from_mission(load_mission(args.mission))
    if args.only in (None, "compute"):
        emit(bench_compute(plan))
    if args.only in (None, "tracking"):
        ref = fly_in_process(plan, disturbance="case1")
        emit({"bench": "in_process", "mission": plan.name, "rmse_m": ref["rmse_m"], "peak_m": ref["peak_m"]})
        for label, extra, target in (("tracking_clean", [], 1.3),
                                     ("tracking_20ms_2pct", ["--latency-ms", "20", "--loss", "0.02"], 2.0)):
            s = fly_mavlink(plan, args.speed, ["--disturbance", "case1", *extra])
            ratio = s["tracking"]["rmse_m"] / ref["rmse_m"]
            emit({"bench": label, "mission": plan.name, "speed": args.speed, "ok": s["ok"],
                  "error": s["error"], "rmse_m": s["tracking"]["rmse_m"], "in_process_rmse_m": ref["rmse_m"],
                  "ratio": ratio, "target_ratio": target, "pass": bool(s["ok"] and ratio <= target),
                  "compute_ms": s["link"]["compute_ms"], "state_age_ms": s["link"]["state_age_ms"],
                  "rtt_ms_p50": s["link"]["rtt_ms_p50"], "speed_factor": s["link"]["speed_factor"],
                  "load_avg_1min": os.getloadavg()[0]})
    return 0


if __name__ == "__main__":
    sys.exit(main())
