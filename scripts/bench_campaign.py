#!/usr/bin/env python3
"""Simulation real-time factor (one run, and a batch) and campaign throughput (runs/s with 1 and
2 workers) on this machine. Prints one JSON line per measurement::

    {"bench": "sim_single", "controller": "fxt", "sim_s": 20.0, "wall_s": ..., "realtime_factor": ...}
    {"bench": "sim_batch", "runs": 10, "workers": 2, "sim_s": 200.0, "wall_s": ..., "realtime_factor": ...}
    {"bench": "campaign", "workers": 1, "runs": 10, "wall_s": ..., "runs_per_s": ...}

``realtime_factor`` is simulated seconds per wall second (above 1 = faster than real time).
The batch is the campaign engine's process pool (one run per process at a time); there is no
vectorised multi-run simulator. Usage:
``python scripts/bench_campaign.py [--duration 20] [--runs 10] [--controllers fxt,pid]``
"""

from __future__ import annotations

import argparse
import json
import os
import tempfile
import time
from pathlib import Path

from offboard_fxt.sim.campaign import CampaignSpec, RunStore, execute, make_tasks, run_one


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=20.0, help="simulated seconds per run")
    ap.add_argument("--runs", type=int, default=10, help="runs in the batch / campaign measurements")
    ap.add_argument("--controllers", default="fxt,ft,smc,pid,geometric")
    args = ap.parse_args()
    labels = [c.strip() for c in args.controllers.split(",") if c.strip()]
    spec = CampaignSpec(case="2", duration_s=args.duration)
    cores = os.cpu_count() or 1

    # warm the numba caches so compilation is not timed
    run_one(make_tasks(labels[:1], 1, CampaignSpec(case="2", duration_s=1.0))[0])

    for label in labels:
        task = make_tasks([label], 1, spec)[0]
        run_one(make_tasks([label], 1, CampaignSpec(case="2", duration_s=0.5))[0])
        t0 = time.perf_counter()
        row = run_one(task)
        wall = time.perf_counter() - t0
        print(json.dumps({
            "bench": "sim_single", "controller": label, "sim_s": args.duration,
            "wall_s": round(wall, 3), "sim_only_wall_s": round(row["wall_s"], 3),
            "realtime_factor": round(args.duration / wall, 2), "cores": cores,
        }), flush=True)

    # campaign of `runs` tasks spread over the controllers, with 1 and 2 workers; the 2-worker
    # figure is also the batch real-time factor (simulated seconds of all runs per wall second)
    per = max(1, args.runs // len(labels))
    tasks = make_tasks(labels, per, spec)
    for workers in (1, 2):
        with tempfile.TemporaryDirectory() as d:
            store = RunStore(Path(d))
            t0 = time.perf_counter()
            n = execute(tasks, store, workers=workers)
            wall = time.perf_counter() - t0
        print(json.dumps({
            "bench": "campaign", "workers": workers, "runs": n, "sim_s_per_run": args.duration,
            "wall_s": round(wall, 3), "runs_per_s": round(n / wall, 3),
            "cores": cores,
        }), flush=True)
        print(json.dumps({
            "bench": "sim_batch", "workers": workers, "runs": n, "sim_s": n * args.duration,
            "wall_s": round(wall, 3), "realtime_factor": round(n * args.duration / wall, 2),
            "cores": cores,
        }), flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
