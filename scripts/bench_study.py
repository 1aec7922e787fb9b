"""Flights per second of the study's two flight paths, side by side in one run.

Both fly the same kind of flight: 30 s of the paper's spiral at 100 Hz on the SIH-like plant
(``SimVehicle``: 1 kHz physics, PX4-like attitude and rate loops, SIH's estimate noise and
delay, case-1 disturbance), the study's controllers in turn on varied vehicles. The batched
path (``offboard_fxt.flights.batch.fly_batch``: ``sitl_plant.batch.Fleet`` + ``BatchStep``)
flies ``--flights`` of them in chunks of ``--chunk``; the single path
(``offboard_fxt.flights.single.fly_single``: ``SimVehicle`` + ``ControlStep``, one object per
tick, what the in-process mission flight does) flies ``--single-flights``. Each path runs on
``--workers`` processes (the campaign executor), after a warm-up that loads the compiled
kernels in every worker. Printed per path: flights, wall time, flights/s (wall), CPU seconds
per flight (all processes; less sensitive to a machine shared with other work), and the ratio.

    python scripts/bench_study.py [--flights 128] [--single-flights 8] [--workers 2]
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from offboard_fxt.study.grid import Flight, StudyVehicle  # noqa: E402
from offboard_fxt.study.tuning import STUDY_CONTROLLERS  # noqa: E402


def _flights(n: int, duration_s: float) -> list[Flight]:
    names = list(STUDY_CONTROLLERS)
    lags = (0.02, 0.05, 0.08)
    return [Flight(names[i % len(names)], StudyVehicle(lag_s=lags[(i // len(names)) % len(lags)]),
                   seed=1 + i, duration_s=duration_s) for i in range(n)]


def _fly(args) -> float:
    """Fly a chunk on one path; return the process's CPU time for it [s]."""
    path, flights = args
    t0 = time.process_time()
    if path == "batched":
        from offboard_fxt.flights.batch import fly_batch

        fly_batch(flights)
    else:
        from offboard_fxt.flights.single import fly_single

        for f in flights:
            fly_single(f)
    return time.process_time() - t0


def measure(pool, path: str, flights: list[Flight], chunk: int) -> dict:
    """Wall time, flights/s and CPU s per flight of ``flights`` on ``path``."""
    chunks = [flights[i:i + chunk] for i in range(0, len(flights), chunk)]
    t0 = time.perf_counter()
    cpu = sum(pool.map(_fly, [(path, c) for c in chunks]))
    wall = time.perf_counter() - t0
    return {"path": path, "flights": len(flights), "wall_s": wall, "flights_per_s": len(flights) / wall,
            "cpu_s_per_flight": cpu / len(flights)}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--flights", type=int, default=128, help="batched flights (default 128)")
    ap.add_argument("--single-flights", type=int, default=8, help="single-path flights (default 8)")
    ap.add_argument("--chunk", type=int, default=32, help="flights per batch (default 32)")
    ap.add_argument("--workers", type=int, default=2, help="processes (default 2)")
    ap.add_argument("--duration", type=float, default=30.0, help="seconds per flight (default 30)")
    a = ap.parse_args()
    with ProcessPoolExecutor(max_workers=a.workers) as pool:
        # warm-up: every worker loads (or compiles) the kernels of both paths
        warm = _flights(2 * a.workers, 0.5)
        list(pool.map(_fly, [("batched", warm[i:i + 2]) for i in range(0, len(warm), 2)]))
        list(pool.map(_fly, [("single", warm[i:i + 2]) for i in range(0, len(warm), 2)]))
        per_worker = max(1, a.single_flights // a.workers)
        rows = [measure(pool, "batched", _flights(a.flights, a.duration), min(a.chunk, max(1, a.flights // a.workers))),
                measure(pool, "single", _flights(a.single_flights, a.duration), per_worker)]
    load = os.getloadavg()
    print(f"{a.duration:g} s flights at 100 Hz, SIH-like plant, {a.workers} processes on "
          f"{os.cpu_count()} cores (load average {load[0]:.1f} {load[1]:.1f} {load[2]:.1f})")
    print(f"{'path':<8} {'flights':>7} {'wall [s]':>9} {'flights/s':>10} {'CPU s/flight':>13}")
    for r in rows:
        print(f"{r['path']:<8} {r['flights']:>7} {r['wall_s']:>9.1f} {r['flights_per_s']:>10.2f} "
              f"{r['cpu_s_per_flight']:>13.3f}")
    b, s = rows
    print(f"batched / single: {b['flights_per_s'] / s['flights_per_s']:.1f}x flights/s, "
          f"{s['cpu_s_per_flight'] / b['cpu_s_per_flight']:.1f}x less CPU per flight")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
