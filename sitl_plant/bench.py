"""``python -m sitl_plant.bench``: stream rates and CPU share of the plant at several speeds.

For each ``--speed`` it starts ``sitl-plant`` as a subprocess on free loopback ports, connects
with pymavlink, arms, takes off and hovers in Hold (so physics, inner loop and position loop
all run), then measures every stream's rate in plant time and the plant process's CPU time per
wall second. Prints a table; a speed "keeps up" when all issue-listed rates are within 5 % in
plant time and plant time advances at the requested speed within 5 %.
"""

from __future__ import annotations

import argparse
import os
import socket
import subprocess
import sys
import time

os.environ.setdefault("MAVLINK20", "1")

from pymavlink import mavutil  # noqa: E402
from rich.console import Console  # noqa: E402
from rich.table import Table  # noqa: E402

RATES_HZ = {
    "HEARTBEAT": 1.0, "ATTITUDE": 100.0, "ATTITUDE_QUATERNION": 50.0, "LOCAL_POSITION_NED": 30.0,
    "ODOMETRY": 30.0, "GLOBAL_POSITION_INT": 50.0, "SYS_STATUS": 5.0, "EXTENDED_SYS_STATE": 5.0,
    "ALTITUDE": 10.0, "BATTERY_STATUS": 0.5, "HOME_POSITION": 0.5, "TIMESYNC": 10.0,
}


def _free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _cpu_s(pid: int) -> float:
    f = open(f"/proc/{pid}/stat").read().rsplit(")", 1)[1].split()  # noqa: SIM115
    return (int(f[11]) + int(f[12])) / os.sysconf("SC_CLK_TCK")


def measure(speed: float, plant_window_s: float = 10.0, airframe: str = "x500") -> dict:
    """Rates (plant time), achieved speed and CPU share of one plant run at ``speed``."""
    lp, rp = _free_port(), _free_port()
    conn = mavutil.mavlink_connection(f"udpin:127.0.0.1:{rp}", source_system=255, source_component=190)
    proc = subprocess.Popen(
        [sys.executable, "-m", "sitl_plant.cli", "--quiet", "--speed", str(speed), "--ready-after", "0",
         "--port", str(lp), "--remote-port", str(rp), "--airframe", airframe],
    )
    try:
        if conn.wait_heartbeat(timeout=30) is None or conn.recv_match(
                type="ATTITUDE", blocking=True, timeout=30) is None:  # streams start after boot
            raise RuntimeError("no telemetry from the plant")
        conn.mav.command_long_send(1, 1, 400, 0, 1, 0, 0, 0, 0, 0, 0)
        conn.mav.command_long_send(1, 1, 22, 0, *([float("nan")] * 7))
        time.sleep(6.0 / speed + 0.5)  # climb to 2.5 m, then Hold
        conn.recv_match(blocking=False)
        while conn.recv_match(blocking=False) is not None:
            pass
        arrivals: dict[str, list[float]] = {}
        ref = None
        first = last = None
        c0, w0 = _cpu_s(proc.pid), time.monotonic()
        # Until the plant itself has advanced the window (it may run slower than asked when
        # the machine is busy), at most 60 s of wall time.
        end = w0 + 60.0
        while time.monotonic() < end and (first is None or last[0] - first[0] < plant_window_s):
            m = conn.recv_match(blocking=True, timeout=0.1)
            if m is None:
                continue
            w = time.monotonic()
            typ = m.get_type()
            if typ == "ATTITUDE":
                ref = (m.time_boot_ms / 1000.0, w)
                first = first or ref
                last = ref
            if ref is not None:
                arrivals.setdefault(typ, []).append(ref[0] + (w - ref[1]) * speed)
        c1, w1 = _cpu_s(proc.pid), time.monotonic()
    finally:
        proc.terminate()
        proc.wait(5)
        conn.close()
    rates = {k: (len(v) - 1) / (v[-1] - v[0]) for k, v in arrivals.items() if len(v) >= 3}
    achieved = (last[0] - first[0]) / (last[1] - first[1])
    worst = max(abs(rates.get(k, 0.0) - hz) / hz for k, hz in RATES_HZ.items())
    cpu = (c1 - c0) / (w1 - w0)
    return {"speed": speed, "achieved": achieved, "cpu": cpu, "rates": rates, "worst": worst,
            "cpu_per_plant_s": cpu / achieved,
            "keeps_up": worst <= 0.05 and abs(achieved - speed) <= 0.05 * speed}


def step_cost(airframe: str, seconds: float = 20.0) -> float:
    """Wall time per physics step [us] of an in-process vehicle hovering (commander in Hold)."""
    from sitl_plant._kernels import warm_up
    from sitl_plant.commander import Commander
    from sitl_plant.vehicle import SimVehicle

    warm_up()
    c = Commander(SimVehicle(airframe), ready_after_s=0.0)
    c.cmd_arm(True)
    c.cmd_takeoff(float("nan"))
    c.step(5.0)
    n = int(seconds / c.vehicle.dt_s)
    t0 = time.perf_counter()
    for _ in range(int(seconds * 30)):
        c.step(1 / 30)
        c.vehicle.reported  # noqa: B018 - what the server asks for per stream message
    return (time.perf_counter() - t0) / n * 1e6


def measure_link(latency_ms: float, jitter_ms: float, loss: float, n_ping: int = 100) -> dict:
    """Ping round-trip times and loss through a plant at speed 1 with the given impairments."""
    import statistics

    lp, rp = _free_port(), _free_port()
    conn = mavutil.mavlink_connection(f"udpin:127.0.0.1:{rp}", source_system=255, source_component=190)
    proc = subprocess.Popen(
        [sys.executable, "-m", "sitl_plant.cli", "--quiet", "--port", str(lp), "--remote-port", str(rp),
         "--latency-ms", str(latency_ms), "--jitter-ms", str(jitter_ms), "--loss", str(loss), "--seed", "7"],
    )
    rtts = []
    try:
        if conn.wait_heartbeat(timeout=30) is None or conn.recv_match(
                type="ATTITUDE", blocking=True, timeout=30) is None:
            raise RuntimeError("no telemetry from the plant")
        for i in range(n_ping):
            while conn.recv_match(blocking=False) is not None:
                pass
            t0 = time.perf_counter()
            conn.mav.ping_send(i, i % 256, 0, 0)
            end = t0 + 0.5
            while time.perf_counter() < end:
                m = conn.recv_match(type="PING", blocking=True, timeout=max(0.0, end - time.perf_counter()))
                if m is not None and m.seq == i % 256 and m.target_system == 255:
                    rtts.append(time.perf_counter() - t0)
                    break
    finally:
        proc.terminate()
        proc.wait(5)
        conn.close()
    return {"latency_ms": latency_ms, "jitter_ms": jitter_ms, "loss": loss, "n": n_ping,
            "replies": len(rtts), "rtt_p50_ms": 1e3 * statistics.median(rtts) if rtts else float("nan"),
            "rtt_min_ms": 1e3 * min(rtts) if rtts else float("nan"),
            "rtt_max_ms": 1e3 * max(rtts) if rtts else float("nan")}


def main(argv=None) -> int:
    """Entry point."""
    ap = argparse.ArgumentParser(prog="python -m sitl_plant.bench", description=__doc__.splitlines()[0])
    ap.add_argument("--speeds", default="1,5,10", help="comma-separated speed factors")
    ap.add_argument("--window", type=float, default=10.0, help="plant seconds measured per speed")
    ap.add_argument("--link", action="store_true", help="measure latency/jitter/loss instead")
    ap.add_argument("--airframe", default="x500", help="airframe of the plant (name, file or family:...)")
    ap.add_argument("--step-cost", action="store_true",
                    help="measure the in-process cost of one physics step per bundled airframe instead")
    a = ap.parse_args(argv)
    console = Console(stderr=True)
    if a.step_cost:
        from sitl_plant.airframe import bundled_airframes

        t = Table(title="in-process cost of one 1 ms physics step (Hold, estimate read at 30 Hz)")
        t.add_column("airframe")
        t.add_column("us per step", justify="right")
        t.add_column("max speed-up (one core)", justify="right")
        for name in bundled_airframes():
            us = step_cost(name)
            t.add_row(name, f"{us:.1f}", f"x{1000.0 / us:.0f}")
        Console().print(t)
        return 0
    if a.link:
        t = Table(title="sitl-plant link impairments at speed 1 (PING round trips)")
        for c in ("latency ms", "jitter ms", "loss", "replies", "expected", "RTT min", "RTT p50", "RTT max"):
            t.add_column(c, justify="right")
        for lat, jit, loss in ((0, 0, 0), (20, 0, 0), (50, 0, 0), (10, 20, 0), (0, 0, 0.1), (0, 0, 0.3)):
            console.log(f"latency {lat} ms, jitter {jit} ms, loss {loss} ...")
            r = measure_link(lat, jit, loss, 200 if loss else 60)
            t.add_row(str(lat), str(jit), f"{loss:g}", f"{r['replies']}/{r['n']}",
                      f"{r['n'] * (1 - loss) ** 2:.0f}", f"{r['rtt_min_ms']:.2f}", f"{r['rtt_p50_ms']:.2f}",
                      f"{r['rtt_max_ms']:.2f}")
        Console().print(t)
        return 0
    results = []
    for s in (float(x) for x in a.speeds.split(",")):
        console.log(f"measuring --speed {s:g} ...")
        results.append(measure(s, a.window, a.airframe))
    t = Table(title=f"sitl-plant ({a.airframe}): rates in plant time [Hz], CPU share of one core")
    t.add_column("message")
    for r in results:
        t.add_column(f"x{r['speed']:g}", justify="right")
    for k, hz in RATES_HZ.items():
        t.add_row(f"{k} ({hz:g})", *(f"{r['rates'].get(k, 0.0):.2f}" for r in results))
    t.add_row("achieved speed", *(f"{r['achieved']:.3f}" for r in results))
    t.add_row("worst rate error", *(f"{100 * r['worst']:.1f} %" for r in results))
    t.add_row("plant CPU share", *(f"{100 * r['cpu']:.0f} %" for r in results))
    t.add_row("CPU s per plant s", *(f"{r['cpu_per_plant_s']:.3f}" for r in results))
    t.add_row("keeps up (5 %)", *("yes" if r["keeps_up"] else "no" for r in results))
    Console().print(t)
    return 0


if __name__ == "__main__":
    sys.exit(main())
