"""One port, one owner, measured: how fast a second ``fly`` on a live flight's URL is refused, and
whether the first flight notices.

For each of ``--flights`` pairs: a solo flight of the mission on a fresh sitl-plant, then the same
flight with ``--attempts`` second ``fly`` processes started one after another on its URL while it
tracks (the first a few seconds into the tracking). Reports each second process's exit code and
wall time from its start to its exit (Python start-up included), the 1-minute load average when it
started, and, right after it, two start-ups alone under the same load: the bare interpreter
(``python -c pass``) and the imports that come before the port is claimed (``offboard_fxt.cli``,
the ``fly`` parser, the URL and port modules; timed inside the process). Then the tracking RMSE of
every flight, contested against solo.

    python scripts/bench_ports.py                               # paper helix at x2, 3 pairs
    python scripts/bench_ports.py --flights 1 --attempts 10 --port-base 21100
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
PRE_CLAIM_IMPORTS = ("import time; t = time.perf_counter(); import offboard_fxt.cli as c; "
                     "c.build_parser('fly'); import offboard_fxt.link.urls, offboard_fxt.ports; "
                     "print(time.perf_counter() - t)")
"""What ``fly`` imports before it claims the port, timed inside the process [s]."""


def _tracking(csv_path: Path) -> bool:
    try:
        return ",tracking," in csv_path.read_text()
    except OSError:
        return False


def _wall(cmd: list[str]) -> tuple[float, subprocess.CompletedProcess]:
    t0 = time.monotonic()
    r = subprocess.run(cmd, capture_output=True, text=True, env=ENV, timeout=60, cwd=ROOT)
    return time.monotonic() - t0, r


def fly_once(mission: str, speed: float, out: Path, attempts: int, gap_s: float,
             ports: tuple[int, int] | None) -> dict:
    """One flight; ``attempts`` second ``fly`` processes on its URL while it tracks."""
    plant_port, port = ports or (free_port(), free_port())
    url = f"udpin://127.0.0.1:{port}"
    seconds = []
    with PlantProcess(f"udp:{plant_port}:127.0.0.1:{port}", ["--speed", str(speed), "--quiet"],
                      log_file=out / "plant.log"):
        first = subprocess.Popen([*CLI, "fly", url, "--mission", mission, "--log", str(out / "f1"), "--quiet"],
                                 stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True, env=ENV, cwd=ROOT)
        if attempts:
            while not _tracking(out / "f1" / "flight.csv") and first.poll() is None:
                time.sleep(0.1)
            time.sleep(3.0)
        for k in range(attempts):
            if first.poll() is not None:
                print(f"  the first flight ended before attempt {k}", flush=True)
                break
            load = os.getloadavg()[0]
            wall, r = _wall([*CLI, "fly", url, "--mission", mission, "--log", str(out / f"f2-{k}"), "--quiet"])
            bare, _ = _wall([sys.executable, "-c", "pass"])
            _, imp = _wall([sys.executable, "-c", PRE_CLAIM_IMPORTS])
            seconds.append({"rc": r.returncode, "wall_s": wall, "load1": load, "python_s": bare,
                            "imports_s": float(imp.stdout.strip() or "nan"),
                            "message": r.stderr.strip().splitlines()[-1] if r.stderr.strip() else ""})
            time.sleep(gap_s)
        err = first.communicate(timeout=300)[1]
    summary = json.loads((out / "f1" / "summary.json").read_text())
    return {"rc": first.returncode, "ok": summary["ok"], "rmse_m": summary["tracking"]["rmse_m"],
            "error": err.strip().splitlines()[-1] if err.strip() else "", "second": seconds}


def _spread(values: list[float], unit: str = " s") -> str:
    """``median M p90 P max X``."""
    v = sorted(values)
    p90 = v[min(len(v) - 1, round(0.9 * (len(v) - 1)))]
    return f"median {statistics.median(v):.3f}{unit} p90 {p90:.3f}{unit} max {v[-1]:.3f}{unit}"


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--mission", default=str(ROOT / "missions" / "paper_helix.yaml"))
    ap.add_argument("--speed", type=float, default=2.0)
    ap.add_argument("--flights", type=int, default=3, help="solo/contested pairs")
    ap.add_argument("--attempts", type=int, default=3, help="second fly processes per contested flight")
    ap.add_argument("--gap", type=float, default=1.0, help="wall time between attempts [s]")
    ap.add_argument("--port-base", type=int, default=None,
                    help="plant and runtime ports from here (4 per pair; default: free ports)")
    args = ap.parse_args()
    work = Path(tempfile.mkdtemp(prefix="bench-ports-"))
    solo, contested = [], []
    for i in range(args.flights):
        for j, (label, n, into) in enumerate((("solo", 0, solo), ("contested", args.attempts, contested))):
            d = work / f"{label}-{i}"
            d.mkdir()
            base = None if args.port_base is None else args.port_base + 4 * i + 2 * j
            res = fly_once(args.mission, args.speed, d, n, args.gap, base and (base, base + 1))
            into.append(res)
            print(f"{label:9s} {i}: rc {res['rc']} ok {res['ok']} rmse {res['rmse_m'] * 1e3:.3f} mm"
                  + (f" ({res['error']})" if res["error"] else ""), flush=True)
            for s in res["second"]:
                print(f"    second rc {s['rc']} in {s['wall_s']:.3f} s at load {s['load1']:.2f} "
                      f"(python alone {s['python_s']:.3f} s, pre-claim imports {s['imports_s']:.3f} s)",
                      flush=True)
    rs, rc = [r["rmse_m"] for r in solo], [r["rmse_m"] for r in contested]
    sec = [s for r in contested for s in r["second"]]
    print(f"solo RMSE mean {statistics.mean(rs) * 1e3:.3f} mm (min {min(rs) * 1e3:.3f}, max {max(rs) * 1e3:.3f}); "
          f"contested mean {statistics.mean(rc) * 1e3:.3f} mm (min {min(rc) * 1e3:.3f}, max {max(rc) * 1e3:.3f}); "
          f"ratio {statistics.mean(rc) / statistics.mean(rs):.3f}")
    if sec:
        walls = [s["wall_s"] for s in sec]
        print(f"second fly ({len(sec)}): exit codes {sorted({s['rc'] for s in sec})}, "
              f"start to exit {_spread(walls)}; over 1 s: {sum(w > 1.0 for w in walls)}")
        print(f"  python alone {_spread([s['python_s'] for s in sec])}; "
              f"pre-claim imports {_spread([s['imports_s'] for s in sec])}")
        loads = [s["load1"] for s in sec]
        print(f"  load average (1 min) {min(loads):.2f}-{max(loads):.2f}")
        print(f"message: {sec[0]['message']}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
