#!/usr/bin/env python3
"""Per-step cost of the recommended set-up: one :meth:`ControlStep.update` of
``ControlStep.for_vehicle`` with everything derived (FxT gains and observer of the gain rule, the
vehicle files' loop: motor lag, prediction, fused velocity, feed-forward lead), in microseconds.

The states are a recorded closed-loop flight of the paper's scenario (case 2, sampled at 100 Hz;
``bench_controllers.recorded_states``), so every branch a flight takes runs. Two set-ups: newtons
out (a simulator: rotorpy's SIH quad data) and the hover-thrust interface (PX4: the bundled
x500's data). Prints one JSON line per set-up::

    {"bench": "step", "setup": "newton", "p50_us": ..., "p99_us": ..., "mean_us": ..., "calls": ...}

Usage: ``python scripts/bench_step.py [--calls N] [--rounds R] [--cpu K]`` (``--cpu`` pins the
process to one core; run it on an idle machine: the targets are p50 <= 100 us, p99 <= 250 us;
``--clock thread`` times the thread's CPU instead of the wall, for a machine that is not idle).
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_controllers import recorded_states  # noqa: E402

from offboard_fxt import ControlStep  # noqa: E402
from offboard_fxt.sim.scenario import PAPER_REFERENCE  # noqa: E402

SETUPS = {
    "newton": dict(mass_kg=1.0, thrust_max_n=20.0, thrust_lag_s=0.05, attitude_tau_s=0.092,
                   delay_s=0.005),
    "hover_thrust": dict(mass_kg=2.0, hover_thrust=0.6, thrust_lag_s=0.01875, attitude_tau_s=0.16,
                         velocity_noise_m_s=0.02, delay_s=0.02),
}


def time_setup(name: str, states, refs, calls: int, warmup: int, clock=time.perf_counter_ns) -> np.ndarray:
    """Time [us] of ``calls`` updates after ``warmup`` untimed ones (``clock``: wall time, or the
    thread's CPU time, which a busy machine's preemptions do not inflate)."""
    step = ControlStep.for_vehicle("fxt", **SETUPS[name])
    delay = SETUPS[name]["delay_s"]
    n = len(states)
    step.reset(states[0], refs[0])
    for k in range(warmup):
        step.update(states[k % n], refs[k % n], delay_s=delay)
    step.reset(states[0], refs[0])
    out = np.empty(calls)
    for k in range(calls):
        i = k % n
        if i == 0 and k:
            step.reset(states[0], refs[0])  # the vehicle time must not run backwards
        s, r = states[i], refs[i]
        t0 = clock()
        step.update(s, r, delay_s=delay)
        out[k] = clock() - t0
    return out / 1000.0


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--calls", type=int, default=5000)
    ap.add_argument("--warmup", type=int, default=500)
    ap.add_argument("--rounds", type=int, default=3,
                    help="interleaved rounds; each set-up's figure is its best round's")
    ap.add_argument("--cpu", type=int, default=None, help="pin to this core")
    ap.add_argument("--clock", choices=("wall", "thread"), default="wall",
                    help="wall time (the target's) or the thread's CPU time (on a busy machine)")
    args = ap.parse_args()
    if args.cpu is not None:
        os.sched_setaffinity(0, {args.cpu})
    states = recorded_states(20.0, 100.0)
    refs = [PAPER_REFERENCE(s.t_s) for s in states]
    best: dict[str, np.ndarray] = {}
    for _ in range(args.rounds):
        for name in SETUPS:
            d = time_setup(name, states, refs, args.calls, args.warmup,
                           time.perf_counter_ns if args.clock == "wall" else time.thread_time_ns)
            if name not in best or np.median(d) < np.median(best[name]):
                best[name] = d
    for name, d in best.items():
        print(json.dumps({"bench": "step", "setup": name, "clock": args.clock, "p50_us": round(float(np.median(d)), 1),
                          "p99_us": round(float(np.percentile(d, 99)), 1),
                          "mean_us": round(float(np.mean(d)), 1), "calls": int(args.calls),
                          "load_1min": round(os.getloadavg()[0], 2),
                          "python": platform.python_version()}), flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
