"""One port, one owner, measured: how fast a second ``fly`` on a live flight's URL is refused, and
whether the first flight notices.

For each of ``--flights`` pairs: a solo flight of the mission on a fresh sitl-plant, then the same
flight with ``--attempts`` second ``fly`` processes started on its URL while it tracks (the
issue's reproduction, once a few seconds into the tracking). Reports each second process's exit
code and wall time from its start to its exit (Python start-up included; ``offboard-fxt
--version`` is timed after the flight as the start-up alone), and the tracking RMSE of every
flight.

    python scripts/bench_ports.py                               # paper helix at x2, 3 pairs
    python scripts/bench_ports.py --mission tests/runtime/missions/short_helix.yaml --flights 1
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from offboard_fxt.runtime.plant_process import PlantProcess, free_port  # noqa: E402

CLI = [sys.executable, "-m", "offboard_fxt.cli"]
ENV = dict(os.environ, MPLBACKEND="Agg", PYTHONUNBUFFERED="1")


def _tracking(csv_path: Path) -> bool:
    try:
        return ",tracking," in csv_path.read_text()
    except OSError:
        return False


def fly_once(mission: str, speed: float, out: Path, attempts: int) -> dict:
    """One flight; ``attempts`` second ``fly`` processes on its URL while it tracks."""
    plant_port, port = free_port(), free_port()
    url = f"udpin://127.0.0.1:{port}"
    seconds = []
    with PlantProcess(f"udp:{plant_port}:127.0.0.1:{port}", ["--speed", str(speed), "--quiet"],
                      log_file=out / "plant.log"):
        first = subprocess.Popen([*CLI, "fly", url, "--mission", mission, "--log", str(out / "f1"), "--quiet"],
                                 stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True, env=ENV)
        if attempts:
            while not _tracking(out / "f1" / "flight.csv") and first.poll() is None:
                time.sleep(0.1)
            time.sleep(3.0)
        for k in range(attempts):
            t0 = time.monotonic()
            r = subprocess.run([*CLI, "fly", url, "--mission", mission, "--log", str(out / f"f2-{k}"), "--quiet"],
                               capture_output=True, text=True, env=ENV, timeout=60)
            seconds.append({"rc": r.returncode, "wall_s": time.monotonic() - t0,
                            "message": r.stderr.strip().splitlines()[-1] if r.stderr.strip() else ""})
            time.sleep(2.0)
        err = first.communicate(timeout=300)[1]
    for s in seconds:  # the start-up alone, timed after the flight (not to load it twice)
        t0 = time.monotonic()
        subprocess.run([*CLI, "--version"], capture_output=True, env=ENV)
        s["startup_s"] = time.monotonic() - t0
    summary = json.loads((out / "f1" / "summary.json").read_text())
    return {"rc": first.returncode, "ok": summary["ok"], "rmse_m": summary["tracking"]["rmse_m"],
            "error": err.strip().splitlines()[-1] if err.strip() else "", "second": seconds}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--mission", default=str(ROOT / "missions" / "paper_helix.yaml"))
    ap.add_argument("--speed", type=float, default=2.0)
    ap.add_argument("--flights", type=int, default=3, help="solo/contested pairs")
    ap.add_argument("--attempts", type=int, default=3, help="second fly processes per contested flight")
    args = ap.parse_args()
    work = Path(tempfile.mkdtemp(prefix="bench-ports-"))
    solo, contested = [], []
    for i in range(args.flights):
        for label, n, into in (("solo", 0, solo), ("contested", args.attempts, contested)):
            d = work / f"{label}-{i}"
            d.mkdir()
            res = fly_once(args.mission, args.speed, d, n)
            into.append(res)
            print(f"{label:9s} {i}: rc {res['rc']} ok {res['ok']} rmse {res['rmse_m'] * 1e3:.2f} mm"
                  + "".join(f"; second rc {s['rc']} in {s['wall_s']:.2f} s (start-up {s['startup_s']:.2f} s)"
                            for s in res["second"]), flush=True)
    rs, rc = [r["rmse_m"] for r in solo], [r["rmse_m"] for r in contested]
    walls = [s["wall_s"] for r in contested for s in r["second"]]
    starts = [s["startup_s"] for r in contested for s in r["second"]]
    print(f"solo RMSE mean {statistics.mean(rs) * 1e3:.3f} mm (min {min(rs) * 1e3:.3f}, max {max(rs) * 1e3:.3f}); "
          f"contested mean {statistics.mean(rc) * 1e3:.3f} mm (min {min(rc) * 1e3:.3f}, max {max(rc) * 1e3:.3f}); "
          f"ratio {statistics.mean(rc) / statistics.mean(rs):.3f}")
    if walls:
        print(f"second fly: exit codes {sorted({s['rc'] for r in contested for s in r['second']})}, "
              f"wall p50 {statistics.median(walls):.2f} s max {max(walls):.2f} s; "
              f"start-up alone p50 {statistics.median(starts):.2f} s max {max(starts):.2f} s")
        print(f"message: {contested[0]['second'][0]['message']}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
