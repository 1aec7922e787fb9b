"""Does the Foxglove live view slow the control loop? Compute time of demos with and without it.

Flies ``offboard-fxt demo`` (the bundled plant, the shipped helix by default) in pairs, one
without ``--foxglove`` and one with it and a WebSocket client connected and subscribed to every
channel (alternating, so a change of the machine's load falls on both), and compares the
state -> setpoint compute time (``compute_ms`` of ``flight.csv``: from the state's arrival to
its setpoint on the wire). Prints one JSON line: per run p50/p99, the pooled p99 of each side and
their ratio, the median of the per-run p99s and their ratio, and what the client received.

    python scripts/bench_foxglove.py --pairs 3 --speed 2 --port-base 22000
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
sys.path.insert(0, str(ROOT))

from offboard_fxt.runtime.flightlog import read_log  # noqa: E402
from tests.runtime.foxglove_client import LiveClient  # noqa: E402


def _demo(out: Path, speed: float, mission: str | None, foxglove_port: int | None) -> dict:
    cmd = [sys.executable, "-m", "offboard_fxt.cli", "demo", "--speed", str(speed), "--out", str(out), "--quiet"]
    if mission:
        cmd += ["--mission", mission]
    client = None
    if foxglove_port is not None:
        cmd += ["--foxglove", str(foxglove_port)]
        client = LiveClient(foxglove_port, connect_timeout_s=60)
        client.start()
    t0 = time.monotonic()
    r = subprocess.run(cmd, capture_output=True, text=True, env=dict(os.environ, MPLBACKEND="Agg"),
                       timeout=900)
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
           "compute_ms_p99": round(float(np.percentile(c, 99)), 3), "_samples": c}
    if client is not None:
        res["client_messages"] = int(sum(client.counts.values()))
        res["client_channels"] = len([t for t, n in client.counts.items() if n > 0])
        res["client_rows"] = int(client.counts.get("/flight/phase", 0))
    return res


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--pairs", type=int, default=3, help="demo pairs (without, with the live view)")
    ap.add_argument("--speed", type=float, default=2.0, help="plant speed factor")
    ap.add_argument("--mission", default=None, help="mission file (default: the demo's, the shipped helix)")
    ap.add_argument("--port-base", type=int, default=22000, help="first port of the live view")
    args = ap.parse_args(argv)
    runs = []
    with tempfile.TemporaryDirectory() as tmp:
        for k in range(args.pairs):
            for on in ((False, True) if k % 2 == 0 else (True, False)):
                port = args.port_base + k if on else None
                r = _demo(Path(tmp) / f"run{k}-{int(on)}", args.speed, args.mission, port)
                runs.append(r)
                print({k: v for k, v in r.items() if k != "_samples"}, file=sys.stderr, flush=True)
    off = [r for r in runs if not r["foxglove"] and "failed" not in r]
    on = [r for r in runs if r["foxglove"] and "failed" not in r]
    if not off or not on:
        print(json.dumps({"runs": runs, "error": "no completed flight on one side"}))
        return 1
    pooled_off = float(np.percentile(np.concatenate([r["_samples"] for r in off]), 99))
    pooled_on = float(np.percentile(np.concatenate([r["_samples"] for r in on]), 99))
    med_off = float(np.median([r["compute_ms_p99"] for r in off]))
    med_on = float(np.median([r["compute_ms_p99"] for r in on]))
    load = os.getloadavg()
    print(json.dumps({
        "pairs": args.pairs, "speed": args.speed, "mission": args.mission or "paper_helix (demo default)",
        "load_avg_1_5_15": [round(x, 2) for x in load],
        "runs": [{k: v for k, v in r.items() if k != "_samples"} for r in runs],
        "pooled_p99_ms": {"off": round(pooled_off, 3), "on": round(pooled_on, 3),
                          "ratio": round(pooled_on / pooled_off, 3)},
        "median_run_p99_ms": {"off": round(med_off, 3), "on": round(med_on, 3),
                              "ratio": round(med_on / med_off, 3)},
        "failed": {"off": sum(1 for r in runs if not r["foxglove"] and "failed" in r),
                   "on": sum(1 for r in runs if r["foxglove"] and "failed" in r)},
        "target_ratio_max": 1.10,
    }))
    return 0


if __name__ == "__main__":
    sys.exit(main())
