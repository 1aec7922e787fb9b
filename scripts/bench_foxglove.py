"""Does the Foxglove live view slow the control loop? Compute time of demos with and without it.

Flies ``offboard-fxt demo`` (the bundled plant, the shipped helix by default) in pairs, one
without ``--foxglove`` and one with it and a WebSocket client connected and subscribed to every
channel (alternating, so a change of the machine's load falls on both), and compares the
state -> setpoint compute time (``compute_ms`` of ``flight.csv``: from the state's arrival to
its setpoint on the wire). Prints one JSON line: per run p50/p99, the pooled p99 of each side and
their ratio (p50 and p90 too), the median of the per-run p99s and their ratio, and what the
client received. The p99 of a loaded machine is its scheduler's: compare runs of one sitting.

    python scripts/bench_foxglove.py --pairs 3 --speed 2 --port-base 22000

First, without a flight, it measures the live view's own cost: the time the caller spends
handing a row over (pickle + one non-blocking write) and the publisher process's CPU, rows at
60 Hz to a connected client (``--cpu-only`` stops there).
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
_NICE0 = os.getpriority(os.PRIO_PROCESS, 0)
sys.path.insert(0, str(ROOT))

from offboard_fxt.runtime.flightlog import read_log  # noqa: E402
from tests.runtime.foxglove_client import LiveClient  # noqa: E402


def _reset_nice() -> None:
    try:
        os.setpriority(os.PRIO_PROCESS, 0, _NICE0)
    except PermissionError:
        pass  # without the right to raise it back, both sides fly niced alike


def _demo(out: Path, speed: float, mission: str | None, foxglove_port: int | None, client_on: bool = True) -> dict:
    cmd = [sys.executable, "-m", "offboard_fxt.cli", "demo", "--speed", str(speed), "--out", str(out), "--quiet"]
    if mission:
        cmd += ["--mission", mission]
    client = None
    if foxglove_port is not None:
        cmd += ["--foxglove", str(foxglove_port)]
        if client_on:
            client = LiveClient(foxglove_port, connect_timeout_s=60)
            client.start()
    t0 = time.monotonic()
    # the demo (and its plant) at the niceness this script started with, whatever the viewer's
    r = subprocess.run(cmd, capture_output=True, text=True, env=dict(os.environ, MPLBACKEND="Agg"),
                       timeout=900, preexec_fn=_reset_nice)
    wall = time.monotonic() - t0
    if client is not None:
        client.stop()
    if r.returncode != 0:
        # a flight the loaded machine failed (stale telemetry...) is reported, not timed
        return {"foxglove": foxglove_port is not None, "wall_s": round(wall, 1),
                "failed": (r.stderr.strip().splitlines() or ["?"])[-1]}
    _, cols = read_log(out)
    c = cols["compute_ms"]
    c = c[np.isfinite(c)]
    res = {"foxglove": foxglove_port is not None, "wall_s": round(wall, 1), "ticks": int(c.size),
           "compute_ms_p50": round(float(np.percentile(c, 50)), 3),
           "compute_ms_p90": round(float(np.percentile(c, 90)), 3),
           "compute_ms_p99": round(float(np.percentile(c, 99)), 3), "_samples": c}
    if client is not None:
        res["client_messages"] = int(sum(client.counts.values()))
        res["client_channels"] = len([t for t, n in client.counts.items() if n > 0])
        res["client_rows"] = int(client.counts.get("/flight/phase", 0))
    return res


def _cpu(hz: float, seconds: float, port: int) -> dict:
    """The live view's own cost, without a flight: rows handed over at ``hz`` for ``seconds`` to a
    server with a client connected; the hand-off time in the caller and the publisher's CPU."""
    from offboard_fxt.runtime.flightlog import COLUMNS
    from offboard_fxt.runtime.live import LiveView

    row = {c: 0.123456789 for c in COLUMNS} | {"phase": "tracking", "segment": "1:helix", "mode": "OFFBOARD"}
    with LiveView(port=port) as view:
        client = LiveClient(view.port)
        client.start()
        client.connected.wait(30)
        time.sleep(0.5)
        tick = os.sysconf("SC_CLK_TCK")

        def cpu_s() -> float:
            f = Path(f"/proc/{view._proc.pid}/stat").read_text().rsplit(")", 1)[1].split()
            return (int(f[11]) + int(f[12])) / tick

        c0, t0, hand = cpu_s(), time.monotonic(), []
        for k in range(int(hz * seconds)):
            h = time.perf_counter()
            view(row | {"t_s": 100.0 + k / hz})
            hand.append(time.perf_counter() - h)
            time.sleep(max(0.0, t0 + (k + 1) / hz - time.monotonic()))
        c1, t1 = cpu_s(), time.monotonic()
        time.sleep(0.5)
        client.stop()
        got = int(client.counts.get("/flight/phase", 0))
    h = np.asarray(hand) * 1e6
    return {"rows_hz": hz, "seconds": seconds, "handoff_us_p50": round(float(np.percentile(h, 50)), 1),
            "handoff_us_p99": round(float(np.percentile(h, 99)), 1),
            "publisher_cpu_percent_of_a_core": round(100 * (c1 - c0) / (t1 - t0), 1),
            "rows_received_by_client": got, "dropped_at_pipe": view.dropped}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--pairs", type=int, default=3, help="demo pairs (without, with the live view)")
    ap.add_argument("--speed", type=float, default=2.0, help="plant speed factor")
    ap.add_argument("--mission", default=None, help="mission file (default: the demo's, the shipped helix)")
    ap.add_argument("--port-base", type=int, default=22000, help="first port of the live view")
    ap.add_argument("--cpu-only", action="store_true", help="only the live view's own cost (20 s, no flight)")
    ap.add_argument("--client", choices=("normal", "nice", "none"), default="normal",
                    help="the viewer: a client at normal priority (default), one at nice 10 (a viewer "
                         "that yields to the flight, as the server does), or none (the server alone)")
    args = ap.parse_args(argv)
    if args.client == "nice":
        os.nice(10)  # this process only runs the viewer; the demos it starts are reset below
    cost = _cpu(60.0, 20.0, args.port_base + 99)
    print(json.dumps({"live_view_cost": cost}), flush=True)
    if args.cpu_only:
        return 0
    runs = []
    with tempfile.TemporaryDirectory() as tmp:
        for k in range(args.pairs):
            for on in ((False, True) if k % 2 == 0 else (True, False)):
                port = args.port_base + k if on else None
                r = _demo(Path(tmp) / f"run{k}-{int(on)}", args.speed, args.mission, port,
                          client_on=args.client != "none")
                runs.append(r)
                print({k: v for k, v in r.items() if k != "_samples"}, file=sys.stderr, flush=True)
    off = [r for r in runs if not r["foxglove"] and "failed" not in r]
    on = [r for r in runs if r["foxglove"] and "failed" not in r]
    if not off or not on:
        print(json.dumps({"runs": runs, "error": "no completed flight on one side"}))
        return 1
    all_off = np.concatenate([r["_samples"] for r in off])
    all_on = np.concatenate([r["_samples"] for r in on])
    pooled = {f"p{q}": {"off": round(float(np.percentile(all_off, q)), 3),
                        "on": round(float(np.percentile(all_on, q)), 3),
                        "ratio": round(float(np.percentile(all_on, q) / np.percentile(all_off, q)), 3)}
              for q in (50, 90, 99)}
    med_off = float(np.median([r["compute_ms_p99"] for r in off]))
    med_on = float(np.median([r["compute_ms_p99"] for r in on]))
    load = os.getloadavg()
    print(json.dumps({
        "live_view_cost": cost,
        "pairs": args.pairs, "speed": args.speed, "client": args.client, "mission": args.mission or "paper_helix (demo default)",
        "load_avg_1_5_15": [round(x, 2) for x in load],
        "runs": [{k: v for k, v in r.items() if k != "_samples"} for r in runs],
        "pooled_ms": pooled,
        "median_run_p99_ms": {"off": round(med_off, 3), "on": round(med_on, 3),
                              "ratio": round(med_on / med_off, 3)},
        "failed": {"off": sum(1 for r in runs if not r["foxglove"] and "failed" in r),
                   "on": sum(1 for r in runs if r["foxglove"] and "failed" in r)},
        "target_ratio_max": 1.10,
    }))
    return 0


if __name__ == "__main__":
    sys.exit(main())
